//! Building a Zenoh config the way zenoh's own examples do: an optional JSON5 file, then
//! `--cfg KEY:VALUE` overrides, then `--mode`, `-l` and `-e`.
//!
//! Without a file, cdpr starts from its own defaults rather than Zenoh's: multicast
//! scouting off and loopback endpoints only (the bridge listens on
//! `tcp/127.0.0.1:7447`, clients connect there). A robot must never announce itself on a
//! network nobody chose; a site that wants more says so in a config file
//! (`configs/zenoh/`).

use std::path::PathBuf;

/// The default endpoint of `cdpr bridge` / `cdpr up`, and where clients look for it.
pub const DEFAULT_ENDPOINT: &str = "tcp/127.0.0.1:7447";

/// Which side of the bridge a config is for: decides the defaults only.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// The bridge: peer, listening on [`DEFAULT_ENDPOINT`].
    Bridge,
    /// An operator or observer: peer, connecting to [`DEFAULT_ENDPOINT`].
    Client,
}

/// The shared Zenoh arguments (`--zenoh-config`, `--cfg`, `-l`, `-e`, `--mode`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ZenohOptions {
    /// A Zenoh JSON5 config file.
    pub config: Option<PathBuf>,
    /// `KEY:VALUE` overrides, VALUE in JSON5 (e.g. `scouting/multicast/enabled:false`).
    pub cfg: Vec<String>,
    /// Endpoints to listen on.
    pub listen: Vec<String>,
    /// Endpoints to connect to.
    pub connect: Vec<String>,
    /// `peer`, `client` or `router`.
    pub mode: Option<String>,
}

/// A Zenoh config that could not be built; the message names the part at fault.
#[derive(Debug, thiserror::Error)]
pub enum ZenohConfigError {
    #[error("Zenoh config {path}: {message}")]
    File { path: String, message: String },
    #[error("--cfg `{0}`: expected KEY:VALUE (VALUE in JSON5)")]
    CfgSyntax(String),
    #[error("--cfg `{arg}`: {message}")]
    Cfg { arg: String, message: String },
    #[error("--mode `{0}`: expected peer, client or router")]
    Mode(String),
    #[error("endpoint `{endpoint}`: {message}")]
    Endpoint { endpoint: String, message: String },
}

fn json_list(items: &[String]) -> String {
    serde_json::to_string(items).expect("a list of strings always serialises")
}

impl ZenohOptions {
    /// Options for a client connecting to `endpoint`.
    pub fn connect_to(endpoint: &str) -> Self {
        Self {
            connect: vec![endpoint.to_string()],
            ..Self::default()
        }
    }

    /// Options for a bridge listening on `endpoint`.
    pub fn listen_on(endpoint: &str) -> Self {
        Self {
            listen: vec![endpoint.to_string()],
            ..Self::default()
        }
    }

    /// The Zenoh config these options describe.
    pub fn build(&self, role: Role) -> Result<zenoh::Config, ZenohConfigError> {
        let mut c = match &self.config {
            Some(p) => zenoh::Config::from_file(p).map_err(|e| ZenohConfigError::File {
                path: p.display().to_string(),
                message: e.to_string(),
            })?,
            None => {
                let mut c = zenoh::Config::default();
                let set = |c: &mut zenoh::Config, k: &str, v: &str| {
                    c.insert_json5(k, v)
                        .expect("cdpr's built-in Zenoh defaults are valid")
                };
                set(&mut c, "mode", "\"peer\"");
                set(&mut c, "scouting/multicast/enabled", "false");
                match role {
                    Role::Bridge => {
                        if self.listen.is_empty() {
                            set(&mut c, "listen/endpoints", &json_list(&[DEFAULT_ENDPOINT.into()]));
                        }
                    }
                    Role::Client => {
                        set(&mut c, "listen/endpoints", "[]");
                        if self.connect.is_empty() {
                            set(
                                &mut c,
                                "connect/endpoints",
                                &json_list(&[DEFAULT_ENDPOINT.into()]),
                            );
                        }
                    }
                }
                c
            }
        };
        for arg in &self.cfg {
            let (k, v) = arg
                .split_once(':')
                .ok_or_else(|| ZenohConfigError::CfgSyntax(arg.clone()))?;
            c.insert_json5(k, v).map_err(|e| ZenohConfigError::Cfg {
                arg: arg.clone(),
                message: e.to_string(),
            })?;
        }
        if let Some(m) = &self.mode {
            if !matches!(m.as_str(), "peer" | "client" | "router") {
                return Err(ZenohConfigError::Mode(m.clone()));
            }
            c.insert_json5("mode", &format!("\"{m}\""))
                .map_err(|e| ZenohConfigError::Mode(format!("{m}: {e}")))?;
        }
        let endpoints = |c: &mut zenoh::Config, key: &str, list: &[String]| {
            if list.is_empty() {
                return Ok(());
            }
            c.insert_json5(key, &json_list(list))
                .map_err(|e| ZenohConfigError::Endpoint {
                    endpoint: list.join(","),
                    message: e.to_string(),
                })
        };
        endpoints(&mut c, "listen/endpoints", &self.listen)?;
        endpoints(&mut c, "connect/endpoints", &self.connect)?;
        Ok(c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_arguments_are_named() {
        let bad = ZenohOptions {
            cfg: vec!["no-colon".into()],
            ..Default::default()
        };
        assert!(bad
            .build(Role::Client)
            .unwrap_err()
            .to_string()
            .contains("no-colon"));
        let bad = ZenohOptions {
            mode: Some("satellite".into()),
            ..Default::default()
        };
        assert!(bad
            .build(Role::Client)
            .unwrap_err()
            .to_string()
            .contains("satellite"));
        let bad = ZenohOptions {
            connect: vec!["127.0.0.1:7447".into()],
            ..Default::default()
        };
        assert!(bad.build(Role::Client).is_err());
        let bad = ZenohOptions {
            config: Some("/nonexistent/zenoh.json5".into()),
            ..Default::default()
        };
        assert!(bad
            .build(Role::Bridge)
            .unwrap_err()
            .to_string()
            .contains("/nonexistent/zenoh.json5"));
    }

    #[test]
    fn defaults_stay_on_loopback() {
        let c = ZenohOptions::default().build(Role::Bridge).unwrap();
        let s = format!("{c}");
        assert!(s.contains("127.0.0.1:7447"), "{s}");
        let c = ZenohOptions::connect_to("tcp/127.0.0.1:17001")
            .build(Role::Client)
            .unwrap();
        assert!(format!("{c}").contains("127.0.0.1:17001"));
    }
}
