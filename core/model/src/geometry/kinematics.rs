//! Plate kinematics and statics at one pose: cable vectors, the wrench matrix `W` (9×8),
//! the external wrench, motor coordinates and rates.
//!
//! Everything here is a pure function of plain data on fixed-size nalgebra types; no call
//! allocates (a counting-allocator test holds us to it).

use crate::error::ModelError;
use crate::geometry::robot::Robot;
use crate::{Matrix3, Matrix6x8, Matrix9x8, Vector3, Vector8, Vector9, N_CABLES};

/// Plate pose: O1 in F0 and `R = 0R1`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    pub p: Vector3,
    pub r: Matrix3,
}

impl Pose {
    /// Pose at `p` with orientation from roll, pitch, yaw (radians).
    pub fn from_rpy(p: Vector3, roll: f64, pitch: f64, yaw: f64) -> Self {
        Self {
            p,
            r: crate::geometry::rotation::rot_rpy(roll, pitch, yaw),
        }
    }
    /// Pose at `p` with `R = I`.
    pub fn at(p: Vector3) -> Self {
        Self {
            p,
            r: Matrix3::identity(),
        }
    }
    fn is_finite(&self) -> bool {
        self.p.iter().chain(self.r.iter()).all(|x| x.is_finite())
    }
}

/// Velocity of the moving assembly, all in F0: `xi = [v_O1; omega_plate; omega_rel]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Twist {
    /// Velocity of O1.
    pub v: Vector3,
    /// Angular velocity of the plate.
    pub omega: Vector3,
    /// Angular velocity of the sphere relative to the plate, expressed in F0.
    pub omega_rel: Vector3,
}

impl Twist {
    /// `xi` as one 9-vector.
    pub fn as_vector(&self) -> Vector9 {
        let mut x = Vector9::zeros();
        x.fixed_rows_mut::<3>(0).copy_from(&self.v);
        x.fixed_rows_mut::<3>(3).copy_from(&self.omega);
        x.fixed_rows_mut::<3>(6).copy_from(&self.omega_rel);
        x
    }
}

/// Cable geometry at one pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cables {
    /// `l_i = a_i - p - R b_i` (anchor → exit, F0).
    pub vectors: [Vector3; N_CABLES],
    pub lengths: Vector8,
    /// `u_i = l_i / |l_i|`.
    pub units: [Vector3; N_CABLES],
    /// `R b_i`: anchor offsets from O1 in F0.
    pub anchors_f0: [Vector3; N_CABLES],
}

/// Everything the model says about one pose (what a tick or `cdpr pose` needs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Eval {
    pub pose: Pose,
    pub cables: Cables,
    /// `W = [W_TP; W_SW]`.
    pub w: Matrix9x8,
    /// `w_e = [M g; (R c) × M g; m_ext]`, so that `W t + w_e = 0` at equilibrium.
    pub w_e: Vector9,
}

impl Eval {
    /// The six plate rows `W_TP`.
    pub fn w_tp(&self) -> Matrix6x8 {
        self.w.fixed_rows::<6>(0).into_owned()
    }
}

impl Robot {
    /// Cable vectors, lengths and unit vectors; fails on a zero-length cable or a non-finite pose.
    pub fn cables(&self, pose: &Pose) -> Result<Cables, ModelError> {
        if !pose.is_finite() {
            return Err(ModelError::NonFinitePose);
        }
        let mut c = Cables {
            vectors: [Vector3::zeros(); N_CABLES],
            lengths: Vector8::zeros(),
            units: [Vector3::zeros(); N_CABLES],
            anchors_f0: [Vector3::zeros(); N_CABLES],
        };
        for i in 0..N_CABLES {
            let rb = pose.r * self.b[i];
            let l = self.a[i] - pose.p - rb;
            let n = l.norm();
            if n < 1e-9 {
                return Err(ModelError::ZeroLength { cable: i + 1 });
            }
            c.vectors[i] = l;
            c.lengths[i] = n;
            c.units[i] = l / n;
            c.anchors_f0[i] = rb;
        }
        Ok(c)
    }

    /// The wrench matrix `W` (9×8): `[u_i; (R b_i) × u_i]` over `R J_w^-T W_c`.
    pub fn wrench_matrix(&self, pose: &Pose, cables: &Cables) -> Matrix9x8 {
        let mut w = Matrix9x8::zeros();
        for i in 0..N_CABLES {
            let u = cables.units[i];
            let d = cables.anchors_f0[i].cross(&u);
            let mut col = w.column_mut(i);
            col.fixed_rows_mut::<3>(0).copy_from(&u);
            col.fixed_rows_mut::<3>(3).copy_from(&d);
        }
        let sw = pose.r * self.wrist_block;
        w.fixed_rows_mut::<3>(6).copy_from(&sw);
        w
    }

    /// External wrench `w_e` with gravity and a sphere moment `m_ext` (F0).
    pub fn external_wrench(&self, pose: &Pose, m_ext: &Vector3) -> Vector9 {
        let f = self.gravity_vector() * self.mass;
        let m = (pose.r * self.center_of_mass).cross(&f);
        let mut w = Vector9::zeros();
        w.fixed_rows_mut::<3>(0).copy_from(&f);
        w.fixed_rows_mut::<3>(3).copy_from(&m);
        w.fixed_rows_mut::<3>(6).copy_from(m_ext);
        w
    }

    /// The full model evaluation at a pose.
    pub fn eval(&self, pose: &Pose, m_ext: &Vector3) -> Result<Eval, ModelError> {
        let cables = self.cables(pose)?;
        let w = self.wrench_matrix(pose, &cables);
        let w_e = self.external_wrench(pose, m_ext);
        Ok(Eval {
            pose: *pose,
            cables,
            w,
            w_e,
        })
    }

    /// Motor coordinates `q` (cable paid out by each winch) from plate pose and wheel angles.
    ///
    /// Single cable: `q_i = l_i`; loop k: `q_i = l_i - r_d phi_k`, `q_j = l_j + r_d phi_k`.
    pub fn motor_coordinates(&self, pose: &Pose, phi: &Vector3) -> Result<Vector8, ModelError> {
        let c = self.cables(pose)?;
        Ok(self.motor_coordinates_from_lengths(&c.lengths, phi))
    }

    /// Motor coordinates from already computed lengths.
    pub fn motor_coordinates_from_lengths(&self, lengths: &Vector8, phi: &Vector3) -> Vector8 {
        let mut q = *lengths;
        for (k, pair) in self.loops.iter().enumerate() {
            q[pair[0]] -= self.drum_radius * phi[k];
            q[pair[1]] += self.drum_radius * phi[k];
        }
        q
    }

    /// Motor rates `q_dot = -W^T xi`.
    pub fn motor_rates(&self, w: &Matrix9x8, twist: &Twist) -> Vector8 {
        -(w.transpose() * twist.as_vector())
    }

    /// Wheel rates `phi_dot` for a relative sphere rate given in F0 at plate orientation `r`.
    pub fn wheel_rates(&self, r: &Matrix3, omega_rel_f0: &Vector3) -> Vector3 {
        self.wrist.wheel_rates(&(r.transpose() * omega_rel_f0))
    }

    /// Wheel torques implied by cable tensions: `tau = W_c t`.
    pub fn wheel_torques(&self, t: &Vector8) -> Vector3 {
        self.w_c * t
    }
}
