//! The equilibrium workspace: where the under-actuated robot can hang still.
//!
//! [`workspace`] decides a point (a stable equilibrium in bounds within the tilt bound?),
//! [`family`] searches the two-parameter family of equilibria at a point, and [`scan`] is
//! the exhaustive lattice scan of orientations used as the family search's last resort and
//! by the brute-force tests.

pub mod family;
pub mod scan;
pub mod workspace;
