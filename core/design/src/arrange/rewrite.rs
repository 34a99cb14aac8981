//! Rewrites a robot config's text with another cable arrangement, keeping every comment
//! and every other value as the user wrote them (what `cdpr arrange --write-config` does).

use cdpr_model::geometry::robot::Robot;
use cdpr_model::N_CABLES;

/// Returns `text` with its `[[cables]]` tables and `loops.pairs` replaced by `robot`'s
/// arrangement and loops; `note` lines are written as comments above the cables.
pub fn rewrite_arrangement(text: &str, robot: &Robot, note: &[String]) -> String {
    let mut out: Vec<String> = Vec::new();
    let mut in_cables = false;
    let mut in_loops = false;
    let mut inserted = false;
    let cables_block = || {
        let mut b: Vec<String> = note.iter().map(|n| format!("# {n}")).collect();
        for i in 0..N_CABLES {
            b.push("[[cables]]".into());
            b.push(format!("exit = {}", robot.arrangement.exit[i] + 1));
            b.push(format!("anchor = \"R{}\"", robot.arrangement.anchor[i] + 1));
        }
        b
    };
    for line in text.lines() {
        let t = line.trim();
        if t.starts_with('[') {
            let is_cables = t.starts_with("[[cables]]");
            in_loops = t.starts_with("[loops]");
            if is_cables {
                if !inserted {
                    out.extend(cables_block());
                    inserted = true;
                }
                in_cables = true;
                continue;
            }
            if in_cables {
                out.push(String::new());
            }
            in_cables = false;
        }
        if in_cables {
            // Drop the old entries' keys; keep comments that sit between tables.
            if t.starts_with("exit") || t.starts_with("anchor") || t.is_empty() {
                continue;
            }
            // A comment inside the cables run belongs to the next section: flush it.
            out.push(line.to_string());
            continue;
        }
        if in_loops && t.starts_with("pairs") {
            let pairs: Vec<String> = robot
                .loops
                .iter()
                .map(|p| format!("[{}, {}]", p[0] + 1, p[1] + 1))
                .collect();
            out.push(format!("pairs = [{}]", pairs.join(", ")));
            continue;
        }
        out.push(line.to_string());
    }
    if !inserted {
        out.push(String::new());
        out.extend(cables_block());
    }
    let mut s = out.join("\n");
    s.push('\n');
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arrange::{Enumeration, SingleSet};
    use cdpr_model::geometry::config::DEFAULT_CONFIG_TOML;

    #[test]
    fn rewritten_config_loads_with_the_new_arrangement_and_keeps_the_rest() {
        let robot = Robot::default_robot();
        let e = Enumeration::new(&robot, SingleSet::Reduced);
        for id in [0, 12_345, 120_959] {
            let r2 = robot.with_arrangement(e.arrangement(id)).unwrap();
            let text =
                rewrite_arrangement(DEFAULT_CONFIG_TOML, &r2, &["best arrangement, R_S = 50 %".into()]);
            let back = Robot::from_toml_str(&text, "rewritten").unwrap();
            assert_eq!(back.arrangement, r2.arrangement);
            assert_eq!(back.loops, r2.loops);
            assert_eq!(back.wrist, robot.wrist);
            assert_eq!(back.exit_points, robot.exit_points);
            assert!(text.contains("# best arrangement, R_S = 50 %"));
            assert!(text.contains("# cdpr robot configuration"));
            assert_eq!(text.matches("[[cables]]").count(), 8);
        }
    }
}
