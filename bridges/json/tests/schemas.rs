//! The committed schemas equal the generated ones, and the schemas describe what the
//! decoders accept (checked structurally: no JSON Schema validator crate is available, so
//! a small one below covers exactly the keywords schemars emits for these types, and
//! refuses any other keyword rather than ignore it).

mod common;

use std::path::PathBuf;

use serde_json::{json, Map, Value};

const REGENERATE: &str = "UPDATE_SCHEMAS=1 cargo test -p cdpr-json --test schemas";

fn dir() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs/schemas"))
}

#[test]
fn schemas_match_committed() {
    let dir = dir();
    let update = std::env::var_os("UPDATE_SCHEMAS").is_some_and(|v| v == "1");
    if update {
        std::fs::create_dir_all(&dir).unwrap();
    }
    let mut stale = Vec::new();
    for s in cdpr_json::schemas() {
        let path = dir.join(&s.file_name);
        if update {
            std::fs::write(&path, s.contents()).unwrap();
            continue;
        }
        match std::fs::read_to_string(&path) {
            Ok(text) if text == s.contents() => {}
            Ok(_) => stale.push(format!("{} differs", path.display())),
            Err(e) => stale.push(format!("{} cannot be read: {e}", path.display())),
        }
    }
    assert!(
        stale.is_empty(),
        "committed schemas are out of date:\n  {}\nregenerate with: {REGENERATE}",
        stale.join("\n  ")
    );
}

#[test]
fn no_stale_schema_files() {
    let expected: Vec<String> = cdpr_json::schemas().into_iter().map(|s| s.file_name).collect();
    let mut extra = Vec::new();
    for entry in std::fs::read_dir(dir()).unwrap() {
        let entry = entry.unwrap();
        let name = entry.file_name().into_string().unwrap();
        // Sub-folders hold other crates' schemas (design/: cdpr-design's, tested there).
        if entry.file_type().unwrap().is_dir() {
            continue;
        }
        if name != "README.md" && !expected.contains(&name) {
            extra.push(name);
        }
    }
    assert!(
        extra.is_empty(),
        "files in configs/schemas that no type generates: {extra:?}; delete them"
    );
}

#[test]
fn readme_lists_every_schema() {
    let readme = std::fs::read_to_string(dir().join("README.md")).unwrap();
    for s in cdpr_json::schemas() {
        assert!(
            readme.contains(&format!("`{}`", s.file_name)),
            "README.md does not list {}",
            s.file_name
        );
    }
}

#[test]
fn names_and_files_are_unique_and_consistent() {
    let all = cdpr_json::schemas();
    for (i, s) in all.iter().enumerate() {
        assert_eq!(s.file_name, format!("{}.schema.json", s.name));
        assert_eq!(s.schema["title"], json!(s.name));
        assert!(all[..i].iter().all(|o| o.name != s.name), "duplicate {}", s.name);
        let obj = s.schema.as_object().unwrap();
        assert_eq!(
            obj["additionalProperties"],
            json!(false),
            "{} must deny unknown fields",
            s.name
        );
        assert!(
            s.schema["description"].is_string(),
            "{} has no description",
            s.name
        );
    }
    assert_eq!(all.len(), 22);
}

/// The example of every schema is valid against it, and the decoder agrees with the
/// schema about which properties are required.
#[test]
fn examples_validate_and_required_matches_decoder() {
    for s in cdpr_json::schemas() {
        let example = common::example(s.name);
        let errors = validate(&s.schema, &s.schema, &example, s.name);
        assert!(
            errors.is_empty(),
            "{} example invalid: {errors:?}\n{example:#}",
            s.name
        );
        common::decode_as(s.name, example.to_string().as_bytes())
            .unwrap_or_else(|e| panic!("{} example does not decode: {e}", s.name));

        let required: Vec<&str> = s.schema["required"]
            .as_array()
            .map(|r| r.iter().map(|v| v.as_str().unwrap()).collect())
            .unwrap_or_default();
        for (key, _) in s.schema["properties"].as_object().unwrap() {
            let mut without = example.clone();
            if without.as_object_mut().unwrap().remove(key).is_none() {
                panic!(
                    "{} example lacks property {key}; give every property a value",
                    s.name
                );
            }
            let decoded = common::decode_as(s.name, without.to_string().as_bytes());
            let valid = validate(&s.schema, &s.schema, &without, s.name).is_empty();
            if required.contains(&key.as_str()) {
                let e = decoded.expect_err(&format!("{}: {key} is required but may be omitted", s.name));
                assert_eq!(
                    (e.field.as_str(), e.kind),
                    (key.as_str(), cdpr_json::DecodeErrorKind::MissingField)
                );
                assert!(!valid, "{}: validator accepts a missing {key}", s.name);
            } else {
                decoded.unwrap_or_else(|e| panic!("{}: {key} is optional in the schema, but {e}", s.name));
                assert!(valid, "{}: validator refuses a missing optional {key}", s.name);
            }
        }
    }
}

/// The validator is not a tautology: typical client mistakes fail it, and the decoder.
#[test]
fn mutated_examples_fail_schema_and_decoder() {
    for s in cdpr_json::schemas() {
        let example = common::example(s.name);
        let obj = example.as_object().unwrap();
        let mut mutants: Vec<(String, Value)> = Vec::new();
        let mut extra = obj.clone();
        extra.insert("no_such_field".into(), json!(1));
        mutants.push(("unknown field".into(), Value::Object(extra)));
        for (key, v) in obj {
            let wrong = match v {
                Value::String(_) | Value::Array(_) | Value::Object(_) => json!(true),
                _ => json!({"x": 1}),
            };
            let mut m = obj.clone();
            m.insert(key.clone(), wrong);
            mutants.push((format!("{key} of the wrong type"), Value::Object(m)));
            // Only a fixed-length array (a vector, the eight cables) is wrong one short; a
            // list (the trajectories a bridge offers) may have any length.
            let fixed = s.schema["properties"][key.as_str()].get("minItems").is_some();
            if let (Value::Array(items), true) = (v, fixed) {
                let mut m = obj.clone();
                m.insert(key.clone(), Value::Array(items[1..].to_vec()));
                mutants.push((format!("{key} one element short"), Value::Object(m)));
            }
        }
        for (what, m) in mutants {
            let errors = validate(&s.schema, &s.schema, &m, s.name);
            assert!(!errors.is_empty(), "{}: validator accepts {what}", s.name);
            let decoded = common::decode_as(s.name, m.to_string().as_bytes());
            assert!(decoded.is_err(), "{}: decoder accepts {what}", s.name);
        }
    }
}

#[test]
fn validator_checks_codes_and_ids() {
    let s = cdpr_json::schemas()
        .into_iter()
        .find(|s| s.name == "Telemetry")
        .unwrap();
    let mut t = common::example("Telemetry");
    t["mode"] = json!("unknown:17");
    assert!(validate(&s.schema, &s.schema, &t, "t").is_empty());
    t["mode"] = json!("flying");
    assert!(!validate(&s.schema, &s.schema, &t, "t").is_empty());
    t["mode"] = json!("hold");
    t["source_id"] = json!("a/b");
    assert!(!validate(&s.schema, &s.schema, &t, "t").is_empty());
    t["source_id"] = json!("seventeen-chars-x");
    assert!(!validate(&s.schema, &s.schema, &t, "t").is_empty());
}

/// Errors of `value` against `schema` (`root` resolves `$ref`s).
fn validate(root: &Value, schema: &Value, value: &Value, at: &str) -> Vec<String> {
    const KNOWN: &[&str] = &[
        "$schema",
        "$defs",
        "$ref",
        "title",
        "description",
        "default",
        "type",
        "enum",
        "const",
        "anyOf",
        "oneOf",
        "pattern",
        "minLength",
        "maxLength",
        "minimum",
        "maximum",
        "format",
        "properties",
        "required",
        "additionalProperties",
        "items",
        "minItems",
        "maxItems",
    ];
    let s = schema
        .as_object()
        .unwrap_or_else(|| panic!("{at}: schema is not an object"));
    let mut errors = Vec::new();
    let mut err = |m: String| errors.push(format!("{at}: {m}"));
    for key in s.keys() {
        assert!(
            KNOWN.contains(&key.as_str()),
            "{at}: validator does not support keyword {key}"
        );
    }
    if let Some(r) = s.get("$ref").and_then(Value::as_str) {
        let name = r.strip_prefix("#/$defs/").expect("only local $defs refs");
        return validate(root, &root["$defs"][name], value, at);
    }
    if let Some(t) = s.get("type") {
        let types: Vec<&str> = match t {
            Value::String(t) => vec![t.as_str()],
            Value::Array(ts) => ts.iter().map(|t| t.as_str().unwrap()).collect(),
            _ => panic!("{at}: bad type"),
        };
        if !types.iter().any(|t| type_matches(t, value)) {
            err(format!("{value} is not of type {types:?}"));
            return errors;
        }
    }
    if let Some(e) = s.get("enum").and_then(Value::as_array) {
        if !e.contains(value) {
            err(format!("{value} is not one of {e:?}"));
        }
    }
    if let Some(c) = s.get("const") {
        if c != value {
            err(format!("{value} is not {c}"));
        }
    }
    if let Some(any) = s
        .get("anyOf")
        .or_else(|| s.get("oneOf"))
        .and_then(Value::as_array)
    {
        let ok = any
            .iter()
            .filter(|sub| validate(root, sub, value, at).is_empty())
            .count();
        if ok == 0 || (s.contains_key("oneOf") && ok > 1) {
            err(format!("{value} matches {ok} alternatives"));
        }
    }
    if let Value::String(text) = value {
        if let Some(p) = s.get("pattern").and_then(Value::as_str) {
            if !pattern_matches(p, text) {
                err(format!("{text:?} does not match {p}"));
            }
        }
        let n = text.chars().count() as u64;
        if s.get("minLength").and_then(Value::as_u64).is_some_and(|m| n < m)
            || s.get("maxLength").and_then(Value::as_u64).is_some_and(|m| n > m)
        {
            err(format!("{text:?} has the wrong length"));
        }
    }
    if let Value::Number(n) = value {
        let x = n.as_f64().unwrap();
        if s.get("minimum").and_then(Value::as_f64).is_some_and(|m| x < m)
            || s.get("maximum").and_then(Value::as_f64).is_some_and(|m| x > m)
        {
            err(format!("{n} is out of range"));
        }
        let fits = match s.get("format").and_then(Value::as_str) {
            Some("uint32") => n.as_u64().is_some_and(|v| v <= u32::MAX as u64),
            Some("uint64") => n.as_u64().is_some(),
            Some("double") | None => true,
            Some(f) => panic!("{at}: validator does not support format {f}"),
        };
        if !fits {
            err(format!("{n} does not fit its format"));
        }
    }
    if let Value::Array(items) = value {
        let len = items.len() as u64;
        if s.get("minItems").and_then(Value::as_u64).is_some_and(|m| len < m)
            || s.get("maxItems").and_then(Value::as_u64).is_some_and(|m| len > m)
        {
            err(format!("array of {len} has the wrong length"));
        }
        if let Some(item) = s.get("items") {
            for (i, v) in items.iter().enumerate() {
                errors.extend(validate(root, item, v, &format!("{at}[{i}]")));
            }
        }
    }
    if let Value::Object(obj) = value {
        errors.extend(validate_object(root, s, obj, at));
    }
    errors
}

fn validate_object(root: &Value, s: &Map<String, Value>, obj: &Map<String, Value>, at: &str) -> Vec<String> {
    let mut errors = Vec::new();
    let empty = Map::new();
    let props = s.get("properties").and_then(Value::as_object).unwrap_or(&empty);
    for r in s.get("required").and_then(Value::as_array).into_iter().flatten() {
        if !obj.contains_key(r.as_str().unwrap()) {
            errors.push(format!("{at}: missing required {r}"));
        }
    }
    for (k, v) in obj {
        match props.get(k) {
            Some(sub) => errors.extend(validate(root, sub, v, &format!("{at}.{k}"))),
            None if s.get("additionalProperties") == Some(&json!(false)) => {
                errors.push(format!("{at}: unknown property {k}"))
            }
            None => {}
        }
    }
    errors
}

fn type_matches(t: &str, v: &Value) -> bool {
    match t {
        "null" => v.is_null(),
        "boolean" => v.is_boolean(),
        "string" => v.is_string(),
        "number" => v.is_number(),
        "integer" => v.is_u64() || v.is_i64(),
        "array" => v.is_array(),
        "object" => v.is_object(),
        other => panic!("unknown type {other}"),
    }
}

/// The two patterns the schemas use, matched by hand (no regex crate).
fn pattern_matches(p: &str, s: &str) -> bool {
    match p {
        "^[A-Za-z0-9_-]+$" => {
            !s.is_empty() && s.chars().all(|c| c.is_ascii_alphanumeric() || "_-".contains(c))
        }
        "^unknown:[0-9]+$" => s
            .strip_prefix("unknown:")
            .is_some_and(|n| !n.is_empty() && n.chars().all(|c| c.is_ascii_digit())),
        other => panic!("validator does not support pattern {other}"),
    }
}
