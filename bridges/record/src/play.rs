//! `cdpr play`: recorded telemetry and events back out, onto iceoryx2 or Zenoh.
//!
//! Only telemetry and events are published (never setpoints, feedback or commands: a
//! recording must not move a robot). Every telemetry sample gets `Telemetry::PLAYBACK`
//! set, so a TUI or bridge can tell it from a live core; events have no flag field and go
//! out as recorded. Timing follows the recorder's log times (its wall clock at receipt),
//! divided by `rate`; `rate == 0` publishes as fast as possible (subscribers with 4-sample
//! buffers then see only the newest few). Payload timestamps and sequences are left as
//! recorded; with `looped`, each pass starts the sequences again (a subscriber sees a
//! restart).
//!
//! Where samples go is a [`PlaySink`]: [`IceoryxSink`] (the services of `cdpr core`) or
//! `crate::zplay::ZenohSink` (the keys of `cdpr bridge`). Samples come from the file
//! through a [`Cursor`] over [`crate::reader::Recording`]: streamed chunk by chunk, a seek
//! re-opens the stream at the new log time, so memory does not grow with the file.
//!
//! ## Control
//! [`play_controlled`] also takes an optional `Receiver<Control>`, polled (never blocking)
//! before every sample and every wait slice: pause/resume, rate changes (the timing is
//! rescaled from the current position), relative and absolute seeks (clamped to the
//! recording) and status requests; a [`Control`] with a reply channel gets the
//! [`PlayerState`] after it was applied. A disconnected channel, or [`PlayerCommand::Stop`],
//! ends the play. Paused, the sample exactly at the position is still published (once:
//! the frame a paused UI shows after a seek), nothing after it; paused at the end, the
//! player waits instead of ending. The position arithmetic is [`PlayClock`], pure and tested without
//! iceoryx2; the TUI's keys and the Zenoh queryable (`crate::zplay`) both drive it here.

use std::sync::mpsc::{Receiver, Sender, TryRecvError};
use std::time::{Duration, Instant};

use cdpr_msgs::{Event, Stream, Telemetry};
use cdpr_rt::ipc::{wait, IpcNode};

use crate::ports::{PlayerPorts, Sample};
use crate::reader::{Messages, Recording};
use crate::topics::decode;
use crate::RecordError;

/// How to play.
#[derive(Debug, Clone)]
pub struct PlayOptions {
    /// Speed factor; 0: as fast as possible.
    pub rate: f64,
    pub looped: bool,
    /// Skip the first seconds of the recording.
    pub start_offset_s: f64,
    /// Streams to publish (telemetry and/or event).
    pub streams: Vec<Stream>,
    /// Start paused (only with a control channel; ignored without one).
    pub start_paused: bool,
}

/// A request to a running player (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PlayerCommand {
    TogglePause,
    /// Pause (no change if paused).
    Pause,
    /// Resume (no change if playing).
    Resume,
    /// Play at this rate (1 = real time, 0 = as fast as possible); negative or non-finite
    /// rates are ignored.
    SetRate(f64),
    /// Move the position by this many seconds (negative: back), clamped to the recording.
    Seek(f64),
    /// Move the position to this many seconds after the first sample, clamped.
    SeekTo(f64),
    /// Change nothing (a status request).
    Status,
    /// End the play.
    Stop,
}

/// What the player is doing, the reply to a [`Control`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlayerState {
    pub position_s: f64,
    pub duration_s: f64,
    pub rate: f64,
    pub paused: bool,
    pub looped: bool,
    pub passes: u64,
    pub telemetry: u64,
    pub events: u64,
}

/// A command and, optionally, where to send the state once it is applied.
#[derive(Debug, Clone)]
pub struct Control {
    pub command: PlayerCommand,
    pub reply: Option<Sender<PlayerState>>,
}

impl From<PlayerCommand> for Control {
    fn from(command: PlayerCommand) -> Self {
        Self { command, reply: None }
    }
}

/// Where played samples go.
pub trait PlaySink {
    fn publish_telemetry(&mut self, t: &Telemetry) -> Result<(), RecordError>;
    fn publish_event(&mut self, e: &Event) -> Result<(), RecordError>;
    /// Waits up to `d`; `false` when the process is asked to stop (SIGINT/SIGTERM).
    fn wait(&mut self, d: Duration) -> bool;
}

/// The iceoryx2 services of `cdpr core` (its own node).
pub struct IceoryxSink<'a> {
    pub node: &'a IpcNode,
    pub ports: &'a PlayerPorts,
}

impl PlaySink for IceoryxSink<'_> {
    fn publish_telemetry(&mut self, t: &Telemetry) -> Result<(), RecordError> {
        Ok(self.ports.publish_telemetry(t)?)
    }

    fn publish_event(&mut self, e: &Event) -> Result<(), RecordError> {
        Ok(self.ports.publish_event(e)?)
    }

    fn wait(&mut self, d: Duration) -> bool {
        wait(self.node, d)
    }
}

/// The playback position, in ns since the recording's first sample, as a function of the
/// wall time `now` (any monotonic origin, the same for every call).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlayClock {
    /// The position at `anchor`, ns.
    pos_ns: f64,
    anchor: Duration,
    rate: f64,
    paused: bool,
    /// The recording's length (last minus first log time), ns.
    span_ns: f64,
}

impl PlayClock {
    pub fn new(pos_ns: f64, rate: f64, paused: bool, span_ns: f64, now: Duration) -> Self {
        Self {
            pos_ns: pos_ns.clamp(0.0, span_ns.max(0.0)),
            anchor: now,
            rate,
            paused,
            span_ns: span_ns.max(0.0),
        }
    }

    pub fn rate(&self) -> f64 {
        self.rate
    }

    pub fn paused(&self) -> bool {
        self.paused
    }

    /// The position at `now`, ns (not clamped to the span: the loop ends a pass there).
    /// At rate 0 (as fast as possible) it moves only by [`Self::set_position`].
    pub fn position(&self, now: Duration) -> f64 {
        if self.paused || self.rate <= 0.0 {
            self.pos_ns
        } else {
            self.pos_ns + now.saturating_sub(self.anchor).as_secs_f64() * 1e9 * self.rate
        }
    }

    /// Re-anchors at `now` on `pos_ns`.
    pub fn set_position(&mut self, pos_ns: f64, now: Duration) {
        self.pos_ns = pos_ns;
        self.anchor = now;
    }

    pub fn toggle_pause(&mut self, now: Duration) {
        self.set_position(self.position(now), now);
        self.paused = !self.paused;
    }

    pub fn set_rate(&mut self, rate: f64, now: Duration) {
        if rate.is_finite() && rate >= 0.0 {
            self.set_position(self.position(now), now);
            self.rate = rate;
        }
    }

    /// The recording's length, ns.
    pub fn span_ns(&self) -> f64 {
        self.span_ns
    }

    /// Moves to `pos_s` after the first sample, clamped to `[0, span]`; returns the new
    /// position, ns.
    pub fn seek_to(&mut self, pos_s: f64, now: Duration) -> f64 {
        let p = if pos_s.is_finite() {
            (pos_s * 1e9).clamp(0.0, self.span_ns)
        } else {
            self.position(now)
        };
        self.set_position(p, now);
        p
    }

    /// Moves by `delta_s`, clamped to `[0, span]`; returns the new position, ns.
    pub fn seek(&mut self, delta_s: f64, now: Duration) -> f64 {
        let p = if delta_s.is_finite() {
            (self.position(now) + delta_s * 1e9).clamp(0.0, self.span_ns)
        } else {
            self.position(now)
        };
        self.set_position(p, now);
        p
    }

    /// How long from `now` until the position reaches `target_ns`: zero if it has, `None`
    /// while paused (never). At rate 0 everything is due at once.
    pub fn until(&self, target_ns: f64, now: Duration) -> Option<Duration> {
        let p = self.position(now);
        if p >= target_ns || (self.rate <= 0.0 && !self.paused) {
            return Some(Duration::ZERO);
        }
        if self.paused {
            return None;
        }
        Some(Duration::from_secs_f64((target_ns - p) * 1e-9 / self.rate))
    }

    /// Applies `c` (`Stop` and `Status` change nothing); returns the new position when it
    /// was a seek.
    pub fn apply(&mut self, c: PlayerCommand, now: Duration) -> Option<f64> {
        match c {
            PlayerCommand::TogglePause => self.toggle_pause(now),
            PlayerCommand::Pause if !self.paused => self.toggle_pause(now),
            PlayerCommand::Resume if self.paused => self.toggle_pause(now),
            PlayerCommand::SetRate(r) => self.set_rate(r, now),
            PlayerCommand::Seek(d) => return Some(self.seek(d, now)),
            PlayerCommand::SeekTo(p) => return Some(self.seek_to(p, now)),
            PlayerCommand::Pause | PlayerCommand::Resume | PlayerCommand::Status | PlayerCommand::Stop => {}
        }
        None
    }
}

/// The index of the first of `items` at or after `pos_ns` past the first sample.
pub fn index_at(items: &[(u64, Sample)], pos_ns: f64) -> usize {
    let Some(&(first, _)) = items.first() else {
        return 0;
    };
    items.partition_point(|(t, _)| (t.saturating_sub(first) as f64) < pos_ns)
}

/// What was published.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PlayStats {
    pub telemetry: u64,
    pub events: u64,
    pub passes: u64,
    pub interrupted: bool,
    pub undecodable: u64,
}

/// The playable samples of a recording from a position on, streamed (see the module docs).
pub struct Cursor<'r> {
    rec: &'r Recording,
    topics: Vec<String>,
    /// Log time of the first playable sample, and the span to the last message, ns.
    first: u64,
    span: u64,
    it: Option<Messages>,
    next: Option<(u64, Sample)>,
    pub undecodable: u64,
}

impl<'r> Cursor<'r> {
    /// The telemetry and events of `streams` in `rec`, at the start.
    pub fn new(rec: &'r Recording, streams: &[Stream]) -> Result<Self, RecordError> {
        let playable: Vec<Stream> = streams
            .iter()
            .copied()
            .filter(|s| matches!(s, Stream::Telemetry | Stream::Event))
            .collect();
        let topics = rec.topics_of(&playable);
        let mut c = Self {
            rec,
            topics,
            first: 0,
            span: 0,
            it: None,
            next: None,
            undecodable: 0,
        };
        if c.topics.is_empty() {
            return Ok(c);
        }
        c.it = Some(rec.messages(None, &c.topics)?);
        if let Some((first, _)) = c.peek()? {
            c.first = *first;
            let last = rec.time_range().map_or(c.first, |(_, l)| l);
            c.span = last.saturating_sub(c.first);
        }
        Ok(c)
    }

    /// Last minus first playable log time, ns (0 for nothing to play).
    pub fn span_ns(&self) -> u64 {
        self.span
    }

    /// Log time of the first playable sample.
    pub fn first_ns(&self) -> u64 {
        self.first
    }

    /// Re-opens the stream at `pos_ns` after the first sample.
    pub fn seek(&mut self, pos_ns: f64) -> Result<(), RecordError> {
        if self.topics.is_empty() {
            return Ok(());
        }
        let at = self.first.saturating_add(pos_ns.max(0.0) as u64);
        self.it = Some(self.rec.messages(Some(at), &self.topics)?);
        self.next = None;
        Ok(())
    }

    /// The next sample (log time, payload), without consuming it.
    pub fn peek(&mut self) -> Result<Option<&(u64, Sample)>, RecordError> {
        while self.next.is_none() {
            let Some(it) = self.it.as_mut() else {
                return Ok(None);
            };
            let Some(m) = it.next() else {
                self.it = None;
                return Ok(None);
            };
            let m = m?;
            let Some(s) = m.stream else { continue };
            match decode(s, &m.data) {
                Ok(x) => self.next = Some((m.log_time, x)),
                Err(_) => self.undecodable += 1,
            }
        }
        Ok(self.next.as_ref())
    }

    /// Consumes the peeked sample.
    pub fn advance(&mut self) {
        self.next = None;
    }
}

/// Plays `rec` into `sink` until done (or forever with `looped`) or SIGINT/SIGTERM.
pub fn play(rec: &Recording, sink: &mut dyn PlaySink, opts: &PlayOptions) -> Result<PlayStats, RecordError> {
    play_controlled(rec, sink, opts, None)
}

fn state(clock: &PlayClock, now: Duration, opts: &PlayOptions, st: &PlayStats) -> PlayerState {
    PlayerState {
        position_s: clock.position(now).clamp(0.0, clock.span_ns()) * 1e-9,
        duration_s: clock.span_ns() * 1e-9,
        rate: clock.rate(),
        paused: clock.paused(),
        looped: opts.looped,
        passes: st.passes,
        telemetry: st.telemetry,
        events: st.events,
    }
}

/// [`play`], steered by `control` when given (see the module docs): it is polled before
/// each sample and between wait slices of at most 20 ms (100 ms without a channel).
pub fn play_controlled(
    rec: &Recording,
    sink: &mut dyn PlaySink,
    opts: &PlayOptions,
    control: Option<&Receiver<Control>>,
) -> Result<PlayStats, RecordError> {
    let mut st = PlayStats::default();
    let mut cur = Cursor::new(rec, &opts.streams)?;
    if cur.peek()?.is_none() {
        st.undecodable = cur.undecodable;
        return Ok(st);
    }
    let first = cur.first_ns();
    let slice = if control.is_some() {
        Duration::from_millis(20)
    } else {
        Duration::from_millis(100)
    };
    let offset_ns = opts.start_offset_s.max(0.0) * 1e9;
    if offset_ns > 0.0 {
        cur.seek(offset_ns)?;
    }
    let t0 = Instant::now();
    let paused = opts.start_paused && control.is_some();
    let mut clock = PlayClock::new(offset_ns, opts.rate, paused, cur.span_ns() as f64, t0.elapsed());
    let mut since_wait = 0u32;
    st.passes = 1;
    let done = |mut st: PlayStats, cur: &Cursor, interrupted: bool| {
        st.interrupted = interrupted;
        st.undecodable = cur.undecodable;
        Ok(st)
    };
    loop {
        if let Some(rx) = control {
            loop {
                match rx.try_recv() {
                    Err(TryRecvError::Disconnected) => return done(st, &cur, true),
                    Ok(Control {
                        command: PlayerCommand::Stop,
                        reply,
                    }) => {
                        if let Some(r) = reply {
                            let _ = r.send(state(&clock, t0.elapsed(), opts, &st));
                        }
                        return done(st, &cur, true);
                    }
                    Ok(c) => {
                        if let Some(p) = clock.apply(c.command, t0.elapsed()) {
                            cur.seek(p)?;
                        }
                        if let Some(r) = c.reply {
                            let _ = r.send(state(&clock, t0.elapsed(), opts, &st));
                        }
                    }
                    Err(TryRecvError::Empty) => break,
                }
            }
        }
        let Some(&(log, ref s)) = cur.peek()? else {
            if clock.paused() {
                // Paused at the end (a seek there): wait for a resume or a seek back.
                if !sink.wait(slice) {
                    return done(st, &cur, true);
                }
                continue;
            }
            if !opts.looped {
                return done(st, &cur, false);
            }
            if !sink.wait(Duration::ZERO) {
                return done(st, &cur, true);
            }
            st.passes += 1;
            cur.seek(offset_ns)?;
            clock.set_position(offset_ns, t0.elapsed());
            continue;
        };
        let s = *s;
        match clock.until(log.saturating_sub(first) as f64, t0.elapsed()) {
            Some(d) if d.is_zero() => {}
            d => {
                since_wait = 0;
                if !sink.wait(d.unwrap_or(slice).min(slice)) {
                    return done(st, &cur, true);
                }
                continue;
            }
        }
        if clock.rate() <= 0.0 {
            // As fast as possible: the position follows the samples.
            clock.set_position(log.saturating_sub(first) as f64, t0.elapsed());
            since_wait += 1;
            if since_wait >= 256 {
                since_wait = 0;
                if !sink.wait(Duration::ZERO) {
                    return done(st, &cur, true);
                }
            }
        }
        match s {
            Sample::Telemetry(t) => {
                let mut t: Telemetry = t;
                t.set(Telemetry::PLAYBACK, true);
                sink.publish_telemetry(&t)?;
                st.telemetry += 1;
            }
            Sample::Event(e) => {
                sink.publish_event(&e)?;
                st.events += 1;
            }
            _ => {}
        }
        cur.advance();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ms(x: u64) -> Duration {
        Duration::from_millis(x)
    }

    const S: f64 = 1e9;

    #[test]
    fn the_clock_follows_the_wall_at_its_rate() {
        let c = PlayClock::new(0.0, 2.0, false, 10.0 * S, ms(0));
        assert_eq!(c.position(ms(500)), 1.0 * S);
        assert_eq!(c.until(3.0 * S, ms(500)), Some(ms(1000)));
        assert_eq!(c.until(0.5 * S, ms(500)), Some(Duration::ZERO));
    }

    #[test]
    fn pause_stops_progress_and_resume_continues_from_there() {
        let mut c = PlayClock::new(1.0 * S, 1.0, false, 10.0 * S, ms(0));
        c.apply(PlayerCommand::TogglePause, ms(1000));
        assert!(c.paused());
        assert_eq!(c.position(ms(5000)), 2.0 * S);
        assert_eq!(c.until(3.0 * S, ms(5000)), None);
        c.apply(PlayerCommand::TogglePause, ms(5000));
        assert_eq!(c.position(ms(5500)), 2.5 * S);
    }

    #[test]
    fn a_rate_change_rescales_from_the_current_position() {
        let mut c = PlayClock::new(0.0, 1.0, false, 10.0 * S, ms(0));
        c.apply(PlayerCommand::SetRate(4.0), ms(1000));
        assert_eq!(c.position(ms(1000)), 1.0 * S);
        assert_eq!(c.position(ms(1500)), 3.0 * S);
        assert_eq!(c.until(5.0 * S, ms(1500)), Some(ms(500)));
        // Nonsense rates are ignored; rate 0 makes everything due.
        c.set_rate(-1.0, ms(1500));
        c.set_rate(f64::NAN, ms(1500));
        assert_eq!(c.rate(), 4.0);
        c.set_rate(0.0, ms(1500));
        assert_eq!(c.until(9.0 * S, ms(1500)), Some(Duration::ZERO));
        // Paused at rate 0 still waits.
        c.toggle_pause(ms(1500));
        assert_eq!(c.until(9.0 * S, ms(1500)), None);
    }

    #[test]
    fn seeking_moves_the_position_clamped_to_the_recording() {
        let mut c = PlayClock::new(2.0 * S, 1.0, true, 10.0 * S, ms(0));
        assert_eq!(c.apply(PlayerCommand::Seek(5.0), ms(100)), Some(7.0 * S));
        assert_eq!(c.apply(PlayerCommand::Seek(5.0), ms(100)), Some(10.0 * S));
        assert_eq!(c.apply(PlayerCommand::Seek(-30.0), ms(100)), Some(0.0));
        assert_eq!(c.apply(PlayerCommand::Seek(f64::NAN), ms(100)), Some(0.0));
        assert!(c.paused(), "a seek keeps the pause");
        assert_eq!(c.apply(PlayerCommand::SeekTo(4.5), ms(100)), Some(4.5 * S));
        assert_eq!(c.apply(PlayerCommand::SeekTo(99.0), ms(100)), Some(10.0 * S));
        assert_eq!(c.apply(PlayerCommand::SeekTo(f64::NAN), ms(100)), Some(10.0 * S));
    }

    #[test]
    fn pause_and_resume_are_idempotent_and_status_changes_nothing() {
        let mut c = PlayClock::new(0.0, 1.0, false, 10.0 * S, ms(0));
        c.apply(PlayerCommand::Pause, ms(1000));
        c.apply(PlayerCommand::Pause, ms(2000));
        assert!(c.paused());
        assert_eq!(c.position(ms(3000)), 1.0 * S);
        let before = c;
        assert_eq!(c.apply(PlayerCommand::Status, ms(3000)), None);
        assert_eq!(c, before);
        c.apply(PlayerCommand::Resume, ms(3000));
        c.apply(PlayerCommand::Resume, ms(3500));
        assert!(!c.paused());
        assert_eq!(c.position(ms(4000)), 2.0 * S);
    }

    #[test]
    fn the_index_follows_the_position() {
        let e = cdpr_msgs::Event::default();
        let items: Vec<(u64, Sample)> = (0..10)
            .map(|k| (1_000 + k * 1_000_000_000, Sample::Event(e)))
            .collect();
        assert_eq!(index_at(&items, 0.0), 0);
        assert_eq!(index_at(&items, 3.0 * S), 3);
        assert_eq!(index_at(&items, 3.5 * S), 4);
        assert_eq!(index_at(&items, 100.0 * S), 10);
        assert_eq!(index_at(&[], 1.0), 0);
        let mut c = PlayClock::new(0.0, 1.0, false, 9.0 * S, ms(0));
        let p = c.seek(5.0, ms(250));
        assert_eq!(index_at(&items, p), 6);
    }
}
