//! The equilibrium workspace's search, at one plate position, of the family of equilibria
//! for a stable one with tensions in bounds, seeded by its dead-load picture.
//!
//! With the sphere free (`m_ext = 0`) each loop's strands carry one tension, so at a plate
//! orientation `R` equilibrium is `M(R) τ + w(R) = 0`: six equations, five tensions `τ`
//! (three loops, two single cables), three orientation unknowns: a two-parameter family.
//!
//! **Why the family can be laid out by its tensions.** Write each cable's force as
//! `τ_g u_i(R)`. The directions depend on `R` only through the anchor `R b_i`, a few per
//! cent of the cable length, so *freeze* them (at some orientation) and the six equations
//! split:
//! - the forces `Σ τ_g u_i = -M g` no longer involve `R`: the tensions in bounds that hold
//!   the weight are a convex polygon in a plane of `τ` (5 unknowns, 3 equations);
//! - the moments `Σ (R x_k) × f_k = 0` (anchors `b_i` with forces `τ_g u_i`, the centre of
//!   mass with the weight) say that `R` is stationary for `tr(R X)`, `X = Σ x_k f_kᵀ`:
//!   Wahba's problem, four rotations in closed form ([`cdpr_model::geometry::wahba`]).
//!
//! So each tension point of the polygon gives four orientations: the family is four sheets
//! over the polygon, up to the freezing error. The search:
//! 1. freezes the directions twice, at the dead-load limit (anchors at the plate origin,
//!    fair at any tilt) and at the level plate (closest near level), or, where neither
//!    leaves a polygon (near the exit points the directions swing with the orientation),
//!    at a coarse cover of orientations (`FREEZINGS`);
//! 2. samples each polygon (centre, vertices and edge midpoints with their bounds held,
//!    points half-way to the vertices) and keeps, per sheet, the least-tilt sample within
//!    [`SHEET_SLACK`] of the tilt bound as its seed;
//! 3. projects each seed onto the exact family (minimum-norm Newton with the analytic
//!    Jacobian), refreezes there, resamples, and projects again, moving the freezing towards
//!    the bounds while a sheet shows nothing in them and towards level while it is over the
//!    tilt bound (the sheets' tilt changes fast with the tensions). Under a tilt bound of
//!    at most 45° each round also evaluates the stationary points of a dense lattice of the
//!    polygon (cheap) and projects the least tilted of them: there the part of a sheet that
//!    matters is often a small corner of the polygon;
//! 4. tries every projected point in bounds and within the tilt bound with forward
//!    kinetostatics from its own motor coordinates: the first the plate stays at (same pose,
//!    taut, stable) is the answer (by least tilt when asked for the least);
//! 5. otherwise descends from the lowest in-bounds point with the least-tilt solver
//!    (the optimum usually has a tension at a bound, between the samples), and
//! 6. if in-bounds points under the bound exist but none holds, scans that ball with the
//!    lattice of [`crate::equilibrium::scan`]: stability can begin inside the in-bounds
//!    region, at a larger tilt than any sample (rare, and the expensive case).
//!
//! This replaced least-tilt inverse kinetostatics with 17 restarts plus that scan for every
//! point whose least tilt was unstable. On 24 arrangements × 7³ points of the default
//! geometry the verdicts within 20° were the same, and with no bound the family found 346
//! points the restarts had missed (stable equilibria far from level: the restarts start
//! within 52° of it) while missing 6, in a quarter of the time with no bound and a
//! hundredth within 20° (BENCHMARKS.md).
//! Limits: the polygon is sampled, so a thin in-bounds part of a sheet can be missed; the
//! tilt reported is that of the least candidate that holds (lowered by the least-tilt
//! solver where it can be), not a proven optimum. The brute-force scan of the tests
//! (`equilibrium_ws_brute.rs`) checks the rejected points.

use crate::equilibrium::scan::{held, stable_scan, StableFound, SCAN_MAX_TILT};
use cdpr_model::geometry::robot::Robot;
use cdpr_model::geometry::rotation::log_so3;
use cdpr_model::geometry::rotation::{exp_so3, theta_e};
use cdpr_model::kinetostatics::{inverse_from, InverseOptions, InverseStatus, WarmStart};
use cdpr_model::{Matrix3, Vector3, Vector8, Vector9, N_CABLES};
use nalgebra::SVector;
use std::f64::consts::PI;

type Vector5 = SVector<f64, 5>;

mod site;
use site::Site;

/// A sheet is followed when one of its seeds is within this much (rad) of the tilt bound:
/// the exact family lies up to ~30° from the dead-load seeds on the default robot.
pub const SHEET_SLACK: f64 = 0.6;
const MAX_NEWTON: usize = 15;
/// Second-round seeds more than this (rad) over the bound are not projected.
const ROUND_SLACK: f64 = 0.26;
/// Steps per side of the dense sampling of each triangle of a polygon (bounded tilt).
const DENSE: usize = 5;
/// Dense samples projected per round: the least tilted.
const DENSE_KEEP: usize = 8;
/// Refreezings per sheet after the first.
const MAX_ROUNDS: usize = 3;
/// Orientations (rad) closer than this are taken for the same part of a sheet.
const SAME_SHEET: f64 = 0.035;
/// Candidates closer than this (rad) are checked once.
const SAME_CANDIDATE: f64 = 0.0087;
/// How far (rad) over the bound the lowest in-bounds sample may be for a descent from it.
const POLISH_WINDOW: f64 = 0.17;

/// Least-tilt inverse kinetostatics from an in-bounds equilibrium of the family, then the
/// same forward check as every candidate.
fn polish(robot: &Robot, p: &Vector3, r: &Matrix3, tensions: &Vector8, bound: f64) -> Option<StableFound> {
    let start = WarmStart {
        rotation: log_so3(r),
        tensions: *tensions,
        multipliers: Vector9::zeros(),
        optimal: false,
    };
    let opts = InverseOptions {
        restarts: false,
        stop_stalled: true,
        ..InverseOptions::default()
    };
    let z = Vector3::zeros();
    let inv = inverse_from(robot, p, &z, &z, start, &opts);
    if !(inv.feasible && inv.status == InverseStatus::Optimal && inv.stability.stable && inv.theta_e <= bound)
    {
        return None;
    }
    held(robot, p, &inv.pose.r, &inv.tensions, bound)
}

/// Orientations (axis, angle in rad) at which the directions are frozen when neither the
/// dead-load nor the level freezing gives a polygon: tilts about horizontal axes, yaws, and
/// turns over.
const FREEZINGS: [([f64; 3], f64); 22] = [
    ([1.0, 0.0, 0.0], 0.5),
    ([-1.0, 0.0, 0.0], 0.5),
    ([0.0, 1.0, 0.0], 0.5),
    ([0.0, -1.0, 0.0], 0.5),
    ([1.0, 1.0, 0.0], 0.5),
    ([-1.0, 1.0, 0.0], 0.5),
    ([1.0, -1.0, 0.0], 0.5),
    ([-1.0, -1.0, 0.0], 0.5),
    ([1.0, 0.0, 0.0], 1.1),
    ([-1.0, 0.0, 0.0], 1.1),
    ([0.0, 1.0, 0.0], 1.1),
    ([0.0, -1.0, 0.0], 1.1),
    ([0.0, 0.0, 1.0], 1.57),
    ([0.0, 0.0, -1.0], 1.57),
    ([0.0, 0.0, 1.0], PI),
    ([1.0, 0.0, 0.0], 1.9),
    ([-1.0, 0.0, 0.0], 1.9),
    ([0.0, 1.0, 0.0], 1.9),
    ([0.0, -1.0, 0.0], 1.9),
    ([1.0, 0.0, 0.0], PI),
    ([0.0, 1.0, 0.0], PI),
    ([1.0, 1.0, 0.0], PI),
];

/// What the family search found at one position.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FamilySearch {
    /// The least-tilt candidate the plate stays at, if any.
    pub stable: Option<StableFound>,
    /// Least tilt (rad), orientation and tensions of any in-bounds equilibrium found on the
    /// sheets followed, stable or not.
    pub least_balanced: Option<(f64, Matrix3, Vector8)>,
}

/// Searches the family of equilibria at `p` for a stable in-bounds one with tilt at most
/// `bound` (rad). With `least`, every candidate is generated and the least-tilt one that
/// holds is returned; without, the first that holds (the same verdict, sooner).
pub fn search_family(robot: &Robot, p: &Vector3, bound: f64, least: bool) -> FamilySearch {
    let mut out = FamilySearch {
        stable: None,
        least_balanced: None,
    };
    if !p.iter().all(|v| v.is_finite()) || bound.is_nan() {
        return out;
    }
    let site = Site::new(robot, p);
    // Round 1: seeds of all four sheets from two freezings of the directions, the
    // dead-load one (anchors at the plate origin, fair at any tilt) and the level plate's
    // (closest near level); a sheet's seed is its least-tilt sample.
    let mut seeds: Vec<(f64, Matrix3, Vector5)> = Vec::new();
    // Whether the freezing gave a polygon at all.
    let seed_from = |u: Option<[Vector3; N_CABLES]>, seeds: &mut Vec<(f64, Matrix3, Vector5)>| {
        let Some(u) = u else {
            return false;
        };
        let mut best: [Option<(f64, Matrix3, Vector5)>; 4] = [None; 4];
        let samples = site.samples(&u);
        for (tau, _) in &samples {
            let tau = *tau;
            let Some(rs) = site.wahba(&u, &tau) else {
                continue;
            };
            for (s, r) in best.iter_mut().zip(rs) {
                let t = theta_e(&r);
                if t <= bound + SHEET_SLACK && s.is_none_or(|(ts, _, _)| t < ts) {
                    *s = Some((t, r, tau));
                }
            }
        }
        seeds.extend(best.into_iter().flatten());
        !samples.is_empty()
    };
    let dead_load = seed_from(site.directions(None), &mut seeds);
    let level = seed_from(site.directions(Some(&Matrix3::identity())), &mut seeds);
    if !dead_load && !level {
        // Close to the exit points (the top of the box) the directions swing with the
        // orientation and neither freezing leaves tensions in bounds: freeze at a coarse
        // cover of the orientations within reach.
        for (axis, angle) in FREEZINGS {
            if angle <= bound + SHEET_SLACK {
                let r = exp_so3(&(Vector3::from(axis).normalize() * angle));
                seed_from(site.directions(Some(&r)), &mut seeds);
            }
        }
    }
    seeds.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut cands: Vec<(f64, Matrix3, Vector5)> = Vec::new();
    let mut tried: Vec<Matrix3> = Vec::new();
    let mut consider = |r: Matrix3, tau: Vector5, out: &mut FamilySearch| -> bool {
        if !site.in_bounds(&tau) {
            return false;
        }
        let t = theta_e(&r);
        if out.least_balanced.is_none_or(|(lt, _, _)| t < lt) {
            out.least_balanced = Some((t, r, site.spread(&tau)));
        }
        if t > bound {
            return false;
        }
        // Candidates within half a degree of one already generated are the same
        // equilibrium for the forward check, the expensive part (the same set in both modes,
        // so the verdict does not depend on `least`).
        if tried
            .iter()
            .any(|o: &Matrix3| theta_e(&(o.transpose() * r)) < SAME_CANDIDATE)
        {
            return false;
        }
        tried.push(r);
        if least {
            cands.push((t, r, tau));
            false
        } else if let Some(s) = site.confirm(p, &r, &tau, bound) {
            out.stable = Some(s);
            true
        } else {
            false
        }
    };
    // Round 2 and on, per sheet: project its seed, refreeze the directions there and seed
    // the sheet again over the polygon they give; move the freezing to the least-tilt point
    // found while that lowers the tilt (the sheets' tilt varies strongly over the polygon).
    let mut followed: Vec<Matrix3> = Vec::new();
    for (_, r_seed, tau_seed) in seeds {
        let Some((rc, tc)) = site.project(r_seed, tau_seed, [false; 5]) else {
            continue;
        };
        if consider(rc, tc, &mut out) {
            return out;
        }
        if followed
            .iter()
            .any(|f| theta_e(&(f.transpose() * rc)) < SAME_SHEET)
        {
            continue;
        }
        followed.push(rc);
        let mut centre = rc;
        let mut sheet_in = site.in_bounds(&tc);
        let mut centre_violation = site.violation(&tc);
        for _ in 0..MAX_ROUNDS {
            let Some(uc) = site.directions(Some(&centre)) else {
                break;
            };
            let mut lowest: Option<(f64, Matrix3)> = None;
            let mut nearest_in: Option<(f64, Matrix3)> = None;
            // This sheet's orientation at a sample: the stationary point nearest the centre.
            let near = |r: &Matrix3| theta_e(&(r.transpose() * centre));
            let sheet_at = |tau: &Vector5| {
                let rs = site.wahba(&uc, tau)?;
                rs.into_iter().min_by(|a, b| near(a).total_cmp(&near(b)))
            };
            let mut list: Vec<(Matrix3, Vector5, [bool; 5])> = site
                .samples(&uc)
                .into_iter()
                .filter_map(|(tau, fixed)| Some((sheet_at(&tau)?, tau, fixed)))
                .collect();
            if bound < SCAN_MAX_TILT {
                // Under a tilt bound the part of a sheet that matters can be a small corner of
                // the polygon: look at many more samples (the stationary points are cheap),
                // and project the least tilted.
                let mut dense: Vec<(f64, Matrix3, Vector5)> = site
                    .dense_samples(&uc, DENSE)
                    .into_iter()
                    .filter_map(|tau| sheet_at(&tau).map(|r| (theta_e(&r), r, tau)))
                    .filter(|(t, _, _)| *t <= bound + ROUND_SLACK)
                    .collect();
                dense.sort_by(|a, b| a.0.total_cmp(&b.0));
                list.extend(
                    dense
                        .into_iter()
                        .take(DENSE_KEEP)
                        .map(|(_, r, tau)| (r, tau, [false; 5])),
                );
            }
            for (r, tau, fixed) in list {
                // Refrozen at this sheet, a seed lands within a few degrees of its own tilt.
                if theta_e(&r) > bound + ROUND_SLACK {
                    continue;
                }
                let Some((rp, tp)) = site.project(r, tau, fixed) else {
                    continue;
                };
                if consider(rp, tp, &mut out) {
                    return out;
                }
                let t = theta_e(&rp);
                if lowest.is_none_or(|(lt, _)| t < lt) {
                    lowest = Some((t, rp));
                }
                let v = site.violation(&tp);
                sheet_in |= v == 0.0;
                if nearest_in.is_none_or(|(lv, _)| v < lv) {
                    nearest_in = Some((v, rp));
                }
            }
            // Move the freezing: towards the bounds while this sheet has shown nothing in
            // them, then towards level while it is over the tilt bound.
            match (sheet_in, nearest_in, lowest) {
                (false, Some((v, r)), _) if v < centre_violation - 1e-3 * site.robot.t_max => {
                    centre = r;
                    centre_violation = v;
                }
                (true, _, Some((t, r))) if t < theta_e(&centre) - SAME_SHEET && theta_e(&centre) > bound => {
                    centre = r
                }
                _ => break,
            }
        }
    }
    cands.sort_by(|a, b| a.0.total_cmp(&b.0));
    for (_, r, tau) in cands {
        if let Some(s) = site.confirm(p, &r, &tau, bound) {
            // The least-tilt solver may lower it further (reported, not needed for the
            // verdict).
            out.stable = match polish(robot, p, &s.pose.r, &s.tensions, bound) {
                Some(lower) if lower.tilt < s.tilt => Some(lower),
                _ => Some(s),
            };
            return out;
        }
    }
    // Samples land a few degrees above the least tilt of the in-bounds region, whose optimum
    // usually has a tension at a bound: when the lowest in-bounds sample is just over the
    // bound (or under it but not held), descend from it with the least-tilt solver.
    let Some((t, r, tensions)) = out.least_balanced.filter(|(t, _, _)| *t <= bound + POLISH_WINDOW) else {
        return out;
    };
    out.stable = polish(robot, p, &r, &tensions, bound);
    if out.stable.is_none() && t <= bound.min(SCAN_MAX_TILT) {
        // In bounds under the bound, but nothing found holds: stability may begin inside
        // the in-bounds region, away from every sample and from the least-tilt optimum,
        // where the sheet's tilt changes fast with the tensions. Only a scan of the whole
        // patch finds it (rare, and the expensive case).
        out.stable = stable_scan(robot, p, bound);
    }
    out
}
#[cfg(test)]
mod tests;
