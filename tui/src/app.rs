//! The event loop: poll the source, read keys, update, draw, send.
//!
//! [`step`] is one iteration without the terminal (the tests drive it with a script
//! source and a recording sink); [`run`] wraps it with the terminal, the key reader and
//! the frame pacing.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use ratatui::crossterm::event::{self, Event as TermEvent, KeyEvent};

use crate::action::{action_for_key, console_tick, update, Outgoing};
use crate::render::render;
use crate::source::{CommandSink, DataSource, SourceError, Update};
use crate::state::{AppState, Mode, Severity};
use crate::terminal::TerminalGuard;

/// A failure of the UI loop.
#[derive(Debug, thiserror::Error)]
pub enum TuiError {
    #[error("terminal: {0}")]
    Io(#[from] std::io::Error),
    #[error(transparent)]
    Source(#[from] SourceError),
}

/// How [`run`] runs.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Header title; empty keeps the state's.
    pub title: String,
    /// The mode to run in (overrides the state's).
    pub mode: Mode,
    /// Frames per second at most (redraws happen only when something changed).
    pub max_fps: f64,
    /// Set from elsewhere (a signal handler, a supervisor) to stop the loop.
    pub stop: Arc<AtomicBool>,
}

impl Default for RunOptions {
    fn default() -> Self {
        Self {
            title: String::new(),
            mode: Mode::Monitor,
            max_fps: 30.0,
            stop: Arc::new(AtomicBool::new(false)),
        }
    }
}

/// Applies one source update.
pub fn apply(state: &mut AppState, u: Update, now: f64) {
    match u {
        Update::Telemetry(t) => state.on_telemetry(&t, now),
        Update::Event(e) => state.on_event(&e),
        Update::Announced { event, message } => state.on_announcement(&event, &message),
        Update::Player(p) => state.on_player(p),
        Update::Truth(t) => state.on_truth(&t, now),
        Update::Control(c) => state.on_control(c),
        Update::ControlRefused(why) => {
            state.set_status(format!("control refused: {why}"), Severity::Warn, now)
        }
        Update::Connection(up) => state.on_link(up, now),
    }
}

/// Sends `o`, reporting a failure in the header rather than stopping the UI (a display
/// that dies when its command link does would hide the robot's state when it matters).
pub fn send(state: &mut AppState, sink: &mut dyn CommandSink, o: &Outgoing, now: f64) {
    if let Err(e) = sink.send(o) {
        let severity = if matches!(o, Outgoing::Estop) {
            Severity::Alarm
        } else {
            Severity::Warn
        };
        let what = match o {
            Outgoing::Velocity { .. } => "velocity",
            Outgoing::Hold => "hold",
            Outgoing::Estop => "E-STOP",
            Outgoing::Reset => "reset",
            Outgoing::Acquire => "acquire",
            Outgoing::Release => "release",
            Outgoing::Player(_) => "player request",
        };
        state.set_status(format!("{what} NOT sent: {e}"), severity, now);
    }
}

/// One loop iteration without the terminal: drain the source, apply `keys`, tick the
/// connection and the console, send what comes out. `buf` is scratch (kept by the caller
/// so the loop does not allocate).
pub fn step(
    state: &mut AppState,
    source: &mut dyn DataSource,
    sink: &mut dyn CommandSink,
    keys: &[KeyEvent],
    now: f64,
    buf: &mut Vec<Update>,
) {
    buf.clear();
    if let Err(e) = source.poll(buf) {
        let text = format!("source: {e}");
        if state.status.as_ref().is_none_or(|s| s.text != text) {
            state.set_status(text, Severity::Warn, now);
        }
    }
    for u in buf.drain(..) {
        apply(state, u, now);
    }
    for k in keys {
        if let Some(a) = action_for_key(*k, state) {
            if let Some(o) = update(state, a, now) {
                send(state, sink, &o, now);
            }
        }
    }
    state.on_tick(now);
    if let Some(o) = console_tick(state, now) {
        send(state, sink, &o, now);
    }
}

/// Runs the UI until `q`, Ctrl-C, or `opts.stop`. The terminal is restored on every exit
/// path, panics included.
pub fn run(
    source: &mut dyn DataSource,
    sink: &mut dyn CommandSink,
    mut state: AppState,
    opts: RunOptions,
) -> Result<(), TuiError> {
    if !opts.title.is_empty() {
        state.title = opts.title.clone();
    }
    state.mode = opts.mode;
    state.source = source.describe();
    let frame = Duration::from_secs_f64(1.0 / opts.max_fps.clamp(1.0, 240.0));
    // Keys are awaited at most this long, so the source is polled at >= 100 Hz.
    let poll = Duration::from_millis(10);
    let start = Instant::now();
    let mut guard = TerminalGuard::enter()?;
    let mut last_draw: Option<Instant> = None;
    let mut keys: Vec<KeyEvent> = Vec::with_capacity(16);
    let mut buf: Vec<Update> = Vec::with_capacity(64);
    loop {
        if opts.stop.load(Ordering::Relaxed) || state.quit {
            break;
        }
        keys.clear();
        if event::poll(poll)? {
            loop {
                match event::read()? {
                    TermEvent::Key(k) => keys.push(k),
                    TermEvent::Resize(..) => state.dirty = true,
                    _ => {}
                }
                if !event::poll(Duration::ZERO)? {
                    break;
                }
            }
        }
        let now = start.elapsed().as_secs_f64();
        step(&mut state, source, sink, &keys, now, &mut buf);
        let due = last_draw.is_none_or(|t| t.elapsed() >= frame);
        if state.dirty && due {
            guard.terminal.draw(|f| render(f, &state))?;
            state.dirty = false;
            last_draw = Some(Instant::now());
        }
    }
    // Leave the robot holding, not moving, if we were moving it.
    if state.console.moving {
        send(&mut state, sink, &Outgoing::Hold, start.elapsed().as_secs_f64());
    }
    drop(guard);
    Ok(())
}
