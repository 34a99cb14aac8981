//! Every Zenoh key expression of one robot, built in one place so the bridge, the clients
//! and the documentation (`docs/remote-api.md`, checked by a test) cannot disagree.

use cdpr_json::CommandKind;

/// The key expressions under `cdpr/<robot>/`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Keys {
    robot: String,
    base: String,
}

impl Keys {
    /// Keys of `robot`. The name is already validated by `cdpr_msgs::ServiceNames` (ASCII
    /// alphanumerics, `_`, `-`), which is also a valid single key-expression chunk.
    pub fn new(robot: &str) -> Self {
        Self {
            robot: robot.to_string(),
            base: format!("cdpr/{robot}"),
        }
    }

    /// The robot's name.
    pub fn robot(&self) -> &str {
        &self.robot
    }

    /// `cdpr/<robot>/cmd/<kind>`: where operators put commands of one kind.
    pub fn command(&self, kind: CommandKind) -> String {
        format!("{}/cmd/{}", self.base, kind.key_suffix())
    }

    /// `cdpr/<robot>/cmd/*`: what the bridge subscribes to.
    pub fn commands(&self) -> String {
        format!("{}/cmd/*", self.base)
    }

    /// `cdpr/<robot>/state`: decimated telemetry.
    pub fn state(&self) -> String {
        format!("{}/state", self.base)
    }

    /// `cdpr/<robot>/tensions`.
    pub fn tensions(&self) -> String {
        format!("{}/tensions", self.base)
    }

    /// `cdpr/<robot>/truth`: a simulated drive's ground truth, decimated like `state`
    /// (nothing is published for a real drive, which has none).
    pub fn truth(&self) -> String {
        format!("{}/truth", self.base)
    }

    /// `cdpr/<robot>/events`.
    pub fn events(&self) -> String {
        format!("{}/events", self.base)
    }

    /// `cdpr/<robot>/alive`: the bridge's liveliness token.
    pub fn alive(&self) -> String {
        format!("{}/alive", self.base)
    }

    /// `cdpr/<robot>/operators/<id>`: one operator's liveliness token.
    pub fn operator(&self, id: &str) -> String {
        format!("{}/operators/{id}", self.base)
    }

    /// `cdpr/<robot>/operators/*`.
    pub fn operators(&self) -> String {
        format!("{}/operators/*", self.base)
    }

    /// `cdpr/<robot>/config` (queryable).
    pub fn config(&self) -> String {
        format!("{}/config", self.base)
    }

    /// `cdpr/<robot>/status` (queryable).
    pub fn status(&self) -> String {
        format!("{}/status", self.base)
    }

    /// `cdpr/<robot>/check` (queryable).
    pub fn check(&self) -> String {
        format!("{}/check", self.base)
    }

    /// `cdpr/<robot>/control` (queryable).
    pub fn control(&self) -> String {
        format!("{}/control", self.base)
    }

    /// `cdpr/<robot>/player/control` (queryable of `cdpr play --to zenoh`): pause, resume,
    /// seek, rate and status of a running player.
    pub fn player_control(&self) -> String {
        format!("{}/player/control", self.base)
    }

    /// The command kind a `cdpr/<robot>/cmd/<kind>` key names, if it is one of ours.
    pub fn command_kind(&self, key: &str) -> Option<CommandKind> {
        let rest = key.strip_prefix(&self.base)?.strip_prefix("/cmd/")?;
        CommandKind::from_key_suffix(rest)
    }

    /// The operator id of a `cdpr/<robot>/operators/<id>` key.
    pub fn operator_id<'k>(&self, key: &'k str) -> Option<&'k str> {
        key.strip_prefix(&self.base)?.strip_prefix("/operators/")
    }

    /// Every key pattern, with the robot name replaced by `<robot>` (and ids by `<id>`), as
    /// they appear in the documentation table.
    pub fn documented() -> Vec<String> {
        let k = Keys::new("<robot>");
        let mut v: Vec<String> = CommandKind::ALL.iter().map(|c| k.command(*c)).collect();
        v.extend([
            k.state(),
            k.tensions(),
            k.truth(),
            k.events(),
            k.alive(),
            k.operator("<id>"),
            k.config(),
            k.status(),
            k.check(),
            k.control(),
            k.player_control(),
        ]);
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_back_what_it_builds() {
        let k = Keys::new("creator");
        for c in CommandKind::ALL {
            assert_eq!(k.command_kind(&k.command(c)), Some(c));
        }
        assert_eq!(k.command_kind("cdpr/other/cmd/velocity"), None);
        assert_eq!(k.command_kind("cdpr/creator/cmd/fly"), None);
        assert_eq!(k.operator_id(&k.operator("alice")), Some("alice"));
        assert_eq!(k.operator_id("cdpr/creator/state"), None);
    }

    #[test]
    fn every_key_is_in_the_documentation_table() {
        let doc = include_str!("../../../docs/remote-api.md");
        for key in Keys::documented() {
            assert!(
                doc.contains(&format!("`{key}`")),
                "docs/remote-api.md lacks `{key}`"
            );
        }
    }
}
