//! The sphere driven by three omni-wheels through friction contacts: [`WristSim`].
//!
//! Inputs per step (all at the end of the step): the plate orientation `R = 0R1`, its
//! angular velocity `ω_p` (F0) and the wheel rates `φ̇` the cable loops impose. The wheels
//! are kinematic (massless, driven by stiff position-controlled winches), so the only
//! dynamics is the sphere's: with a spherical inertia `I` there is no gyroscopic term and
//!
//! `I ω̇ = R Aᵀ f + m_caster`,
//!
//! where `f_k` is the tangential force of contact k along its drive direction `v_k` (its
//! moment about O2 is `r_s n_k × f_k v_k = f_k A_kᵀ`, so the wheel torque is `τ_k = r_o f_k`
//! and `Aᵀ f = J_w⁻ᵀ τ`, as in MODEL.md). The slip of contact k is
//! `y_k = A_k ω_rel − r_o φ̇_k`: zero exactly when the sphere follows the wheel kinematics
//! `ω_rel = J_w φ̇`. Coulomb's law with limit `μN_k` (static while sticking, kinetic once
//! slipping) closes the problem; `contact.rs` solves it exactly each step.
//!
//! The step is implicit in velocity (end-of-step slips and friction), so it is stable for
//! any `dt` and a sticking contact sticks exactly: with no slip the relative rate *is*
//! `J_w φ̇`, bit for bit. Caster-ball friction `−c_v ω_rel − T_c ω_rel/√(|ω_rel|² + ε²)` is
//! applied implicitly too, its Coulomb part linearised about the previous rate. The
//! orientation advances by the exact rotation of the step's mean rate,
//! `0R2 ← exp(½(ω₀ + ω₁) dt) · 0R2`: exact for a constant rate (or a constant axis).

use super::contact::{self, ContactSolution};
use super::params::{CasterParams, ContactParams, SimParams};
use crate::geometry::rotation::exp_so3;
use crate::geometry::wrist::Wrist;
use crate::{Matrix3, Vector3};

/// Plate motion and wheel rates for one step (values at the end of the step).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WristInput {
    /// Plate orientation `0R1`.
    pub plate_r: Matrix3,
    /// Plate angular velocity in F0 (rad/s).
    pub plate_omega: Vector3,
    /// Omni-wheel rates driven by the cable loops (rad/s).
    pub phi_dot: Vector3,
}

/// The sphere's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SphereState {
    /// Absolute angular velocity of the sphere, F0 (rad/s).
    pub omega: Vector3,
    /// Angular velocity relative to the plate, F1 (rad/s).
    pub omega_rel: Vector3,
    /// Orientation `0R2`.
    pub orientation: Matrix3,
    /// Mean angular acceleration over the last step, F0 (rad/s²).
    pub omega_dot: Vector3,
    /// Which contacts slipped during the last step (they start the next one on kinetic
    /// friction).
    pub slipping: [bool; 3],
}

/// What happened at the contacts during one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WristStep {
    /// Wheel torque each contact had to transmit for the sphere to follow the wheels
    /// (all three sticking), N·m. A contact slips when this exceeds its limit (exactly so
    /// for an isotropic wrist, whose contacts are decoupled).
    pub required_torque: Vector3,
    /// Wheel torque actually transmitted, `τ_k = r_o f_k` (N·m); `|τ_k| ≤ limit_k`.
    pub wheel_torque: Vector3,
    /// Coulomb limit `r_o μ N_k` the contact worked against this step (N·m).
    pub torque_limit: Vector3,
    /// Tangential contact forces on the sphere along `v_k` (N).
    pub contact_force: Vector3,
    /// End-of-step slip velocities (m/s), 0 where sticking.
    pub slip_velocity: Vector3,
    /// Moment of the wheels on the sphere, F0 (N·m): `R Aᵀ f`.
    pub contact_moment: Vector3,
    /// Moment of the caster balls on the sphere, F0 (N·m).
    pub caster_moment: Vector3,
    /// The sphere moment `m_ext` (F0) to give forward kinetostatics next step: what the
    /// environment (friction and the sphere's inertia) applies, so that the cables' moment
    /// through the wheels balances it: `−R Aᵀ f`.
    pub m_ext: Vector3,
}

/// The simulated wrist: geometry from [`Wrist`], inertia and friction from [`SimParams`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WristSim {
    pub wrist: Wrist,
    /// Scalar moment of inertia of the sphere (kg·m²).
    pub inertia: f64,
    pub contact: ContactParams,
    pub caster: CasterParams,
    pub state: SphereState,
    /// `A⁻¹`, precomputed.
    a_inv: Matrix3,
    /// `A⁻ᵀ A⁻¹`: the metric of slips, constant in F1.
    g: Matrix3,
}

impl WristSim {
    /// The sphere at `orientation` (`0R2`), turning with the plate (no relative rotation).
    pub fn new(wrist: &Wrist, params: &SimParams, plate_omega: &Vector3, orientation: &Matrix3) -> Self {
        // `Wrist::new` refused singular layouts, so `A` is invertible: `J_w = A⁻¹ r_o`.
        let a_inv = wrist.j_w / wrist.params.omniwheel_radius;
        Self {
            wrist: *wrist,
            inertia: params.sphere.inertia(wrist.params.sphere_radius),
            contact: params.contact,
            caster: params.caster,
            state: SphereState {
                omega: *plate_omega,
                omega_rel: Vector3::zeros(),
                orientation: *orientation,
                omega_dot: Vector3::zeros(),
                slipping: [false; 3],
            },
            a_inv,
            g: a_inv.transpose() * a_inv,
        }
    }

    /// Coulomb limits (N) for the contacts, static or kinetic.
    fn limits(&self, kinetic: [bool; 3]) -> Vector3 {
        let c = &self.contact;
        Vector3::from_fn(|k, _| {
            let mu = if kinetic[k] { c.mu_kinetic } else { c.mu_static };
            mu * c.normal_force[k]
        })
    }

    /// Advances the sphere by `dt` (s). A `dt` that is not a positive number changes nothing
    /// and reports zero forces. Allocation-free.
    pub fn step(&mut self, input: &WristInput, dt: f64) -> WristStep {
        let zero = Vector3::zeros();
        if !(dt > 0.0 && dt.is_finite()) {
            return WristStep {
                required_torque: zero,
                wheel_torque: zero,
                torque_limit: self.limits(self.state.slipping) * self.wrist.params.omniwheel_radius,
                contact_force: zero,
                slip_velocity: zero,
                contact_moment: zero,
                caster_moment: zero,
                m_ext: zero,
            };
        }
        let (r, wp) = (&input.plate_r, &input.plate_omega);
        let r_o = self.wrist.params.omniwheel_radius;
        let w0 = self.state.omega;

        // Caster friction as an implicit damper: viscous plus Coulomb linearised at the last rate.
        let cs = &self.caster;
        let rel0 = w0 - wp;
        let damp = cs.viscous + cs.coulomb / (rel0.norm_squared() + cs.smoothing * cs.smoothing).sqrt();
        let m_dt = self.inertia / dt;
        let a = m_dt + damp;
        // Rate at the end of the step if no contact force acted.
        let w_free = (w0 * m_dt + wp * damp) / a;
        let rim = input.phi_dot * r_o;
        let y_star = self.wrist.a * (r.transpose() * (w_free - wp)) - rim;
        let h = self.g * a;

        // A contact that breaks loose this step transmits kinetic friction at once.
        let mut kinetic = self.state.slipping;
        let mut lim = self.limits(kinetic);
        let mut sol: ContactSolution = contact::solve(&h, &y_star, &lim);
        for _ in 0..3 {
            let mut changed = false;
            for (kin, &slips) in kinetic.iter_mut().zip(&sol.slipping) {
                if slips && !*kin {
                    *kin = true;
                    changed = true;
                }
            }
            if !changed {
                break;
            }
            let lim2 = self.limits(kinetic);
            if lim2 == lim {
                break;
            }
            lim = lim2;
            sol = contact::solve(&h, &y_star, &lim);
        }

        let omega_rel = if sol.slipping.iter().any(|&s| s) {
            self.a_inv * (sol.slip + rim)
        } else {
            // Sticking: the wheel kinematics, exactly.
            self.wrist.omega_rel(&input.phi_dot)
        };
        let w1 = wp + r * omega_rel;
        let contact_moment = r * (self.wrist.a.transpose() * sol.force);
        self.state = SphereState {
            omega: w1,
            omega_rel,
            orientation: exp_so3(&((w0 + w1) * (0.5 * dt))) * self.state.orientation,
            omega_dot: (w1 - w0) / dt,
            slipping: sol.slipping,
        };
        WristStep {
            required_torque: -(h * y_star) * r_o,
            wheel_torque: sol.force * r_o,
            torque_limit: lim * r_o,
            contact_force: sol.force,
            slip_velocity: sol.slip,
            contact_moment,
            caster_moment: -(w1 - wp) * damp,
            m_ext: -contact_moment,
        }
    }
}
