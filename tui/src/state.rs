//! [`AppState`]: everything the panels draw, and the update functions that change it.
//!
//! The state is changed only by the `on_*` functions here and by [`crate::action::update`];
//! rendering reads it and never writes, so a frame is a pure function of the state and the
//! tests can build a state by hand and check the screen without a terminal. Time is passed
//! in (`now`, seconds of the caller's monotonic clock) rather than read, for the same reason.

use std::collections::VecDeque;

use cdpr_model::geometry::kinematics::Pose;
use cdpr_model::tension::{Mode as TensionMode, TensionSolver};
use cdpr_model::{Robot, Vector3};
use cdpr_msgs::{Event, Telemetry, Truth};

pub use crate::eventlog::{EventLine, EventOrigin};

/// How old (s) a truth sample may be and still be shown beside live telemetry.
pub const TRUTH_FRESH_S: f64 = 0.5;

use crate::history::{RateHistory, RateSample};
use crate::robot_view::{RobotView, WorkspaceSlice};

/// Without telemetry for this long the connection is `Stale`, s.
pub const STALE_AFTER_S: f64 = 0.5;
/// Without telemetry for this long the connection is `Lost`, s.
pub const LOST_AFTER_S: f64 = 3.0;
/// Events kept for the events panel.
pub const MAX_EVENTS: usize = 50;
/// How long a status message stays in the header, s.
pub const STATUS_S: f64 = 4.0;

/// What the UI is for: watching, operating, or replaying a recording.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Mode {
    /// Display only; no commands are sent (except that an e-stop is always attempted).
    #[default]
    Monitor,
    /// Operator console: motion keys, control, e-stop, reset.
    Console,
    /// Recording player: pause, seek and rate keys drive the player.
    Player,
}

impl Mode {
    pub fn as_str(self) -> &'static str {
        match self {
            Mode::Monitor => "monitor",
            Mode::Console => "console",
            Mode::Player => "player",
        }
    }
}

/// How fresh the telemetry is.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Connection {
    /// Nothing received yet.
    #[default]
    Waiting,
    /// Telemetry within the last `STALE_AFTER_S`.
    Live,
    /// The last telemetry is `age_s` old (between `STALE_AFTER_S` and `LOST_AFTER_S`).
    Stale { age_s: f64 },
    /// No telemetry for `LOST_AFTER_S`, or the source reported its link down.
    Lost,
}

/// Who is in control, as the arbitration (or the core's telemetry) reports it.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct ControlInfo {
    /// The source id in control, if any.
    pub holder: Option<String>,
    /// This UI's own source id, if it has one (a monitor has none).
    pub me: Option<String>,
}

/// Control as the panels show it.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Control {
    pub holder: Option<String>,
    pub me: Option<String>,
    /// `holder == me` (and both set).
    pub we_hold: bool,
}

impl Control {
    /// Someone other than us holds control: motion and reset are refused locally.
    pub fn other_holds(&self) -> bool {
        self.holder.is_some() && !self.we_hold
    }
}

/// How bad an event or a status message is (its colour).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Severity {
    Info,
    Warn,
    Alarm,
}

/// A transient message in the header (a refused key, an e-stop sent, a send error).
#[derive(Debug, Clone, PartialEq)]
pub struct StatusLine {
    pub text: String,
    pub severity: Severity,
    /// Shown until this time.
    pub until: f64,
}

/// One axis of motion intent: a direction held until a deadline (see `crate::action`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AxisIntent {
    /// -1, 0 or +1.
    pub dir: i8,
    /// The intent lapses at this time unless its key arrives again.
    pub deadline: f64,
}

/// The operator console's state.
#[derive(Debug, Clone, PartialEq)]
pub struct ConsoleState {
    /// Fraction of the full-scale speeds that a motion key commands, in
    /// `[SPEED_MIN, SPEED_MAX]` (see `crate::action`).
    pub speed_scale: f64,
    /// Plate translation intent about x, y, z.
    pub linear: [AxisIntent; 3],
    /// Sphere rate intent about x, y, z.
    pub sphere: [AxisIntent; 3],
    /// When the last velocity or hold was handed out to send.
    pub last_sent: Option<f64>,
    /// Whether a non-zero velocity went out since the last hold (a hold is then owed when
    /// the intent lapses).
    pub moving: bool,
}

impl ConsoleState {
    /// Whether any axis has a live intent: the dead man is "held".
    pub fn deadman_held(&self) -> bool {
        self.linear.iter().chain(&self.sphere).any(|a| a.dir != 0)
    }

    /// The intent as unit directions (linear, sphere).
    pub fn intent(&self) -> ([f64; 3], [f64; 3]) {
        (
            self.linear.map(|a| f64::from(a.dir)),
            self.sphere.map(|a| f64::from(a.dir)),
        )
    }

    /// Drops every intent.
    pub fn clear(&mut self) {
        self.linear = [AxisIntent::default(); 3];
        self.sphere = [AxisIntent::default(); 3];
    }
}

impl Default for ConsoleState {
    fn default() -> Self {
        Self {
            speed_scale: crate::action::SPEED_DEFAULT,
            linear: [AxisIntent::default(); 3],
            sphere: [AxisIntent::default(); 3],
            last_sent: None,
            moving: false,
        }
    }
}

/// What the player reports of itself (`cdpr play --tui` asks it a few times a second and
/// hands the reply over as [`crate::Update::Player`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlayerStatus {
    /// Where the play is, s after the recording's first sample.
    pub position_s: f64,
    /// The recording's length, s.
    pub duration_s: f64,
    /// 1 = real time; 0 = as fast as possible.
    pub rate: f64,
    pub paused: bool,
}

/// What this UI believes of the player: what it last asked for (it only ever sends
/// relative requests, plus a rate), corrected by the player's own reports when it sends
/// them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlayerView {
    pub paused: bool,
    /// Playback rate last requested (1 = real time).
    pub rate: f64,
    /// Position in the recording, s, from the player's last report (`None` until one).
    pub position_s: Option<f64>,
    /// The recording's length, s, from the player's last report.
    pub duration_s: Option<f64>,
}

impl Default for PlayerView {
    fn default() -> Self {
        Self {
            paused: false,
            rate: 1.0,
            position_s: None,
            duration_s: None,
        }
    }
}

/// Everything the panels draw (see the module docs).
#[derive(Debug, Clone)]
pub struct AppState {
    /// Header title (the robot and the source, usually).
    pub title: String,
    pub mode: Mode,
    /// What the data source says it is (`DataSource::describe`).
    pub source: String,
    pub telemetry: Option<Telemetry>,
    /// When (`now`) the latest telemetry arrived.
    pub telemetry_at: Option<f64>,
    pub telemetry_count: u64,
    /// The simulated drive's newest ground truth and when (`now`) it arrived.
    pub truth: Option<(Truth, f64)>,
    pub history: RateHistory,
    /// Newest last.
    pub events: VecDeque<EventLine>,
    pub robot: RobotView,
    pub slice: WorkspaceSlice,
    /// The capacity margin of the latest telemetry's commanded pose, N: how far from their
    /// bounds the tensions can be kept there, by the best distribution any equilibrium
    /// allows (`max_t min_i min(t_i - t_min, t_max - t_i)`, plate mode, the test the core's
    /// workspace check uses). Telemetry carries only the margin of the distribution it
    /// commands, the minimum-norm one, which sits on `t_min` whenever a bound is active and
    /// so reads 0.0 N almost everywhere; this says how much tension error or unmodelled
    /// load the pose tolerates. `None` before telemetry, or when no tensions within the
    /// bounds hold the plate there.
    pub capacity_margin: Option<f64>,
    pub connection: Connection,
    pub control: Control,
    pub console: ConsoleState,
    pub player: PlayerView,
    pub show_help: bool,
    pub status: Option<StatusLine>,
    /// The latest `now` seen by an update.
    pub now: f64,
    /// Set by `Action::Quit`.
    pub quit: bool,
    /// Something changed since the last draw (the loop clears it when it draws).
    pub dirty: bool,
    model: Robot,
    link_up: bool,
    /// Control reports come from the source: telemetry's `source_id` no longer sets it.
    control_reported: bool,
}

impl AppState {
    /// A state for `robot` in `mode`, nothing received yet.
    pub fn new(robot: &Robot, mode: Mode) -> Self {
        Self {
            title: format!("cdpr {}", robot.name),
            mode,
            source: String::new(),
            telemetry: None,
            telemetry_at: None,
            telemetry_count: 0,
            truth: None,
            history: RateHistory::default(),
            events: VecDeque::with_capacity(MAX_EVENTS),
            robot: RobotView::new(robot),
            slice: WorkspaceSlice::new(robot),
            capacity_margin: None,
            connection: Connection::Waiting,
            control: Control::default(),
            console: ConsoleState::default(),
            player: PlayerView::default(),
            show_help: false,
            status: None,
            now: 0.0,
            quit: false,
            dirty: true,
            model: robot.clone(),
            link_up: true,
            control_reported: false,
        }
    }

    /// The model robot the state was built from.
    pub fn model(&self) -> &Robot {
        &self.model
    }

    /// The plate position to show: the estimate when valid, else the command.
    pub fn plate_position(&self) -> Option<[f64; 3]> {
        self.telemetry.as_ref().map(|t| {
            if t.has(Telemetry::ESTIMATE_VALID) {
                t.estimated_position
            } else {
                t.commanded_position
            }
        })
    }

    /// A ground-truth sample of the simulated drive.
    pub fn on_truth(&mut self, t: &Truth, now: f64) {
        self.truth = Some((*t, now));
        self.dirty = true;
    }

    /// The truth, if one arrived within [`TRUTH_FRESH_S`] of `now` (a stale one belongs to
    /// a drive that stopped, and must not be shown as today's truth).
    pub fn fresh_truth(&self, now: f64) -> Option<&Truth> {
        self.truth
            .as_ref()
            .filter(|(_, at)| now - at <= TRUTH_FRESH_S)
            .map(|(t, _)| t)
    }

    /// A new telemetry sample: stored, added to the history, the connection is live, and
    /// the workspace slice follows the plate's height.
    pub fn on_telemetry(&mut self, t: &Telemetry, now: f64) {
        self.telemetry = Some(*t);
        self.telemetry_at = Some(now);
        self.telemetry_count += 1;
        self.history.push(RateSample {
            t: t.timestamp_ns as f64 * 1e-9,
            desired: t.sphere_rate_desired,
            measured: t.sphere_rate_measured().copied(),
            truth: self.fresh_truth(now).map(|x| x.sphere_angular_velocity),
        });
        if !self.control_reported {
            let holder = t.source().map(str::to_owned);
            if holder != self.control.holder {
                self.set_holder(holder, self.control.me.clone());
            }
        }
        if let Some(p) = self.plate_position() {
            self.slice.update(&self.model, p[2]);
        }
        self.capacity_margin = capacity_margin_of(&self.model, t);
        self.tick_connection(now);
        self.now = self.now.max(now);
        self.dirty = true;
    }

    /// A core event, kept among the last `MAX_EVENTS` lines (repeats folded, see
    /// [`crate::eventlog`]).
    pub fn on_event(&mut self, e: &Event) {
        crate::eventlog::push(&mut self.events, EventLine::of(e), MAX_EVENTS);
        self.dirty = true;
    }

    /// An announcement of the bridge's own (its numbering, its clock, its sentence).
    pub fn on_announcement(&mut self, e: &Event, message: &str) {
        crate::eventlog::push(&mut self.events, EventLine::announced(e, message), MAX_EVENTS);
        self.dirty = true;
    }

    /// The player's report of itself: it, not what this UI last asked for, is the truth.
    pub fn on_player(&mut self, p: PlayerStatus) {
        self.player.paused = p.paused;
        if p.rate > 0.0 {
            self.player.rate = p.rate;
        }
        self.player.position_s = Some(p.position_s);
        self.player.duration_s = Some(p.duration_s);
        self.dirty = true;
    }

    /// Whether the data shown is a recording played back: in player mode, or when the
    /// telemetry says so (a monitor watching `cdpr play`).
    pub fn is_playback(&self) -> bool {
        self.mode == Mode::Player
            || self
                .telemetry
                .as_ref()
                .is_some_and(|t| t.has(Telemetry::PLAYBACK))
    }

    /// A control report from the source (arbitration). From then on it, not telemetry,
    /// says who holds control. Losing control drops any motion intent.
    pub fn on_control(&mut self, c: ControlInfo) {
        self.control_reported = true;
        let granted = c.me.is_some() && c.holder == c.me;
        let requested = self
            .status
            .as_ref()
            .is_some_and(|s| s.text == crate::action::CONTROL_REQUESTED);
        self.set_holder(c.holder, c.me);
        if requested && granted {
            self.set_status("control granted", Severity::Info, self.now);
        }
        self.dirty = true;
    }

    /// The source reports its link up or down (a Zenoh session, say).
    pub fn on_link(&mut self, up: bool, now: f64) {
        self.link_up = up;
        self.tick_connection(now);
        self.dirty = true;
    }

    /// Time passes: connection staleness and status expiry. Returns whether anything
    /// visible changed.
    pub fn on_tick(&mut self, now: f64) -> bool {
        self.now = self.now.max(now);
        let before = (self.connection, self.status.is_some());
        self.tick_connection(now);
        if self.status.as_ref().is_some_and(|s| now >= s.until) {
            self.status = None;
        }
        // A stale age changes every tick; redraw for it only in tenths of a second.
        let changed = match (before.0, self.connection) {
            (Connection::Stale { age_s: a }, Connection::Stale { age_s: b }) => {
                (a * 10.0).floor() != (b * 10.0).floor()
            }
            (a, b) => a != b,
        } || before.1 != self.status.is_some();
        self.dirty |= changed;
        changed
    }

    /// Shows `text` in the header for `STATUS_S`.
    pub fn set_status(&mut self, text: impl Into<String>, severity: Severity, now: f64) {
        self.status = Some(StatusLine {
            text: text.into(),
            severity,
            until: now + STATUS_S,
        });
        self.dirty = true;
    }

    fn set_holder(&mut self, holder: Option<String>, me: Option<String>) {
        let we_hold = me.is_some() && holder == me;
        let lost = self.control.we_hold && !we_hold;
        self.control = Control { holder, me, we_hold };
        if lost || self.control.other_holds() {
            self.console.clear();
            self.console.moving = false;
        }
    }

    fn tick_connection(&mut self, now: f64) {
        self.connection = if !self.link_up {
            Connection::Lost
        } else {
            match self.telemetry_at {
                None => Connection::Waiting,
                Some(at) => {
                    let age_s = (now - at).max(0.0);
                    if age_s < STALE_AFTER_S {
                        Connection::Live
                    } else if age_s < LOST_AFTER_S {
                        Connection::Stale { age_s }
                    } else {
                        Connection::Lost
                    }
                }
            }
        };
    }
}

/// The capacity margin at the commanded pose of `t` (see [`AppState::capacity_margin`]).
/// A few microseconds (one model evaluation, a small linear programme): done once per
/// telemetry sample, not per frame.
fn capacity_margin_of(robot: &Robot, t: &Telemetry) -> Option<f64> {
    let pose = Pose {
        p: Vector3::from(t.commanded_position),
        r: cdpr_model::geometry::rotation::matrix_of(&t.commanded_orientation),
    };
    let eval = robot.eval(&pose, &Vector3::zeros()).ok()?;
    TensionSolver::new(robot).capacity_margin(robot, &eval, TensionMode::Plate)
}
