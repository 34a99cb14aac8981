//! Keys → [`Action`]s → [`update`] → [`Outgoing`] commands for the caller to send.
//!
//! ## The dead man
//! Most terminals report key presses only, never releases, and a held key only as the
//! terminal's auto-repeat (a first press, a pause of 250–700 ms, then 25–40 presses a
//! second). So the motion keys are themselves the dead man: each press of a motion key
//! holds that axis's intent until a deadline, and an axis whose key stops arriving lapses
//! to zero; when every axis has lapsed the console sends one `Hold`. The deadline is
//! `DEADMAN_TIMEOUT_S` (250 ms) after a repeat, but `FIRST_PRESS_GRACE_S` after the first
//! press of a burst, to bridge the auto-repeat delay (otherwise a held key would stutter
//! to a stop before its first repeat). A single tap therefore moves for at most the grace.
//! Terminals that do report releases (the kitty keyboard protocol, which the app enables
//! when the terminal supports it) stop at once on release (`Action::DeadMan(false)`).
//! Velocity goes out at most every `SEND_PERIOD_S` (20 Hz) while an intent is live, from
//! [`console_tick`], which the loop calls every iteration; losing the UI's loop (a freeze,
//! a crash) stops the commands, and the core's command timeout then stops the robot.

use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyEventKind, KeyModifiers};

use crate::state::{AppState, Mode, Severity};

/// A held axis lapses this long after its last repeat, s.
pub const DEADMAN_TIMEOUT_S: f64 = 0.25;
/// A new press holds its axis this long before the first repeat must arrive, s.
pub const FIRST_PRESS_GRACE_S: f64 = 0.7;
/// Velocity commands go out at most this often while moving, s (20 Hz).
pub const SEND_PERIOD_S: f64 = 0.05;
/// The header while an acquire is on its way; replaced by "control granted" when it is.
pub const CONTROL_REQUESTED: &str = "control requested";
/// Speed scale bounds, default and step (fractions of full scale).
pub const SPEED_MIN: f64 = 0.1;
pub const SPEED_MAX: f64 = 1.0;
pub const SPEED_DEFAULT: f64 = 0.3;
pub const SPEED_STEP: f64 = 0.1;
/// Full-scale plate speed per axis at scale 1, m/s (the model's shaping limit `v_max`).
pub const FULL_LINEAR: f64 = 0.5;
/// Full-scale sphere rate per axis at scale 1, rad/s (the shaping limit `w_max`).
pub const FULL_SPHERE: f64 = 3.0;
/// Player rate bounds.
pub const PLAYER_RATE_MIN: f64 = 1.0 / 16.0;
pub const PLAYER_RATE_MAX: f64 = 16.0;
/// Seek step of the left/right keys, s.
pub const SEEK_STEP_S: f64 = 5.0;

/// An axis of F0.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Axis {
    X,
    Y,
    Z,
}

impl Axis {
    pub fn index(self) -> usize {
        self as usize
    }
}

/// What a key (or a caller) asks for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Action {
    Quit,
    ToggleHelp,
    Estop,
    Reset,
    AcquireControl,
    ReleaseControl,
    /// An external dead man: `true` refreshes the live intents, `false` drops them.
    DeadMan(bool),
    /// Plate translation along `axis`, `dir` = ±1.
    Move {
        axis: Axis,
        dir: i8,
    },
    /// Sphere rotation about `axis`, `dir` = ±1.
    Sphere {
        axis: Axis,
        dir: i8,
    },
    SpeedUp,
    SpeedDown,
    StopMotion,
    PlayerTogglePause,
    /// Multiply the playback rate by this factor.
    PlayerRate(f64),
    /// Seek by this many seconds (negative: back).
    PlayerSeek(f64),
}

/// What the player is asked to do.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PlayerControl {
    TogglePause,
    /// Play at this rate (1 = real time), already clamped.
    SetRate(f64),
    /// Seek relative to the current position, s.
    Seek(f64),
}

/// A command for the caller to send (through a [`crate::source::CommandSink`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Outgoing {
    /// Plate linear velocity (m/s) and sphere angular velocity (rad/s), F0.
    Velocity {
        linear: [f64; 3],
        sphere: [f64; 3],
    },
    Hold,
    Estop,
    Reset,
    Acquire,
    Release,
    Player(PlayerControl),
}

/// The motion key of `code`, if it is one: (sphere?, axis, dir).
fn motion(code: KeyCode) -> Option<(bool, Axis, i8)> {
    Some(match code {
        KeyCode::Char('d') => (false, Axis::X, 1),
        KeyCode::Char('a') => (false, Axis::X, -1),
        KeyCode::Char('w') => (false, Axis::Y, 1),
        KeyCode::Char('s') => (false, Axis::Y, -1),
        KeyCode::PageUp => (false, Axis::Z, 1),
        KeyCode::PageDown => (false, Axis::Z, -1),
        KeyCode::Char('i') => (true, Axis::X, 1),
        KeyCode::Char('k') => (true, Axis::X, -1),
        KeyCode::Char('l') => (true, Axis::Y, 1),
        KeyCode::Char('j') => (true, Axis::Y, -1),
        KeyCode::Char('u') => (true, Axis::Z, 1),
        KeyCode::Char('o') => (true, Axis::Z, -1),
        _ => return None,
    })
}

/// The action of a key in the current state (mode, help shown, control held).
pub fn action_for_key(key: KeyEvent, state: &AppState) -> Option<Action> {
    let motion_key = motion(key.code);
    match key.kind {
        KeyEventKind::Release => return motion_key.map(|_| Action::DeadMan(false)),
        KeyEventKind::Repeat if motion_key.is_none() => return None,
        _ => {}
    }
    if key.modifiers.contains(KeyModifiers::CONTROL) && key.code == KeyCode::Char('c') {
        return Some(Action::Quit);
    }
    if state.mode == Mode::Player {
        match key.code {
            KeyCode::Char(' ') => return Some(Action::PlayerTogglePause),
            KeyCode::Left => return Some(Action::PlayerSeek(-SEEK_STEP_S)),
            KeyCode::Right => return Some(Action::PlayerSeek(SEEK_STEP_S)),
            KeyCode::Up => return Some(Action::PlayerRate(2.0)),
            KeyCode::Down => return Some(Action::PlayerRate(0.5)),
            _ => {}
        }
    }
    if let Some((sphere, axis, dir)) = motion_key {
        return Some(if sphere {
            Action::Sphere { axis, dir }
        } else {
            Action::Move { axis, dir }
        });
    }
    Some(match key.code {
        KeyCode::Char('q') => Action::Quit,
        KeyCode::Char('?') | KeyCode::F(1) => Action::ToggleHelp,
        KeyCode::Esc if state.show_help => Action::ToggleHelp,
        KeyCode::Esc | KeyCode::Char('x') => Action::StopMotion,
        KeyCode::Char(' ') => Action::Estop,
        KeyCode::Char('r') => Action::Reset,
        KeyCode::Char('c') if state.control.we_hold => Action::ReleaseControl,
        KeyCode::Char('c') => Action::AcquireControl,
        KeyCode::Char('+') | KeyCode::Char('=') => Action::SpeedUp,
        KeyCode::Char('-') | KeyCode::Char('_') => Action::SpeedDown,
        _ => return None,
    })
}

/// Applies `action` at `now`; the command to send, if any.
///
/// Refused locally (with a status message, nothing sent): motion, reset and control keys
/// outside console mode, motion and reset while another source holds control, player keys
/// outside player mode. An e-stop is never refused.
pub fn update(state: &mut AppState, action: Action, now: f64) -> Option<Outgoing> {
    state.dirty = true;
    state.now = state.now.max(now);
    match action {
        Action::Quit => {
            state.quit = true;
            None
        }
        Action::ToggleHelp => {
            state.show_help = !state.show_help;
            None
        }
        Action::Estop => {
            state.console.clear();
            state.console.moving = false;
            state.set_status("E-STOP sent", Severity::Alarm, now);
            Some(Outgoing::Estop)
        }
        Action::Reset => {
            console_allowed(state, "reset", now)?;
            state.set_status("reset requested", Severity::Info, now);
            Some(Outgoing::Reset)
        }
        Action::AcquireControl => {
            console_only(state, "control", now)?;
            state.set_status(CONTROL_REQUESTED, Severity::Info, now);
            Some(Outgoing::Acquire)
        }
        Action::ReleaseControl => {
            console_only(state, "control", now)?;
            state.console.clear();
            state.console.moving = false;
            state.set_status("control released", Severity::Info, now);
            Some(Outgoing::Release)
        }
        Action::Move { axis, dir } => intend(state, false, axis, dir, now),
        Action::Sphere { axis, dir } => intend(state, true, axis, dir, now),
        Action::DeadMan(true) => {
            let c = &mut state.console;
            for a in c.linear.iter_mut().chain(c.sphere.iter_mut()) {
                if a.dir != 0 {
                    a.deadline = a.deadline.max(now + DEADMAN_TIMEOUT_S);
                }
            }
            None
        }
        Action::DeadMan(false) | Action::StopMotion => {
            state.console.clear();
            if state.mode != Mode::Console || state.control.other_holds() {
                return None;
            }
            hold(state, now)
        }
        Action::SpeedUp | Action::SpeedDown => {
            let step = if action == Action::SpeedUp { 1.0 } else { -1.0 };
            let steps = (state.console.speed_scale / SPEED_STEP).round() + step;
            state.console.speed_scale = (steps * SPEED_STEP).clamp(SPEED_MIN, SPEED_MAX);
            state.set_status(speed_text(state.console.speed_scale), Severity::Info, now);
            None
        }
        Action::PlayerTogglePause | Action::PlayerRate(_) | Action::PlayerSeek(_) => {
            if state.mode != Mode::Player {
                state.set_status("player keys work in player mode", Severity::Warn, now);
                return None;
            }
            let p = &mut state.player;
            Some(Outgoing::Player(match action {
                Action::PlayerTogglePause => {
                    p.paused = !p.paused;
                    PlayerControl::TogglePause
                }
                Action::PlayerRate(f) => {
                    p.rate = (p.rate * f).clamp(PLAYER_RATE_MIN, PLAYER_RATE_MAX);
                    PlayerControl::SetRate(p.rate)
                }
                Action::PlayerSeek(s) => PlayerControl::Seek(s),
                _ => unreachable!("matched above"),
            }))
        }
    }
}

/// Called every loop iteration: lapses expired intents, and hands out the velocity (at
/// most every `SEND_PERIOD_S`) while any is live, or one `Hold` once they all lapsed.
pub fn console_tick(state: &mut AppState, now: f64) -> Option<Outgoing> {
    let c = &mut state.console;
    let mut lapsed = false;
    for a in c.linear.iter_mut().chain(c.sphere.iter_mut()) {
        if a.dir != 0 && now >= a.deadline {
            *a = Default::default();
            lapsed = true;
        }
    }
    if lapsed {
        state.dirty = true;
    }
    if state.mode != Mode::Console || state.control.other_holds() {
        state.console.clear();
        return None;
    }
    if state.console.deadman_held() {
        let due = state
            .console
            .last_sent
            .is_none_or(|t| now - t >= SEND_PERIOD_S || now < t);
        due.then(|| velocity(state, now))
    } else if state.console.moving {
        hold(state, now)
    } else {
        None
    }
}

/// The speed scale for people: the share of full scale and what that is per axis.
pub fn speed_text(scale: f64) -> String {
    format!(
        "speed {:.0} % ({:.2} m/s, {:.1} rad/s per axis)",
        scale * 100.0,
        scale * FULL_LINEAR,
        scale * FULL_SPHERE
    )
}

/// The velocity the current intent commands, at the current speed scale.
pub fn intent_velocity(state: &AppState) -> ([f64; 3], [f64; 3]) {
    let (l, s) = state.console.intent();
    let k = state.console.speed_scale;
    (l.map(|d| d * k * FULL_LINEAR), s.map(|d| d * k * FULL_SPHERE))
}

fn velocity(state: &mut AppState, now: f64) -> Outgoing {
    let (linear, sphere) = intent_velocity(state);
    state.console.last_sent = Some(now);
    state.console.moving = true;
    Outgoing::Velocity { linear, sphere }
}

fn hold(state: &mut AppState, now: f64) -> Option<Outgoing> {
    state.console.moving = false;
    state.console.last_sent = Some(now);
    state.dirty = true;
    Some(Outgoing::Hold)
}

fn console_only(state: &mut AppState, what: &str, now: f64) -> Option<()> {
    if state.mode == Mode::Console {
        return Some(());
    }
    let text = format!(
        "{what} needs console mode ({} mode is display only)",
        state.mode.as_str()
    );
    state.set_status(text, Severity::Warn, now);
    None
}

fn console_allowed(state: &mut AppState, what: &str, now: f64) -> Option<()> {
    console_only(state, what, now)?;
    if let Some(h) = state
        .control
        .holder
        .clone()
        .filter(|_| state.control.other_holds())
    {
        state.set_status(format!("{what} refused: {h} holds control"), Severity::Warn, now);
        return None;
    }
    Some(())
}

fn intend(state: &mut AppState, sphere: bool, axis: Axis, dir: i8, now: f64) -> Option<Outgoing> {
    if console_allowed(state, "motion", now).is_none() {
        state.console.clear();
        return None;
    }
    let dir = dir.signum();
    let c = &mut state.console;
    let slot = if sphere {
        &mut c.sphere[axis.index()]
    } else {
        &mut c.linear[axis.index()]
    };
    let fresh = slot.dir != dir;
    slot.dir = dir;
    slot.deadline = now
        + if fresh {
            FIRST_PRESS_GRACE_S
        } else {
            DEADMAN_TIMEOUT_S
        };
    // A new direction goes out at once (within the rate limit); repeats only refresh the
    // deadline and `console_tick` keeps sending.
    let due = c.last_sent.is_none_or(|t| now - t >= SEND_PERIOD_S || now < t);
    (fresh && due).then(|| velocity(state, now))
}
