//! Decoding refuses every bad payload with the right kind and field and never panics. (What
//! a decoded request becomes, ids checked, is tested with the bridge's JSON front-end,
//! `cdpr_zenoh::frontend::json`.)

use cdpr_json::*;
use cdpr_msgs::Reason;
use proptest::prelude::*;
use serde_json::{json, Value};
use DecodeErrorKind as K;

fn err<T: serde::de::DeserializeOwned + std::fmt::Debug>(payload: &str) -> (String, K) {
    let e = decode::<T>(payload.as_bytes()).expect_err(payload);
    (e.field, e.kind)
}

fn velocity_err(payload: &str) -> (String, K) {
    err::<VelocityCommand>(payload)
}

fn f(field: &str, kind: K) -> (String, K) {
    (field.to_owned(), kind)
}

const VALID: &str = r#"{"operator":"alice","seq":3,"plate_linear_velocity":[0.1,0.2,0.3]}"#;

#[test]
fn valid_velocity_command_decodes_with_defaults() {
    let c: VelocityCommand = decode(VALID.as_bytes()).unwrap();
    assert_eq!(c.operator, "alice");
    assert_eq!(c.seq, Some(3));
    assert_eq!(c.plate_linear_velocity, [0.1, 0.2, 0.3]);
    assert_eq!(
        (c.plate_angular_velocity, c.sphere_angular_velocity),
        ([0.0; 3], [0.0; 3])
    );
}

#[test]
fn display_names_the_field() {
    let e = decode::<VelocityCommand>(br#"{"operator":"a","plate_linear_velocity":[1,"x",3]}"#).unwrap_err();
    assert_eq!(
        e.to_string(),
        r#"field `plate_linear_velocity[1]`: invalid type: string "x", expected f64"#
    );
    let e = decode::<VelocityCommand>(b"[").unwrap_err();
    assert!(e.to_string().starts_with("payload: "), "{e}");
}

#[test]
fn each_kind_names_its_field() {
    assert_eq!(
        velocity_err(r#"{"plate_linear_velocity":[1,2,3]}"#),
        f("operator", K::MissingField)
    );
    assert_eq!(
        velocity_err(r#"{"operator":"a"}"#),
        f("plate_linear_velocity", K::MissingField)
    );
    assert_eq!(
        velocity_err(r#"{"operator":"a","plate_linear_velocity":[1,2,3],"speed":1}"#),
        f("speed", K::UnknownField)
    );
    assert_eq!(
        velocity_err(r#"{"operator":7,"plate_linear_velocity":[1,2,3]}"#),
        f("operator", K::WrongType)
    );
    assert_eq!(
        velocity_err(r#"{"operator":"a","plate_linear_velocity":[1,2,null]}"#),
        f("plate_linear_velocity[2]", K::WrongType)
    );
    assert_eq!(
        velocity_err(r#"{"operator":"a","plate_linear_velocity":[1,2]}"#),
        f("plate_linear_velocity", K::InvalidValue)
    );
    assert_eq!(
        velocity_err(r#"{"operator":"a","plate_linear_velocity":[1,2,3,4]}"#),
        f("plate_linear_velocity", K::InvalidValue)
    );
    assert_eq!(
        velocity_err(r#"{"operator":"a","seq":-1,"plate_linear_velocity":[1,2,3]}"#),
        f("seq", K::OutOfRange)
    );
    assert_eq!(
        velocity_err(r#"{"operator":"a","seq":4294967296,"plate_linear_velocity":[1,2,3]}"#),
        f("seq", K::OutOfRange)
    );
    assert_eq!(
        velocity_err(r#"{"operator":"a","seq":1.5,"plate_linear_velocity":[1,2,3]}"#),
        f("seq", K::WrongType)
    );
    assert_eq!(
        velocity_err(r#"{"operator":"a","plate_linear_velocity":[1,2,3]} {}"#),
        f("", K::Syntax)
    );
    assert_eq!(velocity_err(r#"{"operator":"a","#), f("", K::Syntax));
    assert_eq!(velocity_err(""), f("", K::Syntax));
    assert_eq!(velocity_err("[1,2,3]"), f("", K::WrongType));
    assert_eq!(
        err::<ControlRequest>(r#"{"operator":"a","action":"grab"}"#),
        f("action", K::InvalidValue)
    );
    assert_eq!(
        err::<StatusReply>(r#"{"robot":"r","bridge_version":"1","playback":false,"counters":{}}"#),
        f("counters.commands_forwarded", K::MissingField)
    );
    assert_eq!(
        err::<ConfigReply>(
            r#"{"robot":"r","toml":"","t_min":1,"t_max":2,"workspace_min":[0,0,0],
            "workspace_max":[1,1,1],"exit_points":[[0,0,0],[0,0,0],[0,0,0],[0,0,0],[0,0,0],[0,0,0],[0,0,0],[0,0,"z"]]}"#
        ),
        f("exit_points[7][2]", K::WrongType)
    );
}

#[test]
fn not_utf8_and_too_large_are_refused_before_parsing() {
    assert_eq!(
        decode::<HoldCommand>(b"{\"operator\":\"\xff\"}")
            .unwrap_err()
            .kind,
        K::NotUtf8
    );
    let mut big = VALID.as_bytes().to_vec();
    big.resize(MAX_PAYLOAD_BYTES, b' ');
    assert!(
        decode::<VelocityCommand>(&big).is_ok(),
        "exactly the limit is accepted"
    );
    big.push(b' ');
    let e = decode::<VelocityCommand>(&big).unwrap_err();
    assert_eq!((e.field.as_str(), e.kind), ("", K::TooLarge));
}

/// Every way a non-finite number could arrive is refused, naming the field, so every f64
/// of a decoded value is finite.
#[test]
fn non_finite_and_huge_numbers_are_refused() {
    for (literal, kind) in [
        ("1e999", K::OutOfRange),
        ("-1e999", K::OutOfRange),
        ("1.8e308", K::OutOfRange),
        ("NaN", K::NonFinite),
        ("nan", K::NonFinite),
        ("Infinity", K::NonFinite),
        ("-Infinity", K::NonFinite),
        ("inf", K::NonFinite),
    ] {
        let p = format!(
            r#"{{"operator":"a","plate_linear_velocity":[1,2,3],"sphere_angular_velocity":[0,{literal},0]}}"#
        );
        assert_eq!(
            velocity_err(&p),
            f("sphere_angular_velocity[1]", kind),
            "{literal}"
        );
        let p = format!(r#"{{"operator":"a","position":[1,2,3],"duration_s":{literal}}}"#);
        assert_eq!(err::<PoseCommand>(&p), f("duration_s", kind), "{literal}");
    }
    // The largest finite f64 is fine.
    let p = r#"{"operator":"a","position":[1,2,3],"duration_s":1.7976931348623157e308}"#;
    assert_eq!(decode::<PoseCommand>(p.as_bytes()).unwrap().duration_s, f64::MAX);
}

#[test]
fn each_key_suffix_names_one_kind() {
    for kind in CommandKind::ALL {
        assert_eq!(CommandKind::from_key_suffix(kind.key_suffix()), Some(kind));
    }
    assert_eq!(CommandKind::from_key_suffix("Velocity"), None);
}

/// Decodes `bytes` as the request type of `kind` (the bridge's front-end picks it by key).
fn decode_kind(kind: CommandKind, bytes: &[u8]) -> Result<(), DecodeError> {
    match kind {
        CommandKind::Velocity => decode::<VelocityCommand>(bytes).map(drop),
        CommandKind::Pose => decode::<PoseCommand>(bytes).map(drop),
        CommandKind::Trajectory => decode::<TrajectoryCommand>(bytes).map(drop),
        CommandKind::Hold => decode::<HoldCommand>(bytes).map(drop),
        CommandKind::Estop => decode::<EstopCommand>(bytes).map(drop),
        CommandKind::Reset => decode::<ResetCommand>(bytes).map(drop),
    }
}

#[test]
fn reasons_and_error_replies() {
    assert_eq!(reason_for(K::NonFinite), Reason::NonFiniteCommand);
    assert_eq!(reason_for(K::OutOfRange), Reason::OutOfRangeCommand);
    for kind in K::ALL
        .into_iter()
        .filter(|k| !matches!(k, K::NonFinite | K::OutOfRange))
    {
        assert_eq!(reason_for(kind), Reason::InvalidPayload, "{kind}");
    }
    let names: std::collections::HashSet<_> = K::ALL.iter().map(|k| k.as_str()).collect();
    assert_eq!(names.len(), K::ALL.len());
    let e = decode::<HoldCommand>(b"{}").unwrap_err();
    let r = ErrorReply::from(&e);
    assert_eq!(
        (r.error.as_str(), r.field.as_deref(), r.reason.as_str()),
        ("invalid_payload", Some("operator"), "missing_field")
    );
    assert_eq!(r.message, "field `operator`: missing field `operator`");
    let r = ErrorReply::from(&decode::<HoldCommand>(b"{").unwrap_err());
    assert_eq!((r.field, r.reason.as_str()), (None, "syntax"));
}

fn valid_value() -> Value {
    json!({"operator": "alice", "seq": 3, "plate_linear_velocity": [0.1, 0.2, 0.3],
        "plate_angular_velocity": [0.0, 0.0, 0.0], "sphere_angular_velocity": [0.0, 0.0, 1.0]})
}

const ARRAYS: [&str; 3] = [
    "plate_linear_velocity",
    "plate_angular_velocity",
    "sphere_angular_velocity",
];

proptest! {
    #[test]
    fn decode_never_panics_on_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..256)) {
        for kind in CommandKind::ALL {
            let _ = decode_kind(kind, &bytes);
        }
        let _ = decode::<ControlRequest>(&bytes);
        let _ = decode::<PoseCheckRequest>(&bytes);
    }

    #[test]
    fn decode_never_panics_on_json_like_text(text in r#"[\[\]{}",:0-9a-zA-Z_ .eE+\-\\\n]{0,120}"#) {
        for kind in CommandKind::ALL {
            let _ = decode_kind(kind, text.as_bytes());
        }
        let _ = decode::<ControlRequest>(text.as_bytes());
        let _ = decode::<PoseCheckRequest>(text.as_bytes());
    }

    #[test]
    fn decode_never_panics_on_near_valid_text(cut in 0..VALID.len(), insert in r#"[\[\]{}",:0-9a-z\-]{0,6}"#) {
        let text = format!("{}{insert}{}", &VALID[..cut], &VALID[cut..]);
        for kind in CommandKind::ALL {
            let _ = decode_kind(kind, text.as_bytes());
        }
    }

    #[test]
    fn dropping_a_required_field_names_it(which in 0..2usize) {
        let key = ["operator", "plate_linear_velocity"][which];
        let mut v = valid_value();
        v.as_object_mut().unwrap().remove(key);
        prop_assert_eq!(velocity_err(&v.to_string()), f(key, K::MissingField));
    }

    #[test]
    fn dropping_an_optional_field_is_fine(which in 0..3usize) {
        let key = ["seq", "plate_angular_velocity", "sphere_angular_velocity"][which];
        let mut v = valid_value();
        v.as_object_mut().unwrap().remove(key);
        prop_assert!(decode::<VelocityCommand>(v.to_string().as_bytes()).is_ok());
    }

    #[test]
    fn an_unknown_field_is_named(key in "[a-z_]{1,12}") {
        prop_assume!(!valid_value().as_object().unwrap().contains_key(&key));
        let mut v = valid_value();
        v[&key] = json!(1);
        prop_assert_eq!(velocity_err(&v.to_string()), f(&key, K::UnknownField));
    }

    #[test]
    fn a_wrong_type_is_named(which in 0..3usize, index in 0..3usize, s in "[a-z]{0,5}") {
        let mut v = valid_value();
        v[ARRAYS[which]][index] = json!(s);
        prop_assert_eq!(velocity_err(&v.to_string()), f(&format!("{}[{index}]", ARRAYS[which]), K::WrongType));
        let mut v = valid_value();
        v["operator"] = json!([s]);
        prop_assert_eq!(velocity_err(&v.to_string()), f("operator", K::WrongType));
        let mut v = valid_value();
        v["seq"] = json!(s);
        prop_assert_eq!(velocity_err(&v.to_string()), f("seq", K::WrongType));
    }

    #[test]
    fn a_huge_number_is_named(which in 0..3usize, index in 0..3usize, exp in 309..5000u32, neg in any::<bool>()) {
        let mut v = valid_value();
        v[ARRAYS[which]][index] = json!("HUGE");
        let sign = if neg { "-" } else { "" };
        let text = v.to_string().replace("\"HUGE\"", &format!("{sign}1e{exp}"));
        prop_assert_eq!(velocity_err(&text), f(&format!("{}[{index}]", ARRAYS[which]), K::OutOfRange));
    }

    #[test]
    fn any_finite_number_is_kept_exactly(x in proptest::num::f64::NORMAL | proptest::num::f64::SUBNORMAL
        | proptest::num::f64::ZERO | proptest::num::f64::POSITIVE | proptest::num::f64::NEGATIVE) {
        let mut v = valid_value();
        v["plate_linear_velocity"][1] = json!(x);
        let c: VelocityCommand = decode(v.to_string().as_bytes()).unwrap();
        prop_assert_eq!(c.plate_linear_velocity[1].to_bits(), x.to_bits());
    }
}
