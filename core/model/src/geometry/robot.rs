//! Validated, typed robot parameters built from a [`RobotConfig`].
//!
//! Everything the per-tick maths needs is resolved here once (cable → exit/anchor
//! coordinates, wrist Jacobians, the constant wrist block `J_w^-T W_c`), so the model
//! functions never look anything up or allocate.

use crate::error::ConfigError;
use crate::geometry::config::RobotConfig;
use crate::geometry::wrist::{Wrist, WristParams};
use crate::{Matrix3x8, Vector3, Vector8, N_ANCHORS, N_CABLES, N_LOOPS};

/// Which exit point and which anchor point each cable uses (0-based indices).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Arrangement {
    /// `exit[i]`: exit point of cable i (index into [`Robot::exit_points`]).
    pub exit: [usize; N_CABLES],
    /// `anchor[i]`: anchor point of cable i (index into [`Robot::anchor_candidates`]).
    pub anchor: [usize; N_CABLES],
}

/// The validated robot.
#[derive(Debug, Clone, PartialEq)]
pub struct Robot {
    pub name: String,
    /// The frame's exit points A1..A8 (F0).
    pub exit_points: [Vector3; N_CABLES],
    /// Candidate anchor points R1..R15 (F1).
    pub anchor_candidates: [Vector3; N_ANCHORS],
    /// Loop-point pairs (0-based R indices); pair k sits on the drum of loop k.
    pub loop_points: [[usize; 2]; N_LOOPS],
    pub arrangement: Arrangement,
    /// Exit point of each cable (F0), resolved from the arrangement.
    pub a: [Vector3; N_CABLES],
    /// Anchor point of each cable (F1), resolved from the arrangement.
    pub b: [Vector3; N_CABLES],
    /// Loop k joins cables `[i_k, j_k]` (0-based); `tau_k = r_d (t_{i_k} - t_{j_k})`.
    pub loops: [[usize; 2]; N_LOOPS],
    pub drum_radius: f64,
    pub wrist: Wrist,
    pub mass: f64,
    pub center_of_mass: Vector3,
    /// Magnitude of gravity; the vector is `[0, 0, -gravity]`.
    pub gravity: f64,
    pub t_min: f64,
    pub t_max: f64,
    /// `[tension] margin`: commanded equilibria keep every tension this far (N) inside both
    /// bounds where one exists (`0 <= margin < (t_max - t_min) / 2`).
    pub t_margin: f64,
    pub winch_drum_radius: f64,
    pub workspace_min: Vector3,
    pub workspace_max: Vector3,
    pub grid: [usize; 3],
    /// `W_c` (3×8).
    pub w_c: Matrix3x8,
    /// `J_w^-T W_c` (3×8, F1): pose independent, so `W_SW = R · wrist_block`.
    pub wrist_block: Matrix3x8,
}

struct Ctx<'a> {
    origin: &'a str,
}

impl Ctx<'_> {
    fn err(&self, field: impl Into<String>, reason: impl Into<String>) -> ConfigError {
        ConfigError::Invalid {
            origin: self.origin.to_string(),
            field: field.into(),
            reason: reason.into(),
        }
    }
    fn finite3(&self, field: &str, v: [f64; 3]) -> Result<Vector3, ConfigError> {
        if v.iter().all(|x| x.is_finite()) {
            Ok(Vector3::from(v))
        } else {
            Err(self.err(field, "coordinates must be finite numbers"))
        }
    }
    fn positive(&self, field: &str, v: f64) -> Result<f64, ConfigError> {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(self.err(field, format!("must be a positive number, got {v}")))
        }
    }
}

/// Parses `R<n>` (1..=15) into a 0-based index.
pub fn parse_anchor_name(name: &str) -> Option<usize> {
    let n: usize = name.strip_prefix('R')?.parse().ok()?;
    (1..=N_ANCHORS).contains(&n).then(|| n - 1)
}

impl Robot {
    /// Whether `p` (F0, m) lies in the workspace box `workspace_min ..= workspace_max`
    /// (a NaN coordinate is outside).
    pub fn in_workspace_box(&self, p: &Vector3) -> bool {
        let (lo, hi) = (&self.workspace_min, &self.workspace_max);
        (0..3).all(|i| lo[i] <= p[i] && p[i] <= hi[i])
    }

    /// Parses and validates TOML text. `origin` (a path, usually) prefixes every message.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, ConfigError> {
        Self::from_config(&RobotConfig::from_toml_str(text, origin)?, origin)
    }

    /// Reads, parses and validates a file.
    pub fn load(path: &std::path::Path) -> Result<Self, ConfigError> {
        let (text, origin) = crate::error::read_config(path)?;
        Self::from_toml_str(&text, &origin)
    }

    /// The arrangement the paper's criterion picks (`configs/paper-criterion.toml`, the
    /// default robot until its unstable equilibria disqualified it): the robot the tests of
    /// falls, slack cables and unstable equilibria need.
    #[cfg(test)]
    pub(crate) fn paper_criterion() -> Self {
        let text = include_str!("../../../../configs/paper-criterion.toml");
        Self::from_toml_str(text, "configs/paper-criterion.toml").expect("paper-criterion.toml is valid")
    }

    /// The embedded default robot (`configs/creator.toml`).
    pub fn default_robot() -> Self {
        Self::from_toml_str(
            crate::geometry::config::DEFAULT_CONFIG_TOML,
            crate::geometry::config::DEFAULT_CONFIG_ORIGIN,
        )
        .expect("the embedded default config is valid (a test checks it)")
    }

    /// Validates a parsed config into typed parameters.
    pub fn from_config(cfg: &RobotConfig, origin: &str) -> Result<Self, ConfigError> {
        let cx = Ctx { origin };
        if cfg.robot.name.trim().is_empty() {
            return Err(cx.err("robot.name", "must not be empty"));
        }
        let exit_points = points::<N_CABLES>(&cx, "frame.exit_points", &cfg.frame.exit_points)?;
        let anchors = points::<N_ANCHORS>(&cx, "plate.anchor_points", &cfg.plate.anchor_points)?;
        for (set, field) in [
            (&exit_points[..], "frame.exit_points"),
            (&anchors[..], "plate.anchor_points"),
        ] {
            for i in 0..set.len() {
                for j in i + 1..set.len() {
                    if (set[i] - set[j]).norm() < 1e-9 {
                        return Err(cx.err(field, format!("points {} and {} coincide", i + 1, j + 1)));
                    }
                }
            }
        }
        let loop_points = loop_points(&cx, &cfg.plate.loop_points)?;
        let arrangement = arrangement(&cx, &cfg.cables)?;
        let loops = loops(&cx, &cfg.loops.pairs)?;
        let drum_radius = cx.positive("loops.drum_radius", cfg.loops.drum_radius)?;

        let w = &cfg.wrist;
        let angles = [
            w.alpha_deg,
            w.beta_deg,
            w.gamma_deg[0],
            w.gamma_deg[1],
            w.gamma_deg[2],
        ];
        if angles.iter().any(|a| !a.is_finite()) {
            return Err(cx.err("wrist", "angles must be finite numbers"));
        }
        let wp = WristParams {
            sphere_radius: cx.positive("wrist.sphere_radius", w.sphere_radius)?,
            omniwheel_radius: cx.positive("wrist.omniwheel_radius", w.omniwheel_radius)?,
            alpha: w.alpha_deg.to_radians(),
            beta: w.beta_deg.to_radians(),
            gamma: w.gamma_deg.map(f64::to_radians),
            center: cx.finite3("wrist.sphere_center", w.sphere_center)?,
        };
        let wrist = Wrist::new(wp).map_err(|s| {
            cx.err(
                "wrist",
                format!(
                    "singular wrist: |det(A / r_s)| = {:.3e} < {:.0e}; the omni-wheels cannot turn \
                     the sphere about every axis (check alpha_deg, beta_deg, gamma_deg)",
                    s.det,
                    crate::geometry::wrist::SINGULAR_DET
                ),
            )
        })?;

        let mass = cx.positive("mass.mass", cfg.mass.mass)?;
        let center_of_mass = cx.finite3("mass.center_of_mass", cfg.mass.center_of_mass)?;
        let gravity = cx.positive("mass.gravity", cfg.mass.gravity)?;
        let (t_min, t_max) = (cfg.tension.min, cfg.tension.max);
        if !(t_min.is_finite() && t_max.is_finite()) {
            return Err(cx.err("tension", "limits must be finite numbers"));
        }
        if t_min < 0.0 {
            return Err(cx.err(
                "tension.min",
                format!("cables cannot push: must be >= 0, got {t_min}"),
            ));
        }
        if t_min >= t_max {
            return Err(cx.err(
                "tension",
                format!("min ({t_min}) must be less than max ({t_max})"),
            ));
        }
        let t_margin = cfg.tension.margin;
        if !(t_margin.is_finite() && t_margin >= 0.0 && 2.0 * t_margin < t_max - t_min) {
            return Err(cx.err(
                "tension.margin",
                format!(
                    "must be at least 0 and less than half of max - min ({}), got {t_margin}",
                    (t_max - t_min) / 2.0
                ),
            ));
        }
        let winch_drum_radius = cx.positive("winch.drum_radius", cfg.winch.drum_radius)?;
        let workspace_min = cx.finite3("workspace.min", cfg.workspace.min)?;
        let workspace_max = cx.finite3("workspace.max", cfg.workspace.max)?;
        for k in 0..3 {
            if workspace_min[k] >= workspace_max[k] {
                return Err(cx.err(
                    "workspace",
                    format!(
                        "min[{k}] ({}) must be less than max[{k}] ({})",
                        workspace_min[k], workspace_max[k]
                    ),
                ));
            }
            if cfg.workspace.grid[k] == 0 {
                return Err(cx.err("workspace.grid", "every axis needs at least one interval"));
            }
        }

        let mut robot = Robot {
            name: cfg.robot.name.clone(),
            exit_points,
            anchor_candidates: anchors,
            loop_points,
            arrangement,
            a: [Vector3::zeros(); N_CABLES],
            b: [Vector3::zeros(); N_CABLES],
            loops,
            drum_radius,
            wrist,
            mass,
            center_of_mass,
            gravity,
            t_min,
            t_max,
            t_margin,
            winch_drum_radius,
            workspace_min,
            workspace_max,
            grid: cfg.workspace.grid,
            w_c: Matrix3x8::zeros(),
            wrist_block: Matrix3x8::zeros(),
        };
        robot
            .apply_arrangement(arrangement)
            .map_err(|(field, reason)| cx.err(field, reason))?;
        Ok(robot)
    }

    /// The same robot with another cable arrangement (used by the arrangement search).
    /// The loops follow the anchors: the cables on loop-point pair k form loop k.
    pub fn with_arrangement(&self, arrangement: Arrangement) -> Result<Self, (String, String)> {
        let mut r = self.clone();
        let mut loops = [[usize::MAX; 2]; N_LOOPS];
        for (k, pair) in self.loop_points.iter().enumerate() {
            for (s, &pt) in pair.iter().enumerate() {
                if let Some(c) = arrangement.anchor.iter().position(|&a| a == pt) {
                    loops[k][s] = c;
                }
            }
        }
        for (k, l) in loops.iter().enumerate() {
            if l.contains(&usize::MAX) {
                let pts = self.loop_points[k];
                return Err((
                    "cables".to_string(),
                    format!(
                        "loop {} needs cables on both R{} and R{}",
                        k + 1,
                        pts[0] + 1,
                        pts[1] + 1
                    ),
                ));
            }
        }
        r.loops = loops;
        r.apply_arrangement(arrangement)?;
        Ok(r)
    }

    /// Checks an arrangement against the loops and loop points, then resolves coordinates
    /// and the wrist block. Errors are `(field, reason)`.
    fn apply_arrangement(&mut self, arr: Arrangement) -> Result<(), (String, String)> {
        let loop_pt = |a: usize| self.loop_points.iter().flatten().any(|&p| p == a);
        for (k, pair) in self.loops.iter().enumerate() {
            let (ai, aj) = (arr.anchor[pair[0]], arr.anchor[pair[1]]);
            let on_pair = self
                .loop_points
                .iter()
                .position(|lp| (lp[0] == ai && lp[1] == aj) || (lp[0] == aj && lp[1] == ai));
            if on_pair != Some(k) {
                let expect = self.loop_points[k];
                return Err((
                    format!("loops.pairs[{k}]"),
                    format!(
                        "loop {} (cables {} and {}) must be anchored at its loop points R{} and R{}, \
                         but its cables use R{} and R{}",
                        k + 1,
                        pair[0] + 1,
                        pair[1] + 1,
                        expect[0] + 1,
                        expect[1] + 1,
                        ai + 1,
                        aj + 1
                    ),
                ));
            }
        }
        for i in 0..N_CABLES {
            let in_loop = self.loops.iter().flatten().any(|&c| c == i);
            if !in_loop && loop_pt(arr.anchor[i]) {
                return Err((
                    format!("cables[{i}].anchor"),
                    format!(
                        "cable {} is a single cable but R{} is reserved for the loops",
                        i + 1,
                        arr.anchor[i] + 1
                    ),
                ));
            }
        }
        self.arrangement = arr;
        for i in 0..N_CABLES {
            self.a[i] = self.exit_points[arr.exit[i]];
            self.b[i] = self.anchor_candidates[arr.anchor[i]];
            // At R = I the plate origin at a_i - b_i puts anchor on exit point: zero length.
            let meet = self.a[i] - self.b[i];
            let inside = (0..3)
                .all(|k| meet[k] >= self.workspace_min[k] - 1e-9 && meet[k] <= self.workspace_max[k] + 1e-9);
            if inside {
                return Err((
                    format!("cables[{i}]"),
                    format!(
                        "exit point A{} meets anchor point R{} at plate position ({:.3}, {:.3}, {:.3}) \
                         inside the workspace box: the cable would have zero length",
                        arr.exit[i] + 1,
                        arr.anchor[i] + 1,
                        meet.x,
                        meet.y,
                        meet.z
                    ),
                ));
            }
        }
        let mut w_c = Matrix3x8::zeros();
        for (k, pair) in self.loops.iter().enumerate() {
            w_c[(k, pair[0])] = self.drum_radius;
            w_c[(k, pair[1])] = -self.drum_radius;
        }
        self.w_c = w_c;
        self.wrist_block = self.wrist.j_w_inv_t * w_c;
        Ok(())
    }

    /// Gravity vector in F0.
    pub fn gravity_vector(&self) -> Vector3 {
        Vector3::new(0.0, 0.0, -self.gravity)
    }

    /// Smallest distance of tensions `t` to the bounds, `min_i min(t_i - t_min, t_max - t_i)`
    /// (N): negative when one is outside them.
    pub fn tension_margin(&self, t: &Vector8) -> f64 {
        t.iter()
            .map(|&x| (x - self.t_min).min(self.t_max - x))
            .fold(f64::INFINITY, f64::min)
    }

    /// Plate positions of the workspace grid, `(n_x+1)(n_y+1)(n_z+1)` points, x fastest.
    pub fn grid_point(&self, grid: [usize; 3], idx: [usize; 3]) -> Vector3 {
        let mut p = Vector3::zeros();
        for k in 0..3 {
            let f = idx[k] as f64 / grid[k] as f64;
            p[k] = self.workspace_min[k] + f * (self.workspace_max[k] - self.workspace_min[k]);
        }
        p
    }
}

fn points<const N: usize>(cx: &Ctx, field: &str, v: &[[f64; 3]]) -> Result<[Vector3; N], ConfigError> {
    if v.len() != N {
        return Err(cx.err(field, format!("expected {N} points, found {}", v.len())));
    }
    let mut out = [Vector3::zeros(); N];
    for (i, p) in v.iter().enumerate() {
        out[i] = cx.finite3(&format!("{field}[{i}]"), *p)?;
    }
    Ok(out)
}

fn loop_points(cx: &Ctx, v: &[[String; 2]]) -> Result<[[usize; 2]; N_LOOPS], ConfigError> {
    let field = "plate.loop_points";
    if v.len() != N_LOOPS {
        return Err(cx.err(field, format!("expected {N_LOOPS} pairs, found {}", v.len())));
    }
    let mut out = [[0; 2]; N_LOOPS];
    let mut seen = [false; N_ANCHORS];
    for (k, pair) in v.iter().enumerate() {
        for s in 0..2 {
            let idx = parse_anchor_name(&pair[s]).ok_or_else(|| {
                cx.err(
                    format!("{field}[{k}]"),
                    format!("`{}` is not an anchor point R1..R15", pair[s]),
                )
            })?;
            if seen[idx] {
                return Err(cx.err(format!("{field}[{k}]"), format!("R{} is used twice", idx + 1)));
            }
            seen[idx] = true;
            out[k][s] = idx;
        }
    }
    Ok(out)
}

fn arrangement(cx: &Ctx, cables: &[crate::geometry::config::CableEntry]) -> Result<Arrangement, ConfigError> {
    if cables.len() != N_CABLES {
        return Err(cx.err(
            "cables",
            format!("expected {N_CABLES} cables, found {}", cables.len()),
        ));
    }
    let mut arr = Arrangement {
        exit: [0; N_CABLES],
        anchor: [0; N_CABLES],
    };
    for (i, c) in cables.iter().enumerate() {
        if !(1..=N_CABLES).contains(&c.exit) {
            return Err(cx.err(
                format!("cables[{i}].exit"),
                format!("exit point {} does not exist (1..=8)", c.exit),
            ));
        }
        let e = c.exit - 1;
        if let Some(j) = arr.exit[..i].iter().position(|&x| x == e) {
            return Err(cx.err(
                format!("cables[{i}].exit"),
                format!("exit point {} is already used by cable {}", c.exit, j + 1),
            ));
        }
        let a = parse_anchor_name(&c.anchor).ok_or_else(|| {
            cx.err(
                format!("cables[{i}].anchor"),
                format!("`{}` is not an anchor point R1..R15", c.anchor),
            )
        })?;
        if let Some(j) = arr.anchor[..i].iter().position(|&x| x == a) {
            return Err(cx.err(
                format!("cables[{i}].anchor"),
                format!("anchor point {} is already used by cable {}", c.anchor, j + 1),
            ));
        }
        arr.exit[i] = e;
        arr.anchor[i] = a;
    }
    Ok(arr)
}

fn loops(cx: &Ctx, pairs: &[[usize; 2]]) -> Result<[[usize; 2]; N_LOOPS], ConfigError> {
    if pairs.len() != N_LOOPS {
        return Err(cx.err(
            "loops.pairs",
            format!("expected {N_LOOPS} loops, found {}", pairs.len()),
        ));
    }
    let mut out = [[0; 2]; N_LOOPS];
    let mut owner = [None::<usize>; N_CABLES];
    for (k, pair) in pairs.iter().enumerate() {
        for s in 0..2 {
            let c = pair[s];
            let field = format!("loops.pairs[{k}]");
            if !(1..=N_CABLES).contains(&c) {
                return Err(cx.err(field, format!("cable {c} does not exist (1..=8)")));
            }
            if let Some(o) = owner[c - 1] {
                let reason = if o == k {
                    format!("cable {c} is named twice in loop {}", k + 1)
                } else {
                    format!("cable {c} is already in loop {}", o + 1)
                };
                return Err(cx.err(field, reason));
            }
            owner[c - 1] = Some(k);
            out[k][s] = c - 1;
        }
    }
    Ok(out)
}
