//! # cdpr-design
//!
//! The offline design studies of the robot: what a researcher runs for minutes or hours to
//! choose a cable arrangement, never what runs in the 1 kHz tick. Everything here is built
//! on the pure model (`cdpr-model`) and is the workspace's only parallel code (rayon).
//!
//! - [`workspace`]: the static workspace on a grid (a tension distribution per point, at a
//!   fixed plate orientation).
//! - [`equilibrium`]: the equilibrium workspace of the under-actuated robot: at each point,
//!   whether a stable equilibrium with tensions in bounds and tilt within a bound exists
//!   ([`equilibrium::workspace`]), found by a search of the family of equilibria
//!   ([`equilibrium::family`]) with a lattice scan as last resort ([`equilibrium::scan`]).
//! - [`arrange`]: the arrangement enumeration and the exact branch-and-bound search over it
//!   ([`arrange::search`], with the equilibrium objective in [`arrange::search_eq`]), the
//!   local refinement of anchor positions ([`arrange::refine`]), plate-scale studies
//!   ([`arrange::plate_scale`]) and writing a chosen arrangement back into a config
//!   ([`arrange::rewrite`]).
//! - [`study`]: one whole study as `cdpr arrange` runs it (search, climbs, the winner and the
//!   config's own arrangement evaluated in full), with typed, schema-described reports.
//! - [`report`]: the typed `summary.json` of `cdpr workspace` (both workspaces).

pub mod arrange;
pub mod equilibrium;
pub mod report;
pub mod study;
pub mod workspace;
