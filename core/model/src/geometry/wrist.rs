//! The parallel spherical wrist (PSW): three omni-wheels on a cone around the sphere.
//!
//! All vectors are in F1 relative to the sphere centre O2. We build `A` from the vector
//! formula `A_k = r_s (n_k × v_k)^T` rather than the paper's component matrix, which
//! has `cos(gamma)` where `sin(gamma)` belongs (MODEL.md, known slips).

use crate::{Matrix3, Vector3};

/// Geometric parameters of the wrist, already in SI units and radians.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WristParams {
    pub sphere_radius: f64,
    pub omniwheel_radius: f64,
    pub alpha: f64,
    pub beta: f64,
    pub gamma: [f64; 3],
    /// Sphere centre O2 in F1.
    pub center: Vector3,
}

/// The wrist with its Jacobians computed once at start (they do not depend on the pose).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wrist {
    pub params: WristParams,
    /// Contact normals `n_k` (F1).
    pub normals: [Vector3; 3],
    /// Horizontal tangents `t_k` (F1).
    pub tangents: [Vector3; 3],
    /// Actuation directions `v_k` (F1).
    pub actuation: [Vector3; 3],
    /// Forward Jacobian `A` (rows `r_s (n_k × v_k)^T`).
    pub a: Matrix3,
    /// Inverse Jacobian `B = r_o I`.
    pub b: Matrix3,
    /// `J_w = A^-1 B`: `omega_rel (F1) = J_w phi_dot`.
    pub j_w: Matrix3,
    /// `J_w^-1 = B^-1 A`: wheel rates from a relative sphere rate.
    pub j_w_inv: Matrix3,
    /// `J_w^-T`: sphere moment (F1) from wheel torques, by power balance.
    pub j_w_inv_t: Matrix3,
}

/// The wrist cannot be used: `A` is (nearly) singular.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SingularWrist {
    /// `|det(A / r_s)|`, the scale-free measure that was too small.
    pub det: f64,
}

/// Below this `|det(A / r_s)|` the wrist is refused as singular. The isotropic wrist has 1.
pub const SINGULAR_DET: f64 = 1e-6;

impl Wrist {
    /// Computes the contact geometry and Jacobians; refuses a singular layout.
    pub fn new(params: WristParams) -> Result<Self, SingularWrist> {
        let (sa, ca) = params.alpha.sin_cos();
        let (sb, cb) = params.beta.sin_cos();
        let mut normals = [Vector3::zeros(); 3];
        let mut tangents = [Vector3::zeros(); 3];
        let mut actuation = [Vector3::zeros(); 3];
        let mut a = Matrix3::zeros();
        for k in 0..3 {
            let (sg, cg) = params.gamma[k].sin_cos();
            let n = Vector3::new(sa * cg, sa * sg, ca);
            let t = Vector3::new(-sg, cg, 0.0);
            let v = t * cb + n.cross(&t) * sb;
            let row = n.cross(&v) * params.sphere_radius;
            a.set_row(k, &row.transpose());
            normals[k] = n;
            tangents[k] = t;
            actuation[k] = v;
        }
        let det = (a / params.sphere_radius).determinant();
        if !det.is_finite() || det.abs() < SINGULAR_DET {
            return Err(SingularWrist { det: det.abs() });
        }
        let b = Matrix3::identity() * params.omniwheel_radius;
        let a_inv = a.try_inverse().ok_or(SingularWrist { det: det.abs() })?;
        let j_w = a_inv * b;
        let j_w_inv = a / params.omniwheel_radius;
        let j_w_inv_t = j_w_inv.transpose();
        Ok(Self {
            params,
            normals,
            tangents,
            actuation,
            a,
            b,
            j_w,
            j_w_inv,
            j_w_inv_t,
        })
    }

    /// Sphere angular velocity relative to the plate (F1) from wheel rates.
    pub fn omega_rel(&self, phi_dot: &Vector3) -> Vector3 {
        self.j_w * phi_dot
    }

    /// Wheel rates that give a relative sphere angular velocity (F1).
    pub fn wheel_rates(&self, omega_rel: &Vector3) -> Vector3 {
        self.j_w_inv * omega_rel
    }

    /// Moment on the sphere (F1) produced by wheel torques: `m = J_w^-T tau`.
    pub fn sphere_moment(&self, tau: &Vector3) -> Vector3 {
        self.j_w_inv_t * tau
    }

    /// Wheel torques that balance a sphere moment (F1): `tau = J_w^T m`.
    pub fn wheel_torques(&self, m: &Vector3) -> Vector3 {
        self.j_w.transpose() * m
    }

    /// Contact point `C_k = O2 + r_s n_k` in F1.
    pub fn contact_point(&self, k: usize) -> Vector3 {
        self.params.center + self.normals[k] * self.params.sphere_radius
    }
}

/// `alpha` at which the wrist with `beta = 0` is isotropic: `tan^2(alpha) = 1/2`.
pub fn isotropic_alpha() -> f64 {
    (1.0 / 2f64.sqrt()).atan()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::condition_number;
    use proptest::prelude::*;

    fn params(alpha: f64, beta: f64) -> WristParams {
        WristParams {
            sphere_radius: 0.1,
            omniwheel_radius: 0.025,
            alpha,
            beta,
            gamma: [0.0, 120f64.to_radians(), 240f64.to_radians()],
            center: Vector3::new(0.0, 0.0, -0.15),
        }
    }

    #[test]
    fn isotropic_at_atan_inv_sqrt2() {
        let w = Wrist::new(params(isotropic_alpha(), 0.0)).unwrap();
        let jtj = w.j_w.transpose() * w.j_w;
        let s = jtj[(0, 0)];
        assert!((jtj - Matrix3::identity() * s).norm() < 1e-12 * s);
        assert!((condition_number(&w.j_w) - 1.0).abs() < 1e-12);
        // Rows of A / r_s orthonormal.
        let an = w.a / 0.1;
        assert!((an * an.transpose() - Matrix3::identity()).norm() < 1e-12);
    }

    #[test]
    fn not_isotropic_elsewhere() {
        for (alpha, beta) in [(0.5, 0.0), (35.2f64.to_radians(), 0.0), (isotropic_alpha(), 0.2)] {
            let w = Wrist::new(params(alpha, beta)).unwrap();
            assert!(condition_number(&w.j_w) > 1.0 + 1e-4, "alpha {alpha} beta {beta}");
        }
    }

    #[test]
    fn flat_cone_is_singular() {
        // alpha = 90 deg, beta = 90 deg: every n×v is vertical, A has rank one.
        let e = Wrist::new(params(std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_2));
        assert!(e.is_err());
    }

    #[test]
    fn contact_velocity_matches_wheel_surface_speed() {
        // Physics behind A: the sphere surface at C_k moves along v_k as fast as the wheel rim.
        let w = Wrist::new(params(isotropic_alpha(), 0.1)).unwrap();
        let phi_dot = Vector3::new(1.0, -2.0, 0.5);
        let om = w.omega_rel(&phi_dot);
        for k in 0..3 {
            let r = w.normals[k] * w.params.sphere_radius;
            let surf = om.cross(&r).dot(&w.actuation[k]);
            assert!((surf - w.params.omniwheel_radius * phi_dot[k]).abs() < 1e-12);
        }
    }

    proptest! {
        #[test]
        fn power_balance(t in prop::array::uniform3(-5.0f64..5.0), p in prop::array::uniform3(-50.0f64..50.0),
                         alpha in 0.2f64..1.3, beta in -0.6f64..0.6) {
            let w = Wrist::new(params(alpha, beta)).unwrap();
            let tau = Vector3::from(t);
            let phi_dot = Vector3::from(p);
            let m = w.sphere_moment(&tau);
            let om = w.omega_rel(&phi_dot);
            let lhs = tau.dot(&phi_dot);
            let rhs = m.dot(&om);
            prop_assert!((lhs - rhs).abs() <= 1e-9 * (1.0 + lhs.abs()));
            // And the torques that balance m are tau again.
            prop_assert!((w.wheel_torques(&m) - tau).norm() < 1e-9 * (1.0 + tau.norm()));
        }
    }
}
