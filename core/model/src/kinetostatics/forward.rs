//! Forward kinetostatics: plate pose, wheel angles and tensions from motor coordinates.
//!
//! Warm start (the real-time loop, every 1 ms): Newton's method on the 17 solver-form
//! equations (`system.rs`) with the analytic Jacobian, chord steps and a Levenberg–Marquardt
//! fallback (`newton.rs`): two or three steps from the previous tick.
//!
//! Cold start, or a warm start Newton cannot finish: the plate is let fall to a minimum of
//! its potential with stiff unilateral cables (`relax.rs`), which finds a *stable*
//! equilibrium and its slack cables from anywhere, then Newton polishes it exactly.
//!
//! Slack cables are an outer active set: a taut cable whose tension comes out negative is
//! made slack (length equation dropped, tension pinned at 0) and the system solved again; a
//! slack cable whose geometric length would exceed what its winch paid out is made taut
//! again. The result names the slack cables, and says when the commanded lengths cannot be
//! met at all (`Overstretched`): nothing is clamped or hidden.

use super::newton::newton;
use super::relax::relax;
use super::stability::{stability, Stability};
use super::system::{Layout, State};
use super::Scales;
use crate::geometry::kinematics::Pose;
use crate::geometry::robot::Robot;
use crate::geometry::rotation::gram_schmidt;
use crate::{Vector3, Vector8, N_CABLES};
use nalgebra::{Cholesky, SMatrix, SVector};

/// Tensions below this fraction of the weight count as slack (zero within rounding).
const SLACK_TENSION: f64 = 1e-9;
/// A slack cable is made taut again when stretched by more than this fraction of `L`.
const SLACK_STRETCH: f64 = 1e-9;
/// Rounds of the slack active set (each adds or removes one cable).
const MAX_ROUNDS: usize = 12;

/// Options of the forward solver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForwardOptions {
    /// Newton/LM iterations per active-set round.
    pub max_iterations: usize,
    /// Compute [`Stability`] (a QR and a Rayleigh quotient with every cable taut, two 9×9
    /// symmetric eigenproblems otherwise: a few µs).
    pub stability: bool,
    /// When Newton from the guess fails, relax from the guess, then from the cold start.
    pub cold_fallback: bool,
}

impl Default for ForwardOptions {
    fn default() -> Self {
        Self {
            max_iterations: 60,
            stability: true,
            cold_fallback: true,
        }
    }
}

/// How a forward solve ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ForwardStatus {
    /// All equations in force hold (dimensionless residual below `1e-10`: lengths to about
    /// `2e-11 m`, forces to `2e-9 N` on the default robot) and no cable pushes.
    Converged,
    /// The iteration limit was reached first.
    MaxIterations,
    /// No step could reduce the residual further (a local minimum of the residual that is
    /// not a solution, or a state where cables reach zero length).
    Stalled,
    /// The equations in force hold but the equilibrium does not: a loop with both strands
    /// slack cannot resist the sphere moment `m_ext`.
    NoEquilibrium,
    /// No pose meets the commanded lengths of the taut cables: the winches reeled in more
    /// than the geometry allows and rigid cables would have to stretch (the counterpart of
    /// slack). The pose and tensions are those of very stiff elastic cables (the relaxation's
    /// last stage), for diagnosis only: the tensions grow with the assumed stiffness.
    Overstretched,
    /// `q` or `m_ext` is not finite.
    InvalidInput,
}

/// A starting point for [`forward`]: usually the previous tick's solution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Guess {
    pub pose: Pose,
    pub phi: Vector3,
    pub tensions: Vector8,
    /// Cables to start slack (the previous solution's slack set).
    pub slack: [bool; N_CABLES],
}

/// The solution of forward kinetostatics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForwardSolution {
    pub pose: Pose,
    /// Wheel angles (rad).
    pub phi: Vector3,
    /// Cable tensions (N); exactly 0 for slack cables.
    pub tensions: Vector8,
    /// Newton/LM (and relaxation) iterations over all active-set rounds and restarts.
    pub iterations: usize,
    /// `|q(x) - q_cmd|` over the taut cables (m).
    pub length_residual: f64,
    /// `|W t + w_e|` over all nine rows (N and N·m mixed, as in `W`).
    pub force_residual: f64,
    pub converged: bool,
    pub status: ForwardStatus,
    /// Cables carrying no tension: the winch paid out more than the geometry needs.
    pub slack: [bool; N_CABLES],
    pub stability: Stability,
    /// The solution came through the elastic relaxation: a cold start, or a warm start that
    /// Newton alone could not finish.
    pub relaxed: bool,
}

impl ForwardSolution {
    /// A plate held by a fixture (a support) at `pose`: nothing is solved, the pose is
    /// known, the wheel angles are `phi`, the tensions unknown (0).
    pub fn held(pose: Pose, phi: Vector3) -> Self {
        Self {
            pose,
            phi,
            tensions: Vector8::zeros(),
            iterations: 0,
            length_residual: 0.0,
            force_residual: 0.0,
            converged: true,
            status: ForwardStatus::Converged,
            slack: [false; N_CABLES],
            stability: Stability::unknown(),
            relaxed: false,
        }
    }

    /// This solution as the warm start of the next solve.
    pub fn guess(&self) -> Guess {
        Guess {
            pose: self.pose,
            phi: self.phi,
            tensions: self.tensions,
            slack: self.slack,
        }
    }

    /// Number of slack cables.
    pub fn n_slack(&self) -> usize {
        self.slack.iter().filter(|&&s| s).count()
    }
}

impl Guess {
    /// A guess at a known pose: tensions from the least-squares solution of `W t = -w_e`
    /// (exact balance is generically impossible at an arbitrary pose; Newton corrects it).
    pub fn from_pose(robot: &Robot, pose: &Pose, phi: &Vector3, m_ext: &Vector3) -> Self {
        let tensions = robot
            .eval(pose, m_ext)
            .ok()
            .and_then(|ev| {
                let wt = ev.w.transpose();
                Cholesky::new(wt * ev.w).map(|c| c.solve(&(-(wt * ev.w_e))))
            })
            .unwrap_or_else(|| Vector8::repeat(robot.mass * robot.gravity / 4.0));
        Self {
            pose: *pose,
            phi: *phi,
            tensions,
            slack: [false; N_CABLES],
        }
    }

    /// The cold start: `R = I`, position and wheel angles fitted to `q_cmd` by least squares
    /// (Gauss–Newton from the workspace centre), tensions by least squares. Only a start:
    /// [`forward_cold`] relaxes it before Newton.
    pub fn cold(robot: &Robot, q_cmd: &Vector8, m_ext: &Vector3) -> Self {
        let mut p = (robot.workspace_min + robot.workspace_max) * 0.5;
        let mut phi = Vector3::zeros();
        let mut mu = 1e-6;
        for _ in 0..40 {
            let Ok(c) = robot.cables(&Pose::at(p)) else { break };
            let r = robot.motor_coordinates_from_lengths(&c.lengths, &phi) - q_cmd;
            let mut j = SMatrix::<f64, 8, 6>::zeros();
            for i in 0..N_CABLES {
                for k in 0..3 {
                    j[(i, k)] = -c.units[i][k];
                    j[(i, 3 + k)] = -robot.w_c[(k, i)];
                }
            }
            let jt = j.transpose();
            let mut a = jt * j;
            for k in 0..6 {
                a[(k, k)] *= 1.0 + mu;
                a[(k, k)] += 1e-12;
            }
            let Some(step) = Cholesky::new(a).map(|c| c.solve(&(-(jt * r)))) else {
                break;
            };
            let pn = p + step.fixed_rows::<3>(0);
            let phin = phi + step.fixed_rows::<3>(3);
            let better = robot.cables(&Pose::at(pn)).ok().map(|cn| {
                let rn = robot.motor_coordinates_from_lengths(&cn.lengths, &phin) - q_cmd;
                rn.norm_squared() < r.norm_squared()
            });
            if better == Some(true) {
                p = pn;
                phi = phin;
                mu = (mu * 0.1).max(1e-9);
                if step.amax() < 1e-12 {
                    break;
                }
            } else {
                mu *= 10.0;
                if mu > 1e8 {
                    break;
                }
            }
        }
        Self::from_pose(robot, &Pose::at(p), &phi, m_ext)
    }
}

/// Forward kinetostatics from a cold start: [`Guess::cold`], relaxed to a minimum of the
/// elastic potential (`relax.rs`), then polished by Newton.
pub fn forward_cold(
    robot: &Robot,
    q_cmd: &Vector8,
    m_ext: &Vector3,
    opts: &ForwardOptions,
) -> ForwardSolution {
    let g = Guess::cold(robot, q_cmd, m_ext);
    relaxed(robot, q_cmd, m_ext, &g, opts)
}

/// Forward kinetostatics: the pose, wheel angles and tensions at which the robot is in
/// equilibrium with motor coordinates `q_cmd` and sphere moment `m_ext` (F0), starting from
/// `guess` (normally the previous tick's [`ForwardSolution::guess`]).
///
/// Newton from the guess; if that fails (and `opts.cold_fallback`), the elastic relaxation
/// from the guess, then from the cold start.
pub fn forward(
    robot: &Robot,
    q_cmd: &Vector8,
    m_ext: &Vector3,
    guess: &Guess,
    opts: &ForwardOptions,
) -> ForwardSolution {
    let s = solve_from(robot, q_cmd, m_ext, guess, opts);
    if s.converged || !opts.cold_fallback || s.status == ForwardStatus::InvalidInput {
        return s;
    }
    let mut iterations = s.iterations;
    let r = relaxed(robot, q_cmd, m_ext, guess, opts);
    iterations += r.iterations;
    let mut out = if r.converged {
        r
    } else {
        let c = forward_cold(robot, q_cmd, m_ext, opts);
        iterations += c.iterations;
        // A diagnosis (overstretched, no equilibrium) beats a bare "did not converge".
        let informative = |x: &ForwardSolution| {
            matches!(
                x.status,
                ForwardStatus::Overstretched | ForwardStatus::NoEquilibrium
            )
        };
        if c.converged || informative(&c) {
            c
        } else if informative(&r) {
            r
        } else {
            s
        }
    };
    out.iterations = iterations;
    out
}

pub(crate) fn relaxed(
    robot: &Robot,
    q_cmd: &Vector8,
    m_ext: &Vector3,
    start: &Guess,
    opts: &ForwardOptions,
) -> ForwardSolution {
    let sc = Scales::of(robot);
    let mut x = State {
        pose: start.pose,
        phi: start.phi,
        t: start.tensions,
    };
    let mut iterations = 0;
    let inputs_ok = q_cmd.iter().chain(m_ext.iter()).all(|v| v.is_finite());
    let slack = if inputs_ok {
        relax(robot, &sc, &mut x, q_cmd, &mut iterations)
    } else {
        None
    };
    let mut out = match slack {
        Some(slack) if overstretched(robot, &sc, &x, q_cmd) => {
            let mut o = finish(
                robot,
                &sc,
                &x,
                q_cmd,
                m_ext,
                slack,
                0,
                ForwardStatus::Overstretched,
                opts,
            );
            o.tensions = x.t;
            o
        }
        Some(slack) => {
            let g = Guess {
                pose: x.pose,
                phi: x.phi,
                tensions: x.t,
                slack,
            };
            solve_from(robot, q_cmd, m_ext, &g, opts)
        }
        None => solve_from(robot, q_cmd, m_ext, start, opts),
    };
    out.iterations += iterations;
    out.relaxed = true;
    out
}

/// Elastic stretch (in plate sizes) beyond which the relaxed state is not a rigid-cable
/// solution: at the final stiffness it means tensions of `1e3 M g`; real solutions stretch
/// `t / (kappa M g) ~ 1e-10` there, incompatible commands by the geometric mismatch (mm).
const OVERSTRETCH: f64 = 1e-7;

fn overstretched(robot: &Robot, sc: &Scales, x: &State, q_cmd: &Vector8) -> bool {
    robot.cables(&x.pose).is_ok_and(|c| {
        let q = robot.motor_coordinates_from_lengths(&c.lengths, &x.phi);
        (0..N_CABLES).any(|i| q[i] - q_cmd[i] > OVERSTRETCH * sc.len)
    })
}

/// The wheel angle of a fully slack loop is arbitrary; we split the slack evenly between its
/// two strands, so that each strand's `l <= q` check sees the same margin.
fn centre_free_wheels(robot: &Robot, x: &mut State, q_cmd: &Vector8, lay: &Layout) {
    if !lay.pinned.iter().any(|&p| p) {
        return;
    }
    let Ok(c) = robot.cables(&x.pose) else { return };
    for (k, pair) in robot.loops.iter().enumerate() {
        if lay.pinned[k] {
            let (i, j) = (pair[0], pair[1]);
            x.phi[k] = ((c.lengths[i] - q_cmd[i]) - (c.lengths[j] - q_cmd[j])) / (2.0 * robot.drum_radius);
        }
    }
}

fn solve_from(
    robot: &Robot,
    q_cmd: &Vector8,
    m_ext: &Vector3,
    start: &Guess,
    opts: &ForwardOptions,
) -> ForwardSolution {
    let sc = Scales::of(robot);
    let mut x = State {
        pose: start.pose,
        phi: start.phi,
        t: start.tensions,
    };
    x.pose.r = gram_schmidt(&x.pose.r);
    let mut slack = start.slack;
    let mut iterations = 0;
    let inputs_ok = q_cmd.iter().chain(m_ext.iter()).all(|v| v.is_finite());
    let mut status = if inputs_ok {
        ForwardStatus::MaxIterations
    } else {
        ForwardStatus::InvalidInput
    };
    let rounds = if inputs_ok { MAX_ROUNDS } else { 0 };
    for _ in 0..rounds {
        let lay = Layout::from_slack(robot, &slack);
        zero_slack(&mut x.t, &slack);
        centre_free_wheels(robot, &mut x, q_cmd, &lay);
        let phi_ref = x.phi;
        let out = newton(
            robot,
            &sc,
            &mut x,
            q_cmd,
            m_ext,
            &lay,
            &phi_ref,
            opts.max_iterations,
        );
        iterations += out.iterations;
        status = out.status;
        // Pinned by its own equation to within rounding; zero is the physics.
        zero_slack(&mut x.t, &slack);
        if status != ForwardStatus::Converged {
            break;
        }
        centre_free_wheels(robot, &mut x, q_cmd, &lay);
        // A taut cable pushing: make the worst one slack and solve again.
        let mut worst = None;
        let mut worst_t = SLACK_TENSION * sc.force;
        for (i, (&t, &sl)) in x.t.iter().zip(&slack).enumerate() {
            if !sl && t < worst_t {
                worst_t = t;
                worst = Some(i);
            }
        }
        if let Some(i) = worst {
            slack[i] = true;
            status = ForwardStatus::MaxIterations;
            continue;
        }
        // A slack cable stretched: the winch did not pay out enough for it to be slack.
        let mut worst = None;
        let mut worst_s = SLACK_STRETCH * sc.len;
        if let Ok(c) = robot.cables(&x.pose) {
            let q = robot.motor_coordinates_from_lengths(&c.lengths, &x.phi);
            for i in 0..N_CABLES {
                if slack[i] && q[i] - q_cmd[i] > worst_s {
                    worst_s = q[i] - q_cmd[i];
                    worst = Some(i);
                }
            }
        }
        if let Some(i) = worst {
            slack[i] = false;
            // Both strands of a fully slack loop come back together; a strand that should
            // stay slack is caught again by its tension in the next round.
            for (k, pair) in robot.loops.iter().enumerate() {
                if lay.pinned[k] && pair.contains(&i) {
                    slack[pair[0]] = false;
                    slack[pair[1]] = false;
                }
            }
            status = ForwardStatus::MaxIterations;
            continue;
        }
        break;
    }
    x.pose.r = gram_schmidt(&x.pose.r);
    finish(robot, &sc, &x, q_cmd, m_ext, slack, iterations, status, opts)
}

#[allow(clippy::too_many_arguments)]
fn finish(
    robot: &Robot,
    sc: &Scales,
    x: &State,
    q_cmd: &Vector8,
    m_ext: &Vector3,
    slack: [bool; N_CABLES],
    iterations: usize,
    mut status: ForwardStatus,
    opts: &ForwardOptions,
) -> ForwardSolution {
    let lay = Layout::from_slack(robot, &slack);
    let (mut length_residual, mut force_residual) = (f64::INFINITY, f64::INFINITY);
    if let Ok(ev) = robot.eval(&x.pose, m_ext) {
        let q = robot.motor_coordinates_from_lengths(&ev.cables.lengths, &x.phi);
        let mut s = 0.0;
        for i in 0..N_CABLES {
            if lay.taut[i] {
                s += (q[i] - q_cmd[i]).powi(2);
            }
        }
        length_residual = s.sqrt();
        let r = ev.w * x.t + ev.w_e;
        force_residual = r.norm();
        // Pinned loops replace a torque row; the model's nine rows are checked here.
        let scaled = SVector::<f64, 9>::from_fn(|k, _| {
            r[k] / match k {
                0..=2 => sc.force,
                3..=5 => sc.force * sc.len,
                _ => sc.force * sc.drum,
            }
        });
        if status == ForwardStatus::Converged && scaled.amax() > 1e-8 {
            status = ForwardStatus::NoEquilibrium;
        }
    } else if status == ForwardStatus::Converged {
        status = ForwardStatus::Stalled;
    }
    let converged = status == ForwardStatus::Converged;
    let stab = if opts.stability && converged {
        stability(robot, sc, x, q_cmd, m_ext, &lay)
    } else {
        Stability::unknown()
    };
    ForwardSolution {
        pose: x.pose,
        phi: x.phi,
        tensions: x.t,
        iterations,
        length_residual,
        force_residual,
        converged,
        status,
        slack,
        stability: stab,
        relaxed: false,
    }
}

fn zero_slack(t: &mut Vector8, slack: &[bool; N_CABLES]) {
    for (ti, &sl) in t.iter_mut().zip(slack) {
        if sl {
            *ti = 0.0;
        }
    }
}
