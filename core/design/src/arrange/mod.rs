//! Cable arrangements (paper, section 5): which anchor point each exit point's cable uses.
//!
//! The six loop points always carry the three loops; two of the single-cable candidates
//! carry the single cables. Winch/cable i always runs through exit point i, and an
//! arrangement is a bijection from the eight chosen anchor points to the eight exit points:
//! `C(n_sc, 2) · 8!` arrangements, 120,960 for the paper's reduced set {R1, R6, R11} and
//! 1,451,520 for all nine single-cable points. Arrangement `id` decodes as
//! `(combination = id / 8!, permutation = Lehmer code id % 8!)`, so ids are stable and any
//! subset can be evaluated in any order, in parallel.

pub mod plate_scale;
pub mod refine;
pub mod rewrite;
pub mod search;
pub mod search_eq;

use cdpr_model::geometry::robot::{Arrangement, Robot};
use cdpr_model::{N_ANCHORS, N_CABLES};

/// Which anchor points the two single cables may use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SingleSet {
    /// The paper's reduced set {R1, R6, R11}.
    Reduced,
    /// Every point that is not a loop point (nine with the paper's plate).
    Full,
}

impl std::str::FromStr for SingleSet {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "reduced" => Ok(Self::Reduced),
            "full" => Ok(Self::Full),
            _ => Err(format!("unknown set `{s}` (expected `reduced` or `full`)")),
        }
    }
}

/// `n!` for small n.
pub const fn factorial(n: usize) -> usize {
    if n <= 1 {
        1
    } else {
        n * factorial(n - 1)
    }
}

const PERMS: usize = factorial(N_CABLES);

/// The enumeration of arrangements for one robot and single-cable set.
#[derive(Debug, Clone, PartialEq)]
pub struct Enumeration {
    /// The six loop points, in `loop_points` order (pair 1 first, + strand first).
    pub loop_points: [usize; 6],
    /// Candidate points for the single cables (0-based R indices).
    pub singles: Vec<usize>,
    /// Every unordered pair of single points, in lexicographic order.
    pub combos: Vec<[usize; 2]>,
}

impl Enumeration {
    pub fn new(robot: &Robot, set: SingleSet) -> Self {
        let lp = robot.loop_points;
        let loop_points = [lp[0][0], lp[0][1], lp[1][0], lp[1][1], lp[2][0], lp[2][1]];
        let singles: Vec<usize> = match set {
            // R1, R6, R11: the first point of each sector.
            SingleSet::Reduced => vec![0, 5, 10],
            SingleSet::Full => (0..N_ANCHORS).filter(|a| !loop_points.contains(a)).collect(),
        };
        let singles: Vec<usize> = singles.into_iter().filter(|a| !loop_points.contains(a)).collect();
        let mut combos = Vec::new();
        for i in 0..singles.len() {
            for j in i + 1..singles.len() {
                combos.push([singles[i], singles[j]]);
            }
        }
        Self {
            loop_points,
            singles,
            combos,
        }
    }

    /// Number of arrangements, `C(n_sc, 2) · 8!`.
    pub fn len(&self) -> usize {
        self.combos.len() * PERMS
    }

    pub fn is_empty(&self) -> bool {
        self.combos.is_empty()
    }

    /// The arrangement with this id: cable i on exit point i, anchors permuted.
    pub fn arrangement(&self, id: usize) -> Arrangement {
        let combo = self.combos[id / PERMS];
        let mut points = [0usize; N_CABLES];
        points[..6].copy_from_slice(&self.loop_points);
        points[6] = combo[0];
        points[7] = combo[1];
        let perm = permutation(id % PERMS);
        let mut anchor = [0usize; N_CABLES];
        for i in 0..N_CABLES {
            anchor[i] = points[perm[i]];
        }
        Arrangement {
            exit: [0, 1, 2, 3, 4, 5, 6, 7],
            anchor,
        }
    }

    /// The id of an arrangement in this enumeration, if it belongs to it (cables in exit order).
    pub fn id_of(&self, arr: &Arrangement) -> Option<usize> {
        // Bring the arrangement to "cable i on exit i" form.
        let mut anchor_at_exit = [usize::MAX; N_CABLES];
        for i in 0..N_CABLES {
            anchor_at_exit[arr.exit[i]] = arr.anchor[i];
        }
        let mut singles: Vec<usize> = anchor_at_exit
            .iter()
            .copied()
            .filter(|a| !self.loop_points.contains(a))
            .collect();
        singles.sort_unstable();
        let combo = self.combos.iter().position(|c| c[..] == singles[..])?;
        let mut points = [0usize; N_CABLES];
        points[..6].copy_from_slice(&self.loop_points);
        points[6] = self.combos[combo][0];
        points[7] = self.combos[combo][1];
        let mut perm = [0usize; N_CABLES];
        for i in 0..N_CABLES {
            perm[i] = points.iter().position(|&p| p == anchor_at_exit[i])?;
        }
        Some(combo * PERMS + permutation_rank(&perm))
    }
}

/// The `rank`-th permutation of 0..8 in lexicographic order (Lehmer code).
pub fn permutation(mut rank: usize) -> [usize; N_CABLES] {
    let mut avail = [0usize, 1, 2, 3, 4, 5, 6, 7];
    let mut n = N_CABLES;
    let mut out = [0usize; N_CABLES];
    for slot in out.iter_mut() {
        let f = factorial(n - 1);
        let k = rank / f;
        rank %= f;
        *slot = avail[k];
        avail.copy_within(k + 1..n, k);
        n -= 1;
    }
    out
}

/// Inverse of [`permutation`].
pub fn permutation_rank(perm: &[usize; N_CABLES]) -> usize {
    let mut rank = 0;
    for i in 0..N_CABLES {
        let smaller_after = perm[i + 1..].iter().filter(|&&x| x < perm[i]).count();
        rank += smaller_after * factorial(N_CABLES - 1 - i);
    }
    rank
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;

    #[test]
    fn counts_match_the_paper() {
        let r = Robot::default_robot();
        assert_eq!(Enumeration::new(&r, SingleSet::Reduced).len(), 120_960);
        assert_eq!(Enumeration::new(&r, SingleSet::Full).len(), 1_451_520);
        assert_eq!(
            Enumeration::new(&r, SingleSet::Full).singles,
            vec![0, 1, 4, 5, 6, 9, 10, 11, 14]
        );
    }

    #[test]
    fn permutations_are_a_bijection() {
        let mut seen = HashSet::new();
        for rank in 0..PERMS {
            let p = permutation(rank);
            assert_eq!(permutation_rank(&p), rank);
            assert!(seen.insert(p));
        }
        assert_eq!(permutation(0), [0, 1, 2, 3, 4, 5, 6, 7]);
        assert_eq!(permutation(PERMS - 1), [7, 6, 5, 4, 3, 2, 1, 0]);
    }

    #[test]
    fn every_reduced_arrangement_is_distinct_and_valid() {
        let r = Robot::default_robot();
        let e = Enumeration::new(&r, SingleSet::Reduced);
        let mut seen = HashSet::new();
        for id in 0..e.len() {
            let a = e.arrangement(id);
            assert!(seen.insert(a.anchor), "duplicate arrangement {id}");
            if id % 997 == 0 {
                assert_eq!(e.id_of(&a), Some(id));
                let robot = r.with_arrangement(a).expect("valid arrangement");
                // Loop k's strands sit on loop pair k.
                for k in 0..3 {
                    assert_eq!(robot.arrangement.anchor[robot.loops[k][0]], r.loop_points[k][0]);
                    assert_eq!(robot.arrangement.anchor[robot.loops[k][1]], r.loop_points[k][1]);
                }
            }
        }
    }

    #[test]
    fn the_config_arrangement_is_found() {
        let r = Robot::default_robot();
        let e = Enumeration::new(&r, SingleSet::Reduced);
        let id = e
            .id_of(&r.arrangement)
            .expect("creator.toml uses R1/R6/R11 singles");
        let back = r.with_arrangement(e.arrangement(id)).unwrap();
        // Same cables between the same points, whatever the cable numbering.
        let pairs = |x: &Robot| {
            let mut v: Vec<(usize, usize)> = (0..8)
                .map(|i| (x.arrangement.exit[i], x.arrangement.anchor[i]))
                .collect();
            v.sort_unstable();
            v
        };
        assert_eq!(pairs(&back), pairs(&r));
    }
}
