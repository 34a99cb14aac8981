//! `cdpr export --csv DIR`: one CSV per cdpr channel (`command.csv`, `telemetry.csv`, ...),
//! with `log_time_ns`, `publish_time_ns` and the message's JSON flattened: nested objects as
//! `a.b`, arrays as `name_0 .. name_n`, `null` and absent values as empty cells, booleans as
//! `true`/`false`. Columns are the union over the channel's messages, in first-seen order.
//! The Foxglove channels (derived from telemetry) are not exported.
//!
//! Two streamed passes over the file ([`crate::reader`]), so memory stays bounded whatever
//! its length: the first finds each channel's columns, the second writes the rows.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

use serde_json::Value;

use crate::reader::{Msg, Recording};
use crate::RecordError;

/// Flattens `v` into `(column, cell)` pairs under `prefix`.
pub fn flatten(prefix: &str, v: &Value, out: &mut Vec<(String, String)>) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                let key = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                flatten(&key, x, out);
            }
        }
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                flatten(&format!("{prefix}_{i}"), x, out);
            }
        }
        Value::Null => {}
        Value::String(s) => out.push((prefix.to_string(), s.clone())),
        Value::Bool(b) => out.push((prefix.to_string(), b.to_string())),
        Value::Number(n) => out.push((prefix.to_string(), n.to_string())),
    }
}

/// A CSV cell, quoted when needed.
pub fn cell(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// Keys of `v` whose value is `null` (top level), so an always-null field still gets a
/// column.
fn null_keys(v: &Value) -> Vec<String> {
    v.as_object()
        .map(|m| {
            m.iter()
                .filter(|(_, x)| x.is_null())
                .map(|(k, _)| k.clone())
                .collect()
        })
        .unwrap_or_default()
}

#[derive(Default)]
struct Table {
    columns: Vec<String>,
    index: BTreeMap<String, usize>,
    nulls: Vec<String>,
    rows: usize,
}

/// One written file.
#[derive(Debug, Clone, PartialEq)]
pub struct Exported {
    pub topic: String,
    pub path: PathBuf,
    pub rows: usize,
    pub columns: usize,
}

/// A message, its JSON and its cells.
type Row = (Msg, Value, Vec<(String, String)>);

/// The exported messages of `rec`, decoded to JSON, with their cells.
fn rows(rec: &Recording) -> Result<impl Iterator<Item = Row>, RecordError> {
    Ok(rec.messages(None, &[])?.map_while(Result::ok).filter_map(|m| {
        let schema = m.channel.schema.as_ref().map(|s| s.name.as_str()).unwrap_or("");
        if schema.starts_with("foxglove.") || m.channel.message_encoding != "json" {
            return None;
        }
        let v = serde_json::from_slice::<Value>(&m.data).ok()?;
        let mut cells = vec![("log_time_ns".to_string(), m.log_time.to_string())];
        cells.push(("publish_time_ns".to_string(), m.publish_time.to_string()));
        flatten("", &v, &mut cells);
        Some((m, v, cells))
    }))
}

/// Exports every cdpr channel of `rec` into `dir`.
pub fn export_csv(rec: &Recording, dir: &Path) -> Result<Vec<Exported>, RecordError> {
    std::fs::create_dir_all(dir).map_err(|e| RecordError::Io(dir.display().to_string(), e))?;
    let mut tables: BTreeMap<String, Table> = BTreeMap::new();
    for (m, v, cells) in rows(rec)? {
        let t = tables.entry(m.channel.topic.clone()).or_insert_with(|| Table {
            columns: vec!["log_time_ns".into(), "publish_time_ns".into()],
            ..Table::default()
        });
        for k in null_keys(&v) {
            if !t.nulls.contains(&k) {
                t.nulls.push(k);
            }
        }
        for (k, _) in cells.into_iter().skip(2) {
            if !t.index.contains_key(&k) {
                t.columns.push(k.clone());
                t.index.insert(k, t.columns.len() - 1);
            }
        }
        t.rows += 1;
    }
    let mut writers = BTreeMap::new();
    let mut out = Vec::new();
    for (topic, t) in tables.iter_mut() {
        for k in &t.nulls {
            let prefix = format!("{k}_");
            let dotted = format!("{k}.");
            if !t
                .columns
                .iter()
                .any(|c| c == k || c.starts_with(&prefix) || c.starts_with(&dotted))
            {
                t.columns.push(k.clone());
            }
        }
        let name = topic.rsplit('/').next().unwrap_or("channel").to_string();
        let path = dir.join(format!("{name}.csv"));
        let f = std::fs::File::create(&path).map_err(|e| RecordError::Io(path.display().to_string(), e))?;
        let mut w = std::io::BufWriter::new(f);
        let header: Vec<String> = t.columns.iter().map(|c| cell(c)).collect();
        writeln!(w, "{}", header.join(",")).map_err(|e| RecordError::Io(path.display().to_string(), e))?;
        out.push(Exported {
            topic: topic.clone(),
            path: path.clone(),
            rows: t.rows,
            columns: t.columns.len(),
        });
        writers.insert(topic.clone(), (w, path, vec![String::new(); t.columns.len()]));
    }
    for (m, _, cells) in rows(rec)? {
        let (Some(t), Some((w, path, line))) =
            (tables.get(&m.channel.topic), writers.get_mut(&m.channel.topic))
        else {
            continue;
        };
        line.iter_mut().for_each(String::clear);
        for (k, c) in cells {
            let i = match k.as_str() {
                "log_time_ns" => 0,
                "publish_time_ns" => 1,
                _ => match t.index.get(&k) {
                    Some(i) => *i,
                    None => continue,
                },
            };
            line[i] = cell(&c);
        }
        writeln!(w, "{}", line.join(",")).map_err(|e| RecordError::Io(path.display().to_string(), e))?;
    }
    for (_, (mut w, path, _)) in writers {
        w.flush()
            .map_err(|e| RecordError::Io(path.display().to_string(), e))?;
    }
    Ok(out)
}
