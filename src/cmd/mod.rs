//! One module per subcommand: turn arguments into library calls and results into text.

pub mod arrange;
pub mod arrange_scales;
pub mod bridge;
pub mod core;
pub mod equilibrium;
pub mod equilibrium_ws;
pub mod export;
pub mod fmt;
pub mod info;
pub mod play;
pub mod player;
pub mod pose;
pub mod progress;
pub mod record;
pub mod replay;
pub mod sim;
pub mod simulate;
pub mod teleop;
pub mod tui;
pub mod up;
pub mod urdf;
pub mod workspace;
