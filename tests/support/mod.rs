//! Shared by the cross-process tests: child processes that are killed (and whose logs are
//! shown) if a test fails, and bounded waits. No timing asserts: every wait has a generous
//! timeout and only fails when the thing waited for never happens.

#![allow(dead_code)]

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

pub const TIMEOUT: Duration = Duration::from_secs(60);

pub fn lifting_loops() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/lifting-loops.toml")
}

/// `cdpr <sub>` (`sim` or `core`) on the lifting-loops robot at home (2, 1.75, 1.6) on
/// iceoryx2 prefix `prefix`, logging to `dir/<name>.log`.
pub fn spawn_lifting_loops(name: &str, sub: &str, prefix: &str, dir: &Path) -> Proc {
    let cfg = lifting_loops();
    let args = [
        sub,
        "--config",
        cfg.to_str().unwrap(),
        "--home",
        "2,1.75,1.6",
        "--iceoryx-prefix",
        prefix,
    ];
    Proc::spawn(name, &args, dir)
}

/// A `cdpr` child process; killed on drop, with its stderr printed (seen when a test fails).
pub struct Proc {
    pub name: String,
    child: Option<Child>,
    log: PathBuf,
}

impl Proc {
    /// `cdpr <args>`, stdout and stderr to a log file in `dir`, in the test's own working
    /// directory (the package root).
    pub fn spawn(name: &str, args: &[&str], dir: &Path) -> Self {
        Self::spawn_in(name, args, dir, Path::new(env!("CARGO_MANIFEST_DIR")))
    }

    /// [`Self::spawn`] with `cwd` as the working directory: a user's, away from the repo.
    pub fn spawn_in(name: &str, args: &[&str], dir: &Path, cwd: &Path) -> Self {
        let log = dir.join(format!("{name}.log"));
        let f = std::fs::File::create(&log).unwrap();
        let child = Command::new(env!("CARGO_BIN_EXE_cdpr"))
            .current_dir(cwd)
            .args(args)
            .stdin(Stdio::null())
            .stdout(f.try_clone().unwrap())
            .stderr(f)
            .env("RUST_LOG", "info")
            .spawn()
            .expect("spawn cdpr");
        Self {
            name: name.to_string(),
            child: Some(child),
            log,
        }
    }

    pub fn log(&self) -> String {
        std::fs::read_to_string(&self.log).unwrap_or_default()
    }

    pub fn pid(&self) -> u32 {
        self.child.as_ref().map(|c| c.id()).unwrap_or(0)
    }

    pub fn signal(&self, sig: &str) {
        let ok = Command::new("kill")
            .args([&format!("-{sig}"), &self.pid().to_string()])
            .status()
            .unwrap();
        assert!(ok.success());
    }

    /// Sends `sig` and waits (bounded) for the exit; returns whether it exited with success.
    pub fn stop(&mut self, sig: &str) -> bool {
        self.signal(sig);
        let mut child = self.child.take().unwrap();
        let start = Instant::now();
        loop {
            if let Some(status) = child.try_wait().unwrap() {
                return status.success();
            }
            assert!(
                start.elapsed() < TIMEOUT,
                "{} did not exit after SIG{sig}",
                self.name
            );
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        if let Some(mut c) = self.child.take() {
            let status = c.try_wait();
            let _ = c.kill();
            let _ = c.wait();
            let mut log = String::new();
            if let Ok(mut f) = std::fs::File::open(&self.log) {
                let _ = f.read_to_string(&mut log);
            }
            eprintln!("--- {} (status before kill: {status:?}) log:\n{log}", self.name);
        }
    }
}

/// A fresh temp directory for one test's logs.
pub fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("cdpr-test-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Polls `f` until it returns `Some`, failing after [`TIMEOUT`] with `what`.
pub fn wait_for<T>(what: &str, mut f: impl FnMut() -> Option<T>) -> T {
    let start = Instant::now();
    loop {
        if let Some(v) = f() {
            return v;
        }
        assert!(start.elapsed() < TIMEOUT, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(10));
    }
}

impl Proc {
    /// Waits (bounded) for the process to exit by itself; returns whether it succeeded.
    pub fn wait_exit(&mut self) -> bool {
        let mut child = self.child.take().unwrap();
        let start = Instant::now();
        loop {
            if let Some(status) = child.try_wait().unwrap() {
                return status.success();
            }
            if start.elapsed() > TIMEOUT {
                let _ = child.kill();
                let _ = child.wait();
                panic!("{} did not exit by itself:\n{}", self.name, self.log());
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

/// Runs the `cdpr` binary under test in the repository root.
pub fn cdpr(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_cdpr"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run cdpr")
}

/// Runs `cdpr` and returns its stdout, failing the test with both outputs if it fails.
pub fn ok(args: &[&str]) -> String {
    let o = cdpr(args);
    assert!(
        o.status.success(),
        "cdpr {args:?} failed:\n{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout).unwrap()
}

/// The channel of `stream` of robot `robot` in `cdpr info --json` output.
pub fn channel<'a>(info: &'a serde_json::Value, robot: &str, stream: &str) -> &'a serde_json::Value {
    let topic = format!("/cdpr/{robot}/{stream}");
    info["channels"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["topic"] == topic.as_str())
        .unwrap_or_else(|| panic!("no channel {topic} in {info:#}"))
}

pub mod operator;
pub mod truth;

/// Whether `python3` can `import modules`; if not, the test is skipped (with `pip` as the
/// hint), unless CDPR_REQUIRE_PYTHON is set (CI), where it fails.
pub fn python_has(modules: &str, pip: &str) -> bool {
    let ok = Command::new("python3")
        .args(["-c", &format!("import {modules}")])
        .status()
        .map(|s| s.success())
        .unwrap_or(false);
    if !ok {
        assert!(
            std::env::var_os("CDPR_REQUIRE_PYTHON").is_none(),
            "CDPR_REQUIRE_PYTHON is set but `import {modules}` fails: pip install {pip}"
        );
        eprintln!("skipping: `import {modules}` failed (pip install {pip})");
    }
    ok
}

/// `cdpr up --headless -l ep EXTRA…` on an isolated iceoryx2 prefix (named `tag`), its
/// children's logs under `dir`, once it says it is up.
pub fn up_headless(tag: &str, ep: &str, extra: &[&str], dir: &Path) -> Proc {
    let ice = cdpr_testing::isolated_config(tag).unwrap();
    let prefix = ice.global.prefix.to_string();
    let logs = dir.join("children");
    let mut args = vec!["up", "--headless", "-l", ep];
    args.extend_from_slice(extra);
    args.extend(["--iceoryx-prefix", &prefix, "--log-dir", logs.to_str().unwrap()]);
    let up = Proc::spawn("up", &args, dir);
    wait_for("`cdpr up` to start", || {
        up.log().contains("Ctrl-C stops everything").then_some(())
    });
    up
}
