//! `cdpr arrange --refine N`: hill-climbing from the best arrangements the search found
//! ([`cdpr_model::refine`]), and how its climbs are reported.

use crate::cmd::arrange::describe;
use cdpr_model::arrange::Enumeration;
use cdpr_model::refine::{climb, Climb};
use cdpr_model::search::{Ranked, SearchOptions};
use cdpr_model::Robot;
use serde_json::{json, Value};
use std::sync::atomic::{AtomicBool, Ordering};

/// A climb stops at a local optimum long before this; the cap only bounds a pathological one.
const MAX_ROUNDS: usize = 1_000;

/// Climbs from each of `starts`, one after another (each round is parallel inside).
/// Returns the climbs and the seconds they took.
pub(crate) fn run_climbs(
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
        let c = climb(
            robot,
            e,
            *start,
            opts,
            MAX_ROUNDS,
            &|c| {
                tracing::info!(
                    round = c.rounds,
                    best = c.best.id,
                    n_s = c.best.feasible,
                    examined = c.examined,
                    "climb {}",
                    k + 1
                )
            },
            cancel,
        );
        out.push(c);
    }
    (out, t0.elapsed().as_secs_f64())
}

/// The best of the search's and the climbs' arrangements (count descending, id ascending).
pub(crate) fn overall_best(search_best: Ranked, climbs: &[Climb]) -> Ranked {
    climbs
        .iter()
        .map(|c| c.best)
        .chain(std::iter::once(search_best))
        .min_by(|a, b| b.feasible.cmp(&a.feasible).then(a.id.cmp(&b.id)))
        .expect("at least the search's best")
}

pub(crate) fn climbs_json(e: &Enumeration, climbs: &[Climb], points: usize) -> Value {
    json!(climbs
        .iter()
        .map(|c| json!({
            "start": {"id": c.start.id, "n_s": c.start.feasible},
            "best": {
                "id": c.best.id,
                "n_s": c.best.feasible,
                "r_s": c.best.feasible as f64 / points as f64,
                "cables": describe(e, c.best.id),
            },
            "moves": c.path.iter().map(|r| json!({"id": r.id, "n_s": r.feasible})).collect::<Vec<_>>(),
            "rounds": c.rounds,
            "examined": c.examined,
            "point_tests": c.point_tests,
            "local_optimum": c.local_optimum,
            "cancelled": c.cancelled,
        }))
        .collect::<Vec<_>>())
}

/// One line per climb, for people.
pub(crate) fn climbs_text(climbs: &[Climb], secs: f64) -> Vec<String> {
    let mut out = vec![format!(
        "local search from {} starts ({secs:.1} s; one cable move at a time, each end a local optimum, not proven global):",
        climbs.len()
    )];
    for (k, c) in climbs.iter().enumerate() {
        out.push(format!(
            "  {:>2}: id {:>6} N_S {:>5} -> id {:>6} N_S {:>5}  ({} moves, {} rounds, {} neighbours examined{})",
            k + 1,
            c.start.id,
            c.start.feasible,
            c.best.id,
            c.best.feasible,
            c.path.len(),
            c.rounds,
            c.examined,
            if c.cancelled {
                ", interrupted"
            } else if c.local_optimum {
                ""
            } else {
                ", out of rounds"
            }
        ));
    }
    out
}
