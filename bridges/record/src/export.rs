//! `cdpr export --csv DIR`: one CSV per cdpr channel (`command.csv`, `telemetry.csv`, ...),
//! with `log_time_ns`, `publish_time_ns` and the message's JSON flattened: nested objects as
//! `a.b`, arrays as `name_0 .. name_n`, `null` and absent values as empty cells, booleans as
//! `true`/`false`. Columns are the union over the channel's messages, in first-seen order.
//! The Foxglove channels (derived from telemetry) are not exported.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

use mcap::read::Options;
use serde_json::Value;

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

struct Table {
    columns: Vec<String>,
    index: BTreeMap<String, usize>,
    nulls: Vec<String>,
    rows: Vec<Vec<(usize, String)>>,
}

/// One written file.
#[derive(Debug, Clone, PartialEq)]
pub struct Exported {
    pub topic: String,
    pub path: PathBuf,
    pub rows: usize,
    pub columns: usize,
}

/// Exports every cdpr channel of the file `buf` into `dir`.
pub fn export_csv(buf: &[u8], dir: &Path) -> Result<Vec<Exported>, RecordError> {
    std::fs::create_dir_all(dir).map_err(|e| RecordError::Io(dir.display().to_string(), e))?;
    let mut tables: BTreeMap<String, Table> = BTreeMap::new();
    for m in mcap::MessageStream::new_with_options(buf, Options::IgnoreEndMagic.into())? {
        let Ok(m) = m else { break };
        let schema = m.channel.schema.as_ref().map(|s| s.name.as_str()).unwrap_or("");
        if schema.starts_with("foxglove.") || m.channel.message_encoding != "json" {
            continue;
        }
        let Ok(v) = serde_json::from_slice::<Value>(&m.data) else {
            continue;
        };
        let t = tables.entry(m.channel.topic.clone()).or_insert_with(|| Table {
            columns: vec!["log_time_ns".into(), "publish_time_ns".into()],
            index: BTreeMap::new(),
            nulls: Vec::new(),
            rows: Vec::new(),
        });
        let mut cells = vec![("log_time_ns".to_string(), m.log_time.to_string())];
        cells.push(("publish_time_ns".to_string(), m.publish_time.to_string()));
        flatten("", &v, &mut cells);
        for k in null_keys(&v) {
            if !t.nulls.contains(&k) {
                t.nulls.push(k);
            }
        }
        let mut row = Vec::with_capacity(cells.len());
        for (k, c) in cells {
            let i = match t.index.get(&k) {
                Some(i) => *i,
                None if k == "log_time_ns" => 0,
                None if k == "publish_time_ns" => 1,
                None => {
                    t.columns.push(k.clone());
                    t.index.insert(k, t.columns.len() - 1);
                    t.columns.len() - 1
                }
            };
            row.push((i, c));
        }
        t.rows.push(row);
    }
    let mut out = Vec::new();
    for (topic, mut t) in tables {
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
        let wr = |e| RecordError::Io(path.display().to_string(), e);
        let header: Vec<String> = t.columns.iter().map(|c| cell(c)).collect();
        writeln!(w, "{}", header.join(",")).map_err(wr)?;
        let mut line = vec![String::new(); t.columns.len()];
        for row in &t.rows {
            line.iter_mut().for_each(String::clear);
            for (i, c) in row {
                line[*i] = cell(c);
            }
            writeln!(w, "{}", line.join(",")).map_err(wr)?;
        }
        w.flush().map_err(wr)?;
        out.push(Exported {
            topic,
            path: path.clone(),
            rows: t.rows.len(),
            columns: t.columns.len(),
        });
    }
    Ok(out)
}
