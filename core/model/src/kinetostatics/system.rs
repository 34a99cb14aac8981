//! The equations of kinetostatics at one state and their analytic derivatives.
//!
//! Two forms of the same equations live here:
//!
//! - the *model form* of `docs/model.md`, `[q(p, R, phi) - q_cmd; W t + w_e]` (17 rows, SI
//!   units), with [`forward_residual`] and [`forward_jacobian`]: what the brief specifies and
//!   what a finite-difference test checks;
//! - the *solver form*: the same zero set, but the three wrist rows written as loop torques
//!   (`W_c t + J_w^T R^T m_ext`, obtained by multiplying the model's wrist rows by the
//!   constant, invertible `J_w^T R^T`) and every row and unknown made dimensionless. The
//!   torque form is linear in `t` and, with a free sphere, independent of the pose, and a
//!   loop whose two strands are both slack then shows up as one identically-zero row that can
//!   be swapped for a pin on its wheel angle (see `forward.rs`).
//!
//! Pose increments are spatial: `xi = [dp; dtheta]` with `R <- exp(dtheta) R` (F0).

use super::Scales;
use crate::error::ModelError;
use crate::geometry::kinematics::{Cables, Pose};
use crate::geometry::robot::Robot;
use crate::geometry::rotation::skew;
use crate::{Matrix3, Vector3, Vector8, Vector9, N_CABLES};
use nalgebra::{SMatrix, SVector};

/// 17-vector: `[q - q_cmd (8); W t + w_e (9)]`.
pub type Vector17 = SVector<f64, 17>;
/// 17×17 Jacobian, columns `[dp (3); dtheta (3); dphi (3); dt (8)]`.
pub type Matrix17 = SMatrix<f64, 17, 17>;
pub(crate) type Matrix9x6 = SMatrix<f64, 9, 6>;
pub(crate) type Matrix9x3 = SMatrix<f64, 9, 3>;

/// Derivatives of cable i's wrench column `[u_i; (R b_i) × u_i]` per unit tension.
///
/// From `dl_i = -(dp + dtheta × R b_i)` and `du_i = (I - u u^T) dl_i / l_i`:
/// `du/dp = -P/l`, `du/dtheta = P [Rb]× / l`, `d(Rb × u)/dp = -[Rb]× P / l` (the transpose of
/// `du/dtheta`: the stiffness is symmetric), `d(Rb × u)/dtheta = [u]× [Rb]× + [Rb]× P [Rb]× / l`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct CableBlocks {
    pub du_dp: Matrix3,
    pub du_dth: Matrix3,
    pub dm_dp: Matrix3,
    pub dm_dth: Matrix3,
}

#[inline]
pub(crate) fn cable_blocks(c: &Cables, i: usize) -> CableBlocks {
    let u = c.units[i];
    let s = skew(&c.anchors_f0[i]);
    let pm = (Matrix3::identity() - u * u.transpose()) / c.lengths[i];
    let a = pm * s;
    CableBlocks {
        du_dp: -pm,
        du_dth: a,
        dm_dp: a.transpose(),
        dm_dth: skew(&u) * s + s * a,
    }
}

/// The equilibrium rows in solver form and physical units, with their pose derivative.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Equilibrium {
    /// `[sum t u + M g ; sum t (Rb × u) + (Rc) × M g ; W_c t + J_w^T R^T m_ext]`.
    pub e: Vector9,
    /// `d e / d[dp; dtheta]` at fixed tensions.
    pub d_pose: Matrix9x6,
}

/// Solver-form equilibrium rows (physical units) and their derivative with respect to the pose.
pub(crate) fn equilibrium(
    robot: &Robot,
    c: &Cables,
    r: &Matrix3,
    t: &Vector8,
    m_ext: &Vector3,
) -> Equilibrium {
    let f = robot.gravity_vector() * robot.mass;
    let rc = r * robot.center_of_mass;
    let mut force = f;
    let mut moment = rc.cross(&f);
    let mut d = Matrix9x6::zeros();
    for i in 0..N_CABLES {
        let u = c.units[i];
        force += u * t[i];
        moment += c.anchors_f0[i].cross(&u) * t[i];
        let b = cable_blocks(c, i);
        let ti = t[i];
        add_block(&mut d, 0, 0, &(b.du_dp * ti));
        add_block(&mut d, 0, 3, &(b.du_dth * ti));
        add_block(&mut d, 3, 0, &(b.dm_dp * ti));
        add_block(&mut d, 3, 3, &(b.dm_dth * ti));
    }
    // d((Rc) × f) = (dtheta × Rc) × f = [f]× [Rc]× dtheta.
    add_block(&mut d, 3, 3, &(skew(&f) * skew(&rc)));
    let rtm = r.transpose() * m_ext;
    let jwt = robot.wrist.j_w.transpose();
    let wrist = robot.w_c * t + jwt * rtm;
    // R^T m with R <- exp(dtheta) R becomes R^T (m + m × dtheta).
    add_block(&mut d, 6, 3, &(jwt * r.transpose() * skew(m_ext)));
    let mut e = Vector9::zeros();
    e.fixed_rows_mut::<3>(0).copy_from(&force);
    e.fixed_rows_mut::<3>(3).copy_from(&moment);
    e.fixed_rows_mut::<3>(6).copy_from(&wrist);
    Equilibrium { e, d_pose: d }
}

#[inline]
pub(crate) fn add_block<const R: usize, const C: usize>(
    m: &mut SMatrix<f64, R, C>,
    r0: usize,
    c0: usize,
    b: &Matrix3,
) {
    let mut v = m.fixed_view_mut::<3, 3>(r0, c0);
    v += b;
}

/// The 17 residuals of forward kinetostatics in the model's form and SI units:
/// `[q(p, R, phi) - q_cmd; W(p, R) t + w_e(R)]`.
pub fn forward_residual(
    robot: &Robot,
    pose: &Pose,
    phi: &Vector3,
    t: &Vector8,
    q_cmd: &Vector8,
    m_ext: &Vector3,
) -> Result<Vector17, ModelError> {
    let ev = robot.eval(pose, m_ext)?;
    let q = robot.motor_coordinates_from_lengths(&ev.cables.lengths, phi);
    let mut f = Vector17::zeros();
    f.fixed_rows_mut::<8>(0).copy_from(&(q - q_cmd));
    f.fixed_rows_mut::<9>(8).copy_from(&(ev.w * t + ev.w_e));
    Ok(f)
}

/// Analytic Jacobian of [`forward_residual`] with respect to `[dp; dtheta; dphi; dt]`, the
/// rotation updated as `R <- exp(dtheta) R` (F0).
///
/// Blocks: lengths `[-W_TP^T, -W_c^T, 0]`; equilibrium `[d(W t + w_e)/dxi, 0, W]`, where the
/// wrist rows `R J_w^-T W_c t` turn with the plate: `d(R M t) = dtheta × (R M t)`.
pub fn forward_jacobian(
    robot: &Robot,
    pose: &Pose,
    t: &Vector8,
    m_ext: &Vector3,
) -> Result<Matrix17, ModelError> {
    let ev = robot.eval(pose, m_ext)?;
    let eq = equilibrium(robot, &ev.cables, &pose.r, t, m_ext);
    let mut j = Matrix17::zeros();
    let wtp_t = ev.w.fixed_rows::<6>(0).transpose();
    j.fixed_view_mut::<8, 6>(0, 0).copy_from(&(-wtp_t));
    j.fixed_view_mut::<8, 3>(0, 6)
        .copy_from(&(-robot.w_c.transpose()));
    j.fixed_view_mut::<6, 6>(8, 0)
        .copy_from(&eq.d_pose.fixed_rows::<6>(0));
    let wrist_moment = pose.r * (robot.wrist_block * t);
    j.fixed_view_mut::<3, 3>(14, 3).copy_from(&(-skew(&wrist_moment)));
    j.fixed_view_mut::<9, 8>(8, 9).copy_from(&ev.w);
    Ok(j)
}

/// Which equations are in force: taut cables keep their length equation; a slack cable's
/// equation becomes `t_i = 0`; a loop with both strands slack has its torque row (which no
/// longer involves any unknown tension) replaced by a pin on its wheel angle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Layout {
    pub taut: [bool; N_CABLES],
    pub pinned: [bool; 3],
}

impl Layout {
    pub fn all_taut() -> Self {
        Self {
            taut: [true; N_CABLES],
            pinned: [false; 3],
        }
    }
    pub fn from_slack(robot: &Robot, slack: &[bool; N_CABLES]) -> Self {
        let mut l = Self::all_taut();
        for (taut, &sl) in l.taut.iter_mut().zip(slack) {
            *taut = !sl;
        }
        for (k, pair) in robot.loops.iter().enumerate() {
            l.pinned[k] = slack[pair[0]] && slack[pair[1]];
        }
        l
    }
}

/// The unknowns of forward kinetostatics (physical units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct State {
    pub pose: Pose,
    pub phi: Vector3,
    pub t: Vector8,
}

/// Scales of the 17 unknowns: `[dp; dtheta; dphi; dt] = diag(col) y` with `y` dimensionless.
pub(crate) fn col_scales(sc: &Scales) -> Vector17 {
    let mut c = Vector17::zeros();
    for k in 0..3 {
        c[k] = sc.len;
        c[3 + k] = 1.0;
        c[6 + k] = sc.len / sc.drum;
    }
    for i in 0..N_CABLES {
        c[9 + i] = sc.force;
    }
    c
}

/// Scales of the 17 solver-form rows (lengths, forces, moments, loop torques).
pub(crate) fn row_scales(sc: &Scales) -> Vector17 {
    let mut r = Vector17::zeros();
    for i in 0..N_CABLES {
        r[i] = sc.len;
    }
    for k in 0..3 {
        r[8 + k] = sc.force;
        r[11 + k] = sc.force * sc.len;
        r[14 + k] = sc.force * sc.drum;
    }
    r
}

/// Applies a dimensionless increment `y`: `p += L y_p`, `R <- exp(y_theta) R`, ...
pub(crate) fn retract(x: &State, y: &Vector17, cs: &Vector17) -> State {
    let dp = Vector3::new(y[0] * cs[0], y[1] * cs[1], y[2] * cs[2]);
    let dth = Vector3::new(y[3], y[4], y[5]);
    let mut out = *x;
    out.pose.p += dp;
    out.pose.r = crate::geometry::rotation::exp_so3(&dth) * x.pose.r;
    for k in 0..3 {
        out.phi[k] += y[6 + k] * cs[6 + k];
    }
    for i in 0..N_CABLES {
        out.t[i] += y[9 + i] * cs[9 + i];
    }
    out
}

/// Solver-form residual `F` (dimensionless) and, if asked, its Jacobian with respect to `y`.
///
/// `None` when the state is unusable (a zero-length cable, a non-finite pose).
#[allow(clippy::too_many_arguments)]
pub(crate) fn solver_system(
    robot: &Robot,
    sc: &Scales,
    x: &State,
    q_cmd: &Vector8,
    m_ext: &Vector3,
    lay: &Layout,
    phi_ref: &Vector3,
    jac: Option<&mut Matrix17>,
) -> Option<Vector17> {
    let c = robot.cables(&x.pose).ok()?;
    let q = robot.motor_coordinates_from_lengths(&c.lengths, &x.phi);
    let eq = equilibrium(robot, &c, &x.pose.r, &x.t, m_ext);
    let rs = row_scales(sc);
    let mut f = Vector17::zeros();
    for i in 0..N_CABLES {
        f[i] = if lay.taut[i] { q[i] - q_cmd[i] } else { x.t[i] };
    }
    for k in 0..9 {
        f[8 + k] = eq.e[k];
    }
    for k in 0..3 {
        if lay.pinned[k] {
            f[14 + k] = x.phi[k] - phi_ref[k];
        }
    }
    // Pinned rows and slack rows have their own natural scale.
    let mut rs_eff = rs;
    for i in 0..N_CABLES {
        if !lay.taut[i] {
            rs_eff[i] = sc.force;
        }
    }
    for k in 0..3 {
        if lay.pinned[k] {
            rs_eff[14 + k] = sc.len / sc.drum;
        }
    }
    for k in 0..17 {
        f[k] /= rs_eff[k];
    }
    if !f.iter().all(|v| v.is_finite()) {
        return None;
    }
    if let Some(j) = jac {
        j.fill(0.0);
        for i in 0..N_CABLES {
            if lay.taut[i] {
                let u = c.units[i];
                let m = c.anchors_f0[i].cross(&u);
                for k in 0..3 {
                    j[(i, k)] = -u[k];
                    j[(i, 3 + k)] = -m[k];
                }
            } else {
                j[(i, 9 + i)] = 1.0;
            }
        }
        for (k, pair) in robot.loops.iter().enumerate() {
            for (s, &i) in pair.iter().enumerate() {
                if lay.taut[i] {
                    // q_{i_k} = l - r_d phi_k, q_{j_k} = l + r_d phi_k.
                    j[(i, 6 + k)] = if s == 0 {
                        -robot.drum_radius
                    } else {
                        robot.drum_radius
                    };
                }
            }
        }
        j.fixed_view_mut::<9, 6>(8, 0).copy_from(&eq.d_pose);
        for i in 0..N_CABLES {
            let u = c.units[i];
            let m = c.anchors_f0[i].cross(&u);
            for k in 0..3 {
                j[(8 + k, 9 + i)] = u[k];
                j[(11 + k, 9 + i)] = m[k];
                j[(14 + k, 9 + i)] = robot.w_c[(k, i)];
            }
        }
        for k in 0..3 {
            if lay.pinned[k] {
                for col in 0..17 {
                    j[(14 + k, col)] = 0.0;
                }
                j[(14 + k, 6 + k)] = 1.0;
            }
        }
        let cs = col_scales(sc);
        for r in 0..17 {
            for col in 0..17 {
                j[(r, col)] *= cs[col] / rs_eff[r];
            }
        }
    }
    Some(f)
}
