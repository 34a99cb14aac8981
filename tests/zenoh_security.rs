//! The Zenoh security configuration in `configs/zenoh/` is enforced by Zenoh itself.
//!
//! Real Zenoh sessions on 127.0.0.1 only, multicast scouting off everywhere, each test on its
//! own ports (17511..17519). Things that must happen are waited for with generous timeouts
//! (publications are repeated until they arrive, since a put sent before the routes exist is
//! lost); things that must NOT happen get a fixed grace period after the same routes were shown
//! to work, and their absence is asserted.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use zenoh::handlers::FifoChannelHandler;
use zenoh::pubsub::Subscriber;
use zenoh::sample::{Sample, SampleKind};
use zenoh::{Config, Session, Wait};

/// How long something that must happen may take.
const PATIENCE: Duration = Duration::from_secs(15);
/// How long we wait before concluding that something that must not happen did not.
const GRACE: Duration = Duration::from_secs(1);

fn config_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/zenoh")
}

fn json_str(s: &str) -> String {
    serde_json::to_string(s).unwrap()
}

fn set(config: &mut Config, key: &str, value: &str) {
    config
        .insert_json5(key, value)
        .unwrap_or_else(|e| panic!("insert_json5({key}, {value}): {e}"));
}

/// One of the committed config files, with the relative dictionary path made absolute (Zenoh
/// resolves it against the working directory, which is not the repository root in a test).
fn load(name: &str) -> Config {
    let path = config_dir().join(name);
    let mut config =
        Config::from_file(&path).unwrap_or_else(|e| panic!("{}: cannot load: {e}", path.display()));
    if config
        .get_json("transport/auth/usrpwd/dictionary_file")
        .is_ok_and(|v| v != "null")
    {
        let dict = config_dir().join("credentials.txt");
        set(
            &mut config,
            "transport/auth/usrpwd/dictionary_file",
            &json_str(dict.to_str().unwrap()),
        );
    }
    config
}

fn tcp(port: u16) -> String {
    format!("tcp/127.0.0.1:{port}")
}

/// `robot.json5`, listening on `endpoint` instead of 7447.
fn robot_config(endpoint: &str) -> Config {
    let mut config = load("robot.json5");
    set(
        &mut config,
        "listen/endpoints",
        &format!("[{}]", json_str(endpoint)),
    );
    config
}

/// A client config file (`operator.json5`, `observer.json5`) connecting to `endpoint`.
fn client_config(name: &str, endpoint: &str) -> Config {
    let mut config = load(name);
    set(
        &mut config,
        "connect/endpoints",
        &format!("[{}]", json_str(endpoint)),
    );
    config
}

fn open(config: Config, who: &str) -> Session {
    zenoh::open(config)
        .wait()
        .unwrap_or_else(|e| panic!("{who}: zenoh::open failed: {e}"))
}

fn subscribe(session: &Session, key: &str) -> Subscriber<FifoChannelHandler<Sample>> {
    session
        .declare_subscriber(key)
        .wait()
        .expect("declare_subscriber")
}

fn text(sample: &Sample) -> String {
    sample.payload().try_to_string().unwrap().into_owned()
}

/// Puts `payload` on `key` every 100 ms until `sub` receives exactly that payload. Other
/// payloads received meanwhile are returned too, so a caller can check none came from a
/// session that must be refused.
fn put_until_received(
    from: &Session,
    key: &str,
    payload: &str,
    sub: &Subscriber<FifoChannelHandler<Sample>>,
) -> Result<Vec<String>, Vec<String>> {
    let deadline = Instant::now() + PATIENCE;
    let mut seen = Vec::new();
    while Instant::now() < deadline {
        from.put(key, payload).wait().expect("put");
        while let Some(sample) = sub.recv_timeout(Duration::from_millis(100)).unwrap() {
            let got = text(&sample);
            if got == payload {
                return Ok(seen);
            }
            seen.push(got);
        }
    }
    Err(seen)
}

/// Everything `sub` receives within the grace period.
fn drain(sub: &Subscriber<FifoChannelHandler<Sample>>) -> Vec<String> {
    let deadline = Instant::now() + GRACE;
    let mut seen = Vec::new();
    while let Some(left) = deadline.checked_duration_since(Instant::now()) {
        match sub.recv_timeout(left).unwrap() {
            Some(sample) => seen.push(text(&sample)),
            None => break,
        }
    }
    seen
}

/// Puts `payload` a few times over the grace period, then returns what `sub` received.
fn put_for_grace(
    from: &Session,
    key: &str,
    payload: &str,
    sub: &Subscriber<FifoChannelHandler<Sample>>,
) -> Vec<String> {
    let mut seen = Vec::new();
    for _ in 0..5 {
        from.put(key, payload)
            .wait()
            .expect("put (accepted locally; refusal happens in the network)");
        while let Some(sample) = sub.recv_timeout(Duration::from_millis(200)).unwrap() {
            seen.push(text(&sample));
        }
    }
    seen.extend(drain(sub));
    seen
}

/// The Ok replies to a query on `key` (query timeout 1 s).
fn query(session: &Session, key: &str) -> Vec<String> {
    let replies = session
        .get(key)
        .timeout(Duration::from_secs(1))
        .wait()
        .expect("get");
    let mut out = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(5);
    while let Some(left) = deadline.checked_duration_since(Instant::now()) {
        match replies.recv_timeout(left) {
            Ok(Some(reply)) => {
                if let Ok(sample) = reply.result() {
                    out.push(text(sample));
                }
            }
            // Ok(None): our own deadline; Err: the query is finished (channel closed).
            Ok(None) | Err(_) => break,
        }
    }
    out
}

/// Repeats `query` until it gets a reply.
fn query_until_reply(session: &Session, key: &str) -> Vec<String> {
    let deadline = Instant::now() + PATIENCE;
    loop {
        let replies = query(session, key);
        if !replies.is_empty() || Instant::now() > deadline {
            return replies;
        }
    }
}

/// A queryable in `session` answering `reply` on `key`.
fn serve(session: &Session, key: &'static str, reply: &'static str) -> zenoh::query::Queryable<()> {
    session
        .declare_queryable(key)
        .callback(move |q| {
            q.reply(key, reply).wait().expect("reply");
        })
        .wait()
        .expect("declare_queryable")
}

#[test]
fn every_config_file_loads() {
    let mut names: Vec<PathBuf> = std::fs::read_dir(config_dir())
        .expect("configs/zenoh exists")
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "json5"))
        .collect();
    names.sort();
    let expected = ["observer", "operator", "robot-routed", "robot", "router"];
    for stem in expected {
        assert!(
            names.iter().any(|p| p.file_stem().unwrap() == stem),
            "configs/zenoh/{stem}.json5 is missing"
        );
    }
    for path in &names {
        let config =
            Config::from_file(path).unwrap_or_else(|e| panic!("{}: does not load: {e}", path.display()));
        let multicast = config.get_json("scouting/multicast/enabled").unwrap();
        assert_eq!(
            multicast,
            "false",
            "{}: multicast scouting must be off",
            path.display()
        );
    }
    // A broken file is an error, not a default config.
    let broken = std::env::temp_dir().join(format!("cdpr-zenoh-broken-{}.json5", std::process::id()));
    std::fs::write(&broken, "{ mode: \"peer\", access_control: { enabled: tru } }").unwrap();
    assert!(
        Config::from_file(&broken).is_err(),
        "a malformed file must not load"
    );
    std::fs::remove_file(&broken).unwrap();
}

#[test]
fn credentials_file_matches_the_client_configs() {
    let dict = std::fs::read_to_string(config_dir().join("credentials.txt")).unwrap();
    let pairs: Vec<(&str, &str)> = dict.lines().filter_map(|l| l.split_once(':')).collect();
    for name in [
        "operator.json5",
        "observer.json5",
        "robot.json5",
        "robot-routed.json5",
    ] {
        let config = load(name);
        let user: String =
            serde_json::from_str(&config.get_json("transport/auth/usrpwd/user").unwrap()).unwrap();
        let password: String =
            serde_json::from_str(&config.get_json("transport/auth/usrpwd/password").unwrap()).unwrap();
        assert!(
            pairs.contains(&(user.as_str(), password.as_str())),
            "{name}: {user} not in credentials.txt"
        );
        assert!(
            password.starts_with("EXAMPLE-"),
            "{name}: example passwords are marked as such"
        );
    }
}

#[test]
fn robot_acl_lets_operators_command_and_observers_only_watch() {
    let endpoint = tcp(17511);
    let robot = open(robot_config(&endpoint), "robot");
    let cmd = subscribe(&robot, "cdpr/test/cmd/velocity");
    let tokens = robot
        .liveliness()
        .declare_subscriber("cdpr/test/operators/**")
        .wait()
        .unwrap();
    let _status = serve(&robot, "cdpr/test/status", "status-reply");
    let _control = serve(&robot, "cdpr/test/control", "control-reply");
    let _player = serve(&robot, "cdpr/test/player/control", "player-reply");

    let operator = open(client_config("operator.json5", &endpoint), "operator");
    let observer = open(client_config("observer.json5", &endpoint), "observer");

    // The operator's command reaches the robot.
    let before = put_until_received(&operator, "cdpr/test/cmd/velocity", "from-operator", &cmd)
        .unwrap_or_else(|seen| panic!("operator's put never reached the robot (saw {seen:?})"));
    assert!(before.iter().all(|s| s == "from-operator"), "{before:?}");

    // The observer's command is refused by Zenoh, although the same route works.
    let seen = put_for_grace(&observer, "cdpr/test/cmd/velocity", "from-observer", &cmd);
    assert!(
        !seen.iter().any(|s| s == "from-observer"),
        "observer's put arrived: {seen:?}"
    );

    // The observer still receives the robot's telemetry.
    let state = subscribe(&observer, "cdpr/test/state");
    put_until_received(&robot, "cdpr/test/state", "telemetry", &state)
        .unwrap_or_else(|seen| panic!("observer never received state (saw {seen:?})"));

    // Queries: status for both, control for operators only.
    assert_eq!(query_until_reply(&observer, "cdpr/test/status"), ["status-reply"]);
    assert_eq!(
        query_until_reply(&operator, "cdpr/test/control"),
        ["control-reply"]
    );
    assert!(
        query(&observer, "cdpr/test/control").is_empty(),
        "observer got a control reply"
    );
    // A player's controls: operators only.
    assert_eq!(
        query_until_reply(&operator, "cdpr/test/player/control"),
        ["player-reply"]
    );
    assert!(query(&observer, "cdpr/test/player/control").is_empty());

    // Liveliness: an operator's token is seen by the robot, an observer's is not.
    let _op_token = operator
        .liveliness()
        .declare_token("cdpr/test/operators/op1")
        .wait()
        .unwrap();
    let sample = tokens
        .recv_timeout(PATIENCE)
        .unwrap()
        .expect("operator's token reaches the robot");
    assert_eq!(
        (sample.key_expr().as_str(), sample.kind()),
        ("cdpr/test/operators/op1", SampleKind::Put)
    );
    let _spy_token = observer
        .liveliness()
        .declare_token("cdpr/test/operators/spy")
        .wait()
        .unwrap();
    let late = tokens.recv_timeout(GRACE).unwrap();
    assert!(
        late.is_none(),
        "observer's token arrived: {:?}",
        late.map(|s| s.key_expr().to_string())
    );

    // Nothing of the observer's ever arrived on the command key.
    assert!(!drain(&cmd).iter().any(|s| s == "from-observer"));
}

/// The control experiment: with the access control switched off, the same observer put does
/// arrive, so its absence above is Zenoh's ACL at work and not a routing delay.
#[test]
fn without_acl_the_observer_put_would_arrive() {
    let endpoint = tcp(17512);
    let mut config = robot_config(&endpoint);
    set(&mut config, "access_control/enabled", "false");
    let robot = open(config, "robot without ACL");
    let cmd = subscribe(&robot, "cdpr/test/cmd/velocity");
    let observer = open(client_config("observer.json5", &endpoint), "observer");
    put_until_received(&observer, "cdpr/test/cmd/velocity", "from-observer", &cmd)
        .unwrap_or_else(|seen| panic!("without ACL the observer's put should arrive (saw {seen:?})"));
}

#[test]
fn wrong_or_missing_credentials_cannot_open_a_session() {
    let endpoint = tcp(17513);
    let robot = open(robot_config(&endpoint), "robot");
    let cmd = subscribe(&robot, "cdpr/test/cmd/velocity");

    // Sanity: the right credentials work on this listener.
    drop(open(client_config("operator.json5", &endpoint), "operator"));

    let mut wrong_password = client_config("operator.json5", &endpoint);
    set(
        &mut wrong_password,
        "transport/auth/usrpwd/password",
        "\"not-the-password\"",
    );
    let mut unknown_user = client_config("operator.json5", &endpoint);
    set(&mut unknown_user, "transport/auth/usrpwd/user", "\"mallory\"");
    let mut no_credentials = Config::default();
    set(&mut no_credentials, "mode", "\"client\"");
    set(&mut no_credentials, "scouting/multicast/enabled", "false");
    set(
        &mut no_credentials,
        "connect/endpoints",
        &format!("[{}]", json_str(&endpoint)),
    );

    for (what, config) in [
        ("wrong password", wrong_password),
        ("unknown user", unknown_user),
        ("no credentials", no_credentials),
    ] {
        // Client mode: the only endpoint refuses the handshake, so open itself fails.
        match zenoh::open(config).wait() {
            Ok(_) => panic!("{what}: a client session opened"),
            Err(e) => eprintln!("{what}: zenoh::open refused as expected: {e}"),
        }
    }

    // A peer-mode session with a wrong password does open (peers do not require their connect
    // endpoints by default), but it is not connected to the robot and nothing it puts arrives.
    let mut peer = client_config("operator.json5", &endpoint);
    set(&mut peer, "mode", "\"peer\"");
    set(&mut peer, "listen/endpoints", "[]");
    set(
        &mut peer,
        "transport/auth/usrpwd/password",
        "\"not-the-password\"",
    );
    let peer = open(peer, "peer with a wrong password");
    let seen = put_for_grace(&peer, "cdpr/test/cmd/velocity", "from-impostor", &cmd);
    assert!(seen.is_empty(), "{seen:?}");
    assert_eq!(
        peer.info().peers_zid().wait().count(),
        0,
        "the impostor peer has a connection"
    );
    assert_eq!(
        peer.info().routers_zid().wait().count(),
        0,
        "the impostor peer has a connection"
    );
}

#[test]
fn through_the_router_operators_command_and_observers_cannot() {
    let endpoint = tcp(17514);
    let mut router = load("router.json5");
    set(
        &mut router,
        "listen/endpoints",
        &format!("[{}]", json_str(&endpoint)),
    );
    let router = open(router, "router");

    let mut robot = load("robot-routed.json5");
    set(
        &mut robot,
        "connect/endpoints",
        &format!("[{}]", json_str(&endpoint)),
    );
    let robot = open(robot, "routed robot");
    let cmd = subscribe(&robot, "cdpr/test/cmd/velocity");
    let _status = serve(&robot, "cdpr/test/status", "status-reply");

    let operator = open(client_config("operator.json5", &endpoint), "operator");
    let observer = open(client_config("observer.json5", &endpoint), "observer");
    // An observer may watch the commands (an audit log, a remote recording) ... (A second
    // session: a session's own puts reach its own subscribers without the router.)
    let watcher = open(client_config("observer.json5", &endpoint), "watching observer");
    let audit = subscribe(&watcher, "cdpr/test/cmd/**");

    put_until_received(&operator, "cdpr/test/cmd/velocity", "from-operator", &cmd)
        .unwrap_or_else(|seen| panic!("operator → router → robot failed (saw {seen:?})"));
    put_until_received(&operator, "cdpr/test/cmd/velocity", "from-operator", &audit)
        .unwrap_or_else(|seen| panic!("the observer never saw the operator's command (saw {seen:?})"));
    // ... but not send one, neither to the robot nor to another observer.
    let seen = put_for_grace(&observer, "cdpr/test/cmd/velocity", "from-observer", &cmd);
    assert!(
        !seen.iter().any(|s| s == "from-observer"),
        "observer's put arrived: {seen:?}"
    );
    assert!(!drain(&audit).iter().any(|s| s == "from-observer"));

    // Telemetry and status flow robot → router → observer.
    let state = subscribe(&observer, "cdpr/test/state");
    put_until_received(&robot, "cdpr/test/state", "telemetry", &state)
        .unwrap_or_else(|seen| panic!("observer never received state through the router (saw {seen:?})"));
    assert_eq!(query_until_reply(&observer, "cdpr/test/status"), ["status-reply"]);

    // The router refuses bad credentials too.
    let mut wrong = client_config("operator.json5", &endpoint);
    set(
        &mut wrong,
        "transport/auth/usrpwd/password",
        "\"not-the-password\"",
    );
    assert!(
        zenoh::open(wrong).wait().is_err(),
        "the router accepted a wrong password"
    );
    drop(router);
}

/// Runs openssl with `args` in `dir`; panics with its stderr on failure.
fn openssl(dir: &Path, args: &[&str]) {
    let out = Command::new("openssl")
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run openssl");
    assert!(
        out.status.success(),
        "openssl {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// A test CA, a server certificate for 127.0.0.1 (CN `robot`) and a client certificate
/// (CN `operator1`), with the commands docs/security.md gives. None if openssl is missing.
fn make_certs(name: &str) -> Option<PathBuf> {
    if Command::new("openssl").arg("version").output().is_err() {
        eprintln!("SKIPPED: openssl is not installed, TLS is not tested");
        return None;
    }
    let dir = std::env::temp_dir().join(format!("cdpr-zenoh-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let ec = [
        "-newkey",
        "ec",
        "-pkeyopt",
        "ec_paramgen_curve:prime256v1",
        "-noenc",
    ];
    let ca = [
        &["req", "-x509"][..],
        &ec,
        &[
            "-keyout",
            "ca-key.pem",
            "-out",
            "ca.pem",
            "-days",
            "2",
            "-subj",
            "/CN=cdpr-test-ca",
        ],
        &[
            "-addext",
            "basicConstraints=critical,CA:TRUE",
            "-addext",
            "keyUsage=critical,keyCertSign,cRLSign",
        ],
    ]
    .concat();
    openssl(&dir, &ca);
    for (cn, ext) in [
        (
            "robot",
            "subjectAltName=IP:127.0.0.1,DNS:localhost\nextendedKeyUsage=serverAuth\n",
        ),
        ("operator1", "extendedKeyUsage=clientAuth\n"),
    ] {
        std::fs::write(dir.join(format!("{cn}.ext")), ext).unwrap();
        let key = format!("{cn}-key.pem");
        let csr = format!("{cn}.csr");
        let subj = format!("/CN={cn}");
        openssl(
            &dir,
            &[
                &["req"][..],
                &ec,
                &["-keyout", &key, "-out", &csr, "-subj", &subj],
            ]
            .concat(),
        );
        let (pem, ext) = (format!("{cn}.pem"), format!("{cn}.ext"));
        openssl(
            &dir,
            &[
                "x509",
                "-req",
                "-in",
                &csr,
                "-CA",
                "ca.pem",
                "-CAkey",
                "ca-key.pem",
                "-set_serial",
                "2",
                "-days",
                "2",
                "-out",
                &pem,
                "-extfile",
                &ext,
            ],
        );
    }
    Some(dir)
}

fn path_json(dir: &Path, file: &str) -> String {
    json_str(dir.join(file).to_str().unwrap())
}

#[test]
fn operator_over_tls() {
    let Some(dir) = make_certs("tls") else { return };
    let endpoint = "tls/127.0.0.1:17515";
    let mut robot = robot_config(endpoint);
    set(
        &mut robot,
        "transport/link/tls/listen_certificate",
        &path_json(&dir, "robot.pem"),
    );
    set(
        &mut robot,
        "transport/link/tls/listen_private_key",
        &path_json(&dir, "robot-key.pem"),
    );
    let robot = open(robot, "robot (TLS listener)");
    let cmd = subscribe(&robot, "cdpr/test/cmd/velocity");

    let mut operator = client_config("operator.json5", endpoint);
    set(
        &mut operator,
        "transport/link/tls/root_ca_certificate",
        &path_json(&dir, "ca.pem"),
    );
    let operator = open(operator, "operator (TLS)");
    put_until_received(&operator, "cdpr/test/cmd/velocity", "over-tls", &cmd)
        .unwrap_or_else(|seen| panic!("operator's put over TLS never arrived (saw {seen:?})"));

    // A client that does not trust the CA cannot connect.
    let untrusting = client_config("operator.json5", endpoint);
    assert!(
        zenoh::open(untrusting).wait().is_err(),
        "a client without the CA connected over TLS"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn operator_over_mtls() {
    let Some(dir) = make_certs("mtls") else { return };
    let endpoint = "tls/127.0.0.1:17516";
    let mut robot = robot_config(endpoint);
    set(
        &mut robot,
        "transport/link/tls/listen_certificate",
        &path_json(&dir, "robot.pem"),
    );
    set(
        &mut robot,
        "transport/link/tls/listen_private_key",
        &path_json(&dir, "robot-key.pem"),
    );
    set(
        &mut robot,
        "transport/link/tls/root_ca_certificate",
        &path_json(&dir, "ca.pem"),
    );
    set(&mut robot, "transport/link/tls/enable_mtls", "true");
    let robot = open(robot, "robot (mTLS listener)");
    let cmd = subscribe(&robot, "cdpr/test/cmd/velocity");

    let mut operator = client_config("operator.json5", endpoint);
    set(
        &mut operator,
        "transport/link/tls/root_ca_certificate",
        &path_json(&dir, "ca.pem"),
    );
    let without_cert = operator.clone();
    // The connecting side presents its certificate only if enable_mtls is set on it too.
    set(&mut operator, "transport/link/tls/enable_mtls", "true");
    set(
        &mut operator,
        "transport/link/tls/connect_certificate",
        &path_json(&dir, "operator1.pem"),
    );
    set(
        &mut operator,
        "transport/link/tls/connect_private_key",
        &path_json(&dir, "operator1-key.pem"),
    );
    let operator = open(operator, "operator (mTLS)");
    put_until_received(&operator, "cdpr/test/cmd/velocity", "over-mtls", &cmd)
        .unwrap_or_else(|seen| panic!("operator's put over mTLS never arrived (saw {seen:?})"));

    // Without a client certificate the mTLS listener refuses the client.
    assert!(
        zenoh::open(without_cert).wait().is_err(),
        "a client without a certificate connected (mTLS)"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
