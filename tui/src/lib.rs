//! # cdpr-tui
//!
//! The terminal UI of cdpr: tensions against their bounds, pose and tilt, sphere rates
//! desired vs measured, the workspace slice the plate is in, loop health and events; an
//! operator console (motion keys with a dead man, control, e-stop, reset); and the keys of
//! a recording player.
//!
//! Events → actions → update → render over read-only state:
//! - [`source`]: a [`DataSource`] yields [`Update`]s (telemetry, events, control, link);
//!   a [`CommandSink`] takes the console's [`Outgoing`] commands;
//! - [`state`]: [`AppState`] and its `on_*` updates (connection staleness, history, slice);
//!   [`eventlog`]: the events list (who numbered each event, repeats folded);
//! - [`action`]: keys → [`Action`] → [`update`] → [`Outgoing`]; [`console_tick`] (the dead
//!   man and the 20 Hz velocity stream);
//! - [`render`]: one module per panel, [`render()`](render::render) and [`render_to_buffer`];
//! - [`remote`]: the Zenoh source and sink (through the bridge's arbitration);
//! - [`app`]: the loop ([`run`]) and its terminal-free iteration ([`app::step`]).

pub mod action;
pub mod app;
pub mod eventlog;
pub mod history;
pub mod remote;
pub mod render;
pub mod robot_view;
pub mod source;
pub mod state;
pub mod terminal;

pub use action::{action_for_key, console_tick, update, Action, Axis, Outgoing, PlayerControl};
pub use app::{run, RunOptions, TuiError};
pub use render::{render, render_to_buffer};
pub use robot_view::{RobotView, WorkspaceSlice};
pub use source::{CommandSink, DataSource, IceoryxSource, NullSink, SourceError, Update};
pub use state::{AppState, Connection, Control, ControlInfo, Mode, PlayerStatus};
