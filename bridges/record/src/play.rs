//! `cdpr play`: recorded telemetry and events back onto the iceoryx2 services.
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
//! ## Control
//! [`play_controlled`] also takes an optional `Receiver<PlayerCommand>`, polled (never
//! blocking) before every sample and every wait slice: pause/resume, rate changes (the
//! timing is rescaled from the current position) and relative seeks (clamped to the
//! recording). A disconnected channel, or [`PlayerCommand::Stop`], ends the play. The
//! position arithmetic is [`PlayClock`], pure and tested without iceoryx2.

use std::sync::mpsc::{Receiver, TryRecvError};
use std::time::{Duration, Instant};

use cdpr_msgs::{Stream, Telemetry};
use cdpr_rt::ipc::{wait, IpcNode};

use crate::ports::{PlayerPorts, Sample};
use crate::topics::{cdpr_messages, decode};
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
    /// Play at this rate (1 = real time, 0 = as fast as possible); negative or non-finite
    /// rates are ignored.
    SetRate(f64),
    /// Move the position by this many seconds (negative: back), clamped to the recording.
    Seek(f64),
    /// End the play.
    Stop,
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

    /// Applies `c` (not `Stop`); returns the new position when it was a seek.
    pub fn apply(&mut self, c: PlayerCommand, now: Duration) -> Option<f64> {
        match c {
            PlayerCommand::TogglePause => self.toggle_pause(now),
            PlayerCommand::SetRate(r) => self.set_rate(r, now),
            PlayerCommand::Seek(d) => return Some(self.seek(d, now)),
            PlayerCommand::Stop => {}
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

/// The playable samples of a file (telemetry, events), with their log times, in file order.
pub fn load(buf: &[u8], streams: &[Stream]) -> Result<(Vec<(u64, Sample)>, u64), RecordError> {
    let mut out = Vec::new();
    let mut bad = 0;
    for (s, m) in cdpr_messages(buf)? {
        if !matches!(s, Stream::Telemetry | Stream::Event) || !streams.contains(&s) {
            continue;
        }
        match decode(s, &m.data) {
            Ok(x) => out.push((m.log_time, x)),
            Err(_) => bad += 1,
        }
    }
    Ok((out, bad))
}

/// Plays `items` on `ports` until done (or forever with `looped`) or SIGINT/SIGTERM.
pub fn play(
    node: &IpcNode,
    ports: &PlayerPorts,
    items: &[(u64, Sample)],
    opts: &PlayOptions,
) -> Result<PlayStats, RecordError> {
    play_controlled(node, ports, items, opts, None)
}

/// [`play`], steered by `control` when given (see the module docs): it is polled before
/// each sample and between wait slices of at most 20 ms (100 ms without a channel).
pub fn play_controlled(
    node: &IpcNode,
    ports: &PlayerPorts,
    items: &[(u64, Sample)],
    opts: &PlayOptions,
    control: Option<&Receiver<PlayerCommand>>,
) -> Result<PlayStats, RecordError> {
    let mut st = PlayStats::default();
    let (Some(&(first, _)), Some(&(last, _))) = (items.first(), items.last()) else {
        return Ok(st);
    };
    let slice = if control.is_some() {
        Duration::from_millis(20)
    } else {
        Duration::from_millis(100)
    };
    let offset_ns = opts.start_offset_s.max(0.0) * 1e9;
    let start_at = index_at(items, offset_ns);
    let t0 = Instant::now();
    let paused = opts.start_paused && control.is_some();
    let mut clock = PlayClock::new(offset_ns, opts.rate, paused, (last - first) as f64, t0.elapsed());
    let mut i = start_at;
    let mut since_wait = 0u32;
    st.passes = 1;
    loop {
        if let Some(rx) = control {
            loop {
                match rx.try_recv() {
                    Ok(PlayerCommand::Stop) | Err(TryRecvError::Disconnected) => {
                        st.interrupted = true;
                        return Ok(st);
                    }
                    Ok(c) => {
                        if let Some(p) = clock.apply(c, t0.elapsed()) {
                            i = index_at(items, p);
                        }
                    }
                    Err(TryRecvError::Empty) => break,
                }
            }
        }
        if i >= items.len() {
            if !opts.looped {
                return Ok(st);
            }
            if !wait(node, Duration::ZERO) {
                st.interrupted = true;
                return Ok(st);
            }
            st.passes += 1;
            i = start_at;
            clock.set_position(offset_ns, t0.elapsed());
            continue;
        }
        let (log, s) = &items[i];
        match clock.until(log.saturating_sub(first) as f64, t0.elapsed()) {
            Some(d) if d.is_zero() => {}
            d => {
                since_wait = 0;
                if !wait(node, d.unwrap_or(slice).min(slice)) {
                    st.interrupted = true;
                    return Ok(st);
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
                if !wait(node, Duration::ZERO) {
                    st.interrupted = true;
                    return Ok(st);
                }
            }
        }
        match s {
            Sample::Telemetry(t) => {
                let mut t: Telemetry = *t;
                t.set(Telemetry::PLAYBACK, true);
                ports.publish_telemetry(&t)?;
                st.telemetry += 1;
            }
            Sample::Event(e) => {
                ports.publish_event(e)?;
                st.events += 1;
            }
            _ => {}
        }
        i += 1;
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
