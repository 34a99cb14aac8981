//! One arrangement study, typed: the search over the enumeration, the climbs from its best
//! (and from the config's own arrangement), and the full evaluation of the winner and of the
//! config's arrangement. The `cdpr arrange` command only parses arguments, draws and prints
//! what this returns; `results.json` is the serialisation of [`ArrangeReport`] or
//! [`ScalesReport`], whose schemas are committed in `configs/schemas/design/`.

use crate::arrange::refine::{climb, Climb};
use crate::arrange::search::{search, Objective, Ranked, SearchOptions, SearchResult};
use crate::arrange::{Enumeration, SingleSet};
use crate::equilibrium::workspace::{evaluate as evaluate_equilibrium, EquilibriumPoint};
use crate::workspace::{evaluate, PointResult};
use cdpr_model::tension::{Method, Mode};
use cdpr_model::Robot;
use schemars::JsonSchema;
use serde::Serialize;
use std::sync::atomic::{AtomicBool, Ordering};

/// A climb stops at a local optimum long before this; the cap only bounds a pathological one.
const MAX_ROUNDS: usize = 1_000;

/// Why a study produced nothing.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StudyError {
    #[error("no arrangement was evaluated (cancelled at once?)")]
    NothingEvaluated,
    #[error("arrangement {id}: {field}: {reason}")]
    Arrangement {
        id: usize,
        field: String,
        reason: String,
    },
}

/// The least tilts `theta_e` (degrees) over the accepted points of an equilibrium workspace.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TiltStats {
    pub min: f64,
    pub median: f64,
    pub max: f64,
}

/// `None` when no point is accepted.
pub fn tilt_stats(pts: &[EquilibriumPoint]) -> Option<TiltStats> {
    let mut t: Vec<f64> = pts
        .iter()
        .filter(|p| p.feasible)
        .map(|p| p.tilt.to_degrees())
        .collect();
    t.sort_by(|a, b| a.total_cmp(b));
    Some(TiltStats {
        min: *t.first()?,
        median: t[t.len() / 2],
        max: *t.last()?,
    })
}

/// Every point of a full evaluation, for the pictures.
#[derive(Debug, Clone, PartialEq)]
pub enum Points {
    Workspace(Vec<PointResult>),
    Equilibrium(Vec<EquilibriumPoint>),
}

/// One arrangement evaluated in full under the study's objective.
#[derive(Debug, Clone, PartialEq)]
pub struct Score {
    /// `N_S`: points in the objective's workspace.
    pub n_s: usize,
    /// `R_S = N_S / points`.
    pub r_s: f64,
    /// Workspace objective: the smallest capacity margin over the workspace (N).
    pub margin_min: Option<f64>,
    /// Equilibrium objective: the least tilts over the workspace.
    pub tilt: Option<TiltStats>,
    pub points: Points,
}

impl Score {
    /// The figures of the score, as `results.json` gives them.
    pub fn report(&self) -> ScoreReport {
        ScoreReport {
            n_s: self.n_s,
            r_s: self.r_s,
            capacity_margin_min: self.margin_min,
            tilt_deg_min: self.tilt.map(|t| t.min),
            tilt_deg_median: self.tilt.map(|t| t.median),
            tilt_deg_max: self.tilt.map(|t| t.max),
        }
    }

    /// `R_S` and, for the equilibrium objective, the least tilts, in words.
    pub fn brief(&self) -> String {
        match self.tilt {
            Some(t) => format!(
                "N_S {:>5}, R_S {:>6.2} %, tilt {:.1}/{:.1}/{:.1} deg",
                self.n_s,
                100.0 * self.r_s,
                t.min,
                t.median,
                t.max
            ),
            None => format!("N_S {:>5}, R_S {:>6.2} %", self.n_s, 100.0 * self.r_s),
        }
    }
}

/// `robot`'s own arrangement evaluated in full under `opts`' objective and grid.
pub fn score(robot: &Robot, opts: &SearchOptions) -> Score {
    let points = opts.grid.len() as f64;
    match opts.objective {
        Objective::Workspace => {
            let mut pts = Vec::new();
            let s = evaluate(
                robot,
                &opts.grid,
                &opts.orientation,
                opts.mode,
                Method::MinNorm,
                &opts.m_ext,
                |p| pts.push(*p),
            );
            Score {
                n_s: s.feasible,
                r_s: s.ratio,
                margin_min: (s.feasible > 0).then_some(s.margin_min),
                tilt: None,
                points: Points::Workspace(pts),
            }
        }
        Objective::Equilibrium { max_tilt } => {
            let mut pts = Vec::new();
            let n = evaluate_equilibrium(robot, &opts.grid, max_tilt, |p| pts.push(*p));
            Score {
                n_s: n,
                r_s: n as f64 / points,
                margin_min: None,
                tilt: tilt_stats(&pts),
                points: Points::Equilibrium(pts),
            }
        }
    }
}

/// An arrangement's cables as `A<exit>-R<anchor>`, cable 1 to 8.
pub fn describe(e: &Enumeration, id: usize) -> Vec<String> {
    let r = e.arrangement(id);
    (0..8)
        .map(|i| format!("A{}-R{}", r.exit[i] + 1, r.anchor[i] + 1))
        .collect()
}

/// Climbs from each of `starts`, one after another (each round is parallel inside).
/// Returns the climbs and the seconds they took.
pub fn run_climbs(
    robot: &Robot,
    e: &Enumeration,
    starts: &[Ranked],
    opts: &SearchOptions,
    cancel: &AtomicBool,
) -> (Vec<Climb>, f64) {
    let t0 = std::time::Instant::now();
    let mut out: Vec<Climb> = Vec::new();
    for (k, start) in starts.iter().enumerate() {
        if cancel.load(Ordering::Relaxed) {
            break;
        }
        tracing::info!(
            start = start.id,
            n_s = start.feasible,
            "climb {} of {}",
            k + 1,
            starts.len()
        );
        let round = |c: &Climb| {
            tracing::info!(
                round = c.rounds,
                best = c.best.id,
                n_s = c.best.feasible,
                examined = c.examined,
                "climb {}",
                k + 1
            )
        };
        out.push(climb(robot, e, *start, opts, MAX_ROUNDS, &round, cancel));
    }
    (out, t0.elapsed().as_secs_f64())
}

/// The best of the search's and the climbs' arrangements (count descending, id ascending).
pub fn overall_best(search_best: Ranked, climbs: &[Climb]) -> Ranked {
    climbs
        .iter()
        .map(|c| c.best)
        .chain(std::iter::once(search_best))
        .min_by(|a, b| b.feasible.cmp(&a.feasible).then(a.id.cmp(&b.id)))
        .unwrap_or(search_best)
}

/// One search and what it found.
#[derive(Debug, Clone)]
pub struct Study {
    pub res: SearchResult,
    /// Seconds the search took.
    pub secs: f64,
    /// The best of the search and the climbs.
    pub best: Ranked,
    pub best_robot: Robot,
    pub best_score: Score,
    /// The config's own arrangement.
    pub current: Score,
    /// `refine > 0`: the climbs from the search's best, and the seconds they took.
    pub climbs: Vec<Climb>,
    pub refine_secs: f64,
}

/// Searches `ids` of `e` for `robot` under `opts`, then climbs from the best `refine` found
/// and from the config's own arrangement (the design the user has, often the best place to
/// improve from). `progress` is told how many arrangements each step finished.
pub fn study(
    robot: &Robot,
    e: &Enumeration,
    ids: &[usize],
    opts: &SearchOptions,
    cancel: &AtomicBool,
    refine: usize,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Study, StudyError> {
    let start = std::time::Instant::now();
    let res = search(robot, e, ids, opts, progress, cancel);
    let secs = start.elapsed().as_secs_f64();
    let search_best = *res.top.first().ok_or(StudyError::NothingEvaluated)?;
    let current = score(robot, opts);
    let mut starts: Vec<Ranked> = res.top.iter().take(refine).copied().collect();
    if let Some(own) = e
        .id_of(&robot.arrangement)
        .filter(|id| refine > 0 && !starts.iter().any(|r| r.id == *id))
    {
        starts.push(Ranked {
            id: own,
            feasible: current.n_s,
            ratio: current.r_s,
        });
    }
    let (climbs, refine_secs) = run_climbs(robot, e, &starts, opts, cancel);
    let best = overall_best(search_best, &climbs);
    let best_robot = robot
        .with_arrangement(e.arrangement(best.id))
        .map_err(|(field, reason)| StudyError::Arrangement {
            id: best.id,
            field: field.to_string(),
            reason: reason.to_string(),
        })?;
    let best_score = score(&best_robot, opts);
    Ok(Study {
        res,
        secs,
        best,
        best_robot,
        best_score,
        current,
        climbs,
        refine_secs,
    })
}

// ------------------------------------------------------------------ reports (results.json)

/// What was studied: the head of every `results.json`.
#[derive(Debug, Clone, PartialEq, Serialize, JsonSchema)]
pub struct StudyHeader {
    pub robot: String,
    /// `reduced` or `full`.
    pub set: String,
    /// Arrangements in the enumeration.
    pub arrangements: usize,
    /// Arrangements searched (all, or `--sample`).
    pub searched: usize,
    /// Grid intervals `n_x, n_y, n_z`.
    pub grid: [usize; 3],
    pub points: usize,
    /// `workspace` or `equilibrium`.
    pub objective: String,
    /// The workspace objective's tension-distribution mode (`plate` or `full`).
    pub mode: String,
    /// The equilibrium objective's tilt bound (degrees); null for the workspace objective.
    pub max_tilt_deg: Option<f64>,
}

impl StudyHeader {
    /// `max_tilt_deg` as the user gave it (degrees do not round-trip through radians).
    pub fn new(
        robot: &Robot,
        set: SingleSet,
        e: &Enumeration,
        searched: usize,
        opts: &SearchOptions,
        mode: Mode,
        max_tilt_deg: f64,
    ) -> Self {
        Self {
            robot: robot.name.clone(),
            set: format!("{set:?}").to_lowercase(),
            arrangements: e.len(),
            searched,
            grid: opts.grid.n,
            points: opts.grid.len(),
            objective: match opts.objective {
                Objective::Workspace => "workspace",
                Objective::Equilibrium { .. } => "equilibrium",
            }
            .to_string(),
            mode: mode.as_str().to_string(),
            max_tilt_deg: match opts.objective {
                Objective::Workspace => None,
                Objective::Equilibrium { .. } => Some(max_tilt_deg),
            },
        }
    }
}

/// A score's figures. Tilts only for the equilibrium objective, the capacity margin only for
/// the workspace objective (null otherwise, and when the workspace is empty).
#[derive(Debug, Clone, PartialEq, Serialize, JsonSchema)]
pub struct ScoreReport {
    pub n_s: usize,
    pub r_s: f64,
    pub capacity_margin_min: Option<f64>,
    pub tilt_deg_min: Option<f64>,
    pub tilt_deg_median: Option<f64>,
    pub tilt_deg_max: Option<f64>,
}

/// A score with the arrangement's id in the enumeration (null: not in it).
#[derive(Debug, Clone, PartialEq, Serialize, JsonSchema)]
pub struct IdentifiedScore {
    pub id: Option<usize>,
    #[serde(flatten)]
    pub score: ScoreReport,
}

/// A score of an arrangement of the enumeration, with its cables.
#[derive(Debug, Clone, PartialEq, Serialize, JsonSchema)]
pub struct ArrangementScore {
    pub id: usize,
    pub cables: Vec<String>,
    #[serde(flatten)]
    pub score: ScoreReport,
}

/// A ranked arrangement.
#[derive(Debug, Clone, PartialEq, Serialize, JsonSchema)]
pub struct RankedReport {
    pub id: usize,
    pub n_s: usize,
    pub r_s: f64,
}

/// A ranked arrangement with its cables.
#[derive(Debug, Clone, PartialEq, Serialize, JsonSchema)]
pub struct TopReport {
    pub id: usize,
    pub n_s: usize,
    pub r_s: f64,
    pub cables: Vec<String>,
}

/// An arrangement and its count, as a climb passes it.
#[derive(Debug, Clone, PartialEq, Serialize, JsonSchema)]
pub struct Step {
    pub id: usize,
    pub n_s: usize,
}

/// One climb of the local search.
#[derive(Debug, Clone, PartialEq, Serialize, JsonSchema)]
pub struct ClimbReport {
    pub start: Step,
    pub best: TopReport,
    /// Each accepted move, in order (the last one is `best`).
    pub moves: Vec<Step>,
    pub rounds: usize,
    pub examined: usize,
    pub point_tests: u64,
    /// No neighbour of `best` is better (false: out of rounds, or cancelled).
    pub local_optimum: bool,
    pub cancelled: bool,
}

impl ClimbReport {
    pub fn new(e: &Enumeration, c: &Climb, points: usize) -> Self {
        Self {
            start: Step {
                id: c.start.id,
                n_s: c.start.feasible,
            },
            best: TopReport {
                id: c.best.id,
                n_s: c.best.feasible,
                r_s: c.best.feasible as f64 / points as f64,
                cables: describe(e, c.best.id),
            },
            moves: c
                .path
                .iter()
                .map(|r| Step {
                    id: r.id,
                    n_s: r.feasible,
                })
                .collect(),
            rounds: c.rounds,
            examined: c.examined,
            point_tests: c.point_tests,
            local_optimum: c.local_optimum,
            cancelled: c.cancelled,
        }
    }
}

fn climbs(e: &Enumeration, st: &Study, points: usize) -> Vec<ClimbReport> {
    st.climbs.iter().map(|c| ClimbReport::new(e, c, points)).collect()
}

/// `results.json` of one study (`cdpr arrange` without `--plate-scale`).
#[derive(Debug, Clone, PartialEq, Serialize, JsonSchema)]
pub struct ArrangeReport {
    #[serde(flatten)]
    pub header: StudyHeader,
    pub examined: usize,
    pub pruned: usize,
    pub point_tests: u64,
    /// Stopped by Ctrl-C: the figures are the best so far.
    pub cancelled: bool,
    /// Seconds the search took.
    pub seconds: f64,
    pub top: Vec<TopReport>,
    pub best: ScoreReport,
    /// The config's own arrangement.
    pub current: IdentifiedScore,
    pub best_margin_min: Option<f64>,
    pub best_id: usize,
    pub refine: Vec<ClimbReport>,
    pub refine_seconds: f64,
}

impl ArrangeReport {
    pub fn new(header: StudyHeader, robot: &Robot, e: &Enumeration, st: &Study) -> Self {
        let points = header.points;
        Self {
            header,
            examined: st.res.examined,
            pruned: st.res.pruned,
            point_tests: st.res.point_tests,
            cancelled: st.res.cancelled,
            seconds: st.secs,
            top: st
                .res
                .top
                .iter()
                .map(|r| TopReport {
                    id: r.id,
                    n_s: r.feasible,
                    r_s: r.ratio,
                    cables: describe(e, r.id),
                })
                .collect(),
            best: st.best_score.report(),
            current: IdentifiedScore {
                id: e.id_of(&robot.arrangement),
                score: st.current.report(),
            },
            best_margin_min: st.best_score.margin_min,
            best_id: st.best.id,
            refine: climbs(e, st, points),
            refine_seconds: st.refine_secs,
        }
    }
}

/// One plate scale of a `--plate-scale` study.
#[derive(Debug, Clone, PartialEq, Serialize, JsonSchema)]
pub struct ScaleRow {
    pub scale: f64,
    /// The largest distance of a candidate anchor from the plate's axis (m).
    pub anchor_radius_max: f64,
    pub examined: usize,
    pub pruned: usize,
    pub point_tests: u64,
    pub cancelled: bool,
    pub seconds: f64,
    pub best: ArrangementScore,
    pub top: Vec<RankedReport>,
    /// The config's own arrangement on this plate.
    pub current: ScoreReport,
    pub refine: Vec<ClimbReport>,
    /// The best arrangement's picture.
    pub picture: String,
}

impl ScaleRow {
    pub fn new(
        scale: f64,
        scaled: &Robot,
        e: &Enumeration,
        st: &Study,
        points: usize,
        picture: String,
    ) -> Self {
        Self {
            scale,
            anchor_radius_max: scaled
                .anchor_candidates
                .iter()
                .map(|p| p.xy().norm())
                .fold(0.0, f64::max),
            examined: st.res.examined,
            pruned: st.res.pruned,
            point_tests: st.res.point_tests,
            cancelled: st.res.cancelled,
            seconds: st.secs,
            best: ArrangementScore {
                id: st.best.id,
                cables: describe(e, st.best.id),
                score: st.best_score.report(),
            },
            top: st
                .res
                .top
                .iter()
                .map(|r| RankedReport {
                    id: r.id,
                    n_s: r.feasible,
                    r_s: r.ratio,
                })
                .collect(),
            current: st.current.report(),
            refine: climbs(e, st, points),
            picture,
        }
    }
}

/// `results.json` of a `--plate-scale` study.
#[derive(Debug, Clone, PartialEq, Serialize, JsonSchema)]
pub struct ScalesReport {
    #[serde(flatten)]
    pub header: StudyHeader,
    /// The config's own arrangement on the unscaled plate.
    pub default: IdentifiedScore,
    pub scales: Vec<ScaleRow>,
}

/// The JSON Schema of each design result, by the name its committed file has
/// (`configs/schemas/design/<name>.schema.json`).
pub fn schemas() -> Vec<(&'static str, serde_json::Value)> {
    let file = |name: &'static str, s: schemars::Schema| {
        let mut v = s.to_value();
        if let Some(o) = v.as_object_mut() {
            o.insert("title".into(), name.into());
        }
        (name, v)
    };
    vec![
        file("ArrangeReport", schemars::schema_for!(ArrangeReport)),
        file("ScalesReport", schemars::schema_for!(ScalesReport)),
        file(
            "WorkspaceReport",
            schemars::schema_for!(crate::report::WorkspaceReport),
        ),
        file(
            "EquilibriumWorkspaceReport",
            schemars::schema_for!(crate::report::EquilibriumWorkspaceReport),
        ),
    ]
}
