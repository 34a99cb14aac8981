//! A remote recording's telemetry: the bridge's decimation told apart from real losses.
//!
//! The bridge publishes the core's telemetry on `state` decimated to its state rate (100 Hz
//! by default against a 1 kHz core) and keeps the core's sequence numbers, so nearly every
//! recorded sample follows a sequence gap. Those gaps are by design. A loss is a sample the
//! bridge published that never reached the recorder (the bridge puts with
//! `CongestionControl::Drop`: a congested link drops rather than delay the robot).
//!
//! The bridge counts what it published (`counters.state_published` in its `status`
//! reply); the recorder counts what arrived on `state` (and decoded: a
//! sample that does not is not in the file, so it counts as lost). Both are read at
//! the start and at the stop of the recording, through the session that receives the
//! samples, and
//!
//! - lost = (published at stop − published at start) − (arrived at stop − arrived at start),
//! - decimated = sequence gaps − lost.
//!
//! Why the counts line up: a reply travels the link that the samples put before it
//! travelled, and the session runs the subscriber callbacks of those samples before it
//! hands over the reply, so the arrival count read once the reply is in covers exactly the
//! samples published before the bridge read its counter, give or take the one sample being
//! put as the bridge answers (it counts a sample just after putting it: a 3 s test run saw
//! 301 arrivals against 300 counted, so one loss per reading can hide). Not covered: the
//! few milliseconds between subscribing and the first reply, and between the last reply
//! and unsubscribing (their gaps count as decimation).
//!
//! When the bridge does not answer, is a player (`playback`: it keeps no counters), or
//! restarted (its count went back), losses cannot be told from decimation: the gaps stay
//! `sequence_drops` as they are, and [`RemoteTelemetryStats::method`] says why.

use serde::{Deserialize, Serialize};

use crate::writer::StreamStats;

/// [`RemoteTelemetryStats::method`] when the bridge's counters were used.
pub const METHOD_BRIDGE_COUNTERS: &str = "bridge_counters";

/// One reading: the bridge's count and the recorder's, at one reply.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BridgeCount {
    /// `counters.state_published` of the bridge's `status` reply.
    pub published: u64,
    /// Samples arrived on `state` when the reply was in.
    pub arrived: u64,
    /// The reply said `playback` (a `cdpr play --to zenoh`, which keeps no counters).
    pub playback: bool,
}

/// How a remote recording's telemetry gaps divide (`RecorderStats::remote_telemetry`).
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct RemoteTelemetryStats {
    /// [`METHOD_BRIDGE_COUNTERS`], or why losses could not be told from decimation.
    pub method: String,
    /// Missing sequence numbers over the whole recording (decimation and losses).
    pub sequence_gaps: u64,
    /// Samples the bridge published between the two readings.
    pub bridge_published: Option<u64>,
    /// Samples that arrived between the two readings.
    pub arrived: Option<u64>,
    /// Published but never arrived.
    pub lost: Option<u64>,
    /// Gaps the bridge's decimation made (not published by design).
    pub decimated: Option<u64>,
}

impl RemoteTelemetryStats {
    /// Divides `sequence_gaps` with the readings at start and stop (`Err`: why there is none).
    pub fn account(
        start: Result<BridgeCount, String>,
        stop: Result<BridgeCount, String>,
        sequence_gaps: u64,
    ) -> Self {
        let unknown = |method: String| Self {
            method,
            sequence_gaps,
            ..Self::default()
        };
        let (a, b) = match (start, stop) {
            (Err(e), _) => return unknown(format!("no bridge count at the start: {e}")),
            (_, Err(e)) => return unknown(format!("no bridge count at the stop: {e}")),
            (Ok(a), Ok(b)) => (a, b),
        };
        if a.playback || b.playback {
            return unknown("the source is a player (no bridge counters)".into());
        }
        if b.published < a.published || b.arrived < a.arrived {
            return unknown("the bridge restarted during the recording (its count went back)".into());
        }
        let published = b.published - a.published;
        let arrived = b.arrived - a.arrived;
        // Never more losses than gaps: a sample lost is a sequence number missing.
        let lost = published.saturating_sub(arrived).min(sequence_gaps);
        Self {
            method: METHOD_BRIDGE_COUNTERS.into(),
            sequence_gaps,
            bridge_published: Some(published),
            arrived: Some(arrived),
            lost: Some(lost),
            decimated: Some(sequence_gaps - lost),
        }
    }

    /// Puts the division into the telemetry's statistics, which hold every gap as a drop
    /// until then: `sequence_drops` = lost, `decimated` = the rest. Unknown: unchanged.
    /// Idempotent (a whole recording's statistics may have it applied twice).
    pub fn apply(&self, telemetry: &mut StreamStats) {
        if let (Some(lost), Some(decimated)) = (self.lost, self.decimated) {
            telemetry.sequence_drops = lost;
            telemetry.decimated = decimated;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(published: u64, arrived: u64) -> Result<BridgeCount, String> {
        Ok(BridgeCount {
            published,
            arrived,
            playback: false,
        })
    }

    #[test]
    fn gaps_divide_into_decimation_and_what_was_published_but_never_arrived() {
        // 1 kHz core, 100 Hz bridge, 10 s: ~1000 samples published, 9 gaps each.
        let r = RemoteTelemetryStats::account(at(500, 3), at(1500, 1000), 9000);
        assert_eq!(r.method, METHOD_BRIDGE_COUNTERS);
        assert_eq!((r.bridge_published, r.arrived), (Some(1000), Some(997)));
        assert_eq!((r.lost, r.decimated), (Some(3), Some(8997)));
        let mut t = StreamStats {
            sequence_drops: 9000,
            ..StreamStats::default()
        };
        r.apply(&mut t);
        r.apply(&mut t);
        assert_eq!((t.sequence_drops, t.decimated), (3, 8997));
        // More arrived than counted (the edges): no negative loss.
        let r = RemoteTelemetryStats::account(at(10, 0), at(20, 12), 90);
        assert_eq!((r.lost, r.decimated), (Some(0), Some(90)));
    }

    #[test]
    fn without_usable_counters_the_gaps_stay_drops_and_the_reason_is_kept() {
        let player = Ok(BridgeCount {
            published: 0,
            arrived: 0,
            playback: true,
        });
        for (a, b, why) in [
            (Err("no reply".to_string()), at(1, 1), "at the start: no reply"),
            (at(1, 1), Err("timeout".to_string()), "at the stop: timeout"),
            (player, at(5, 5), "player"),
            (at(100, 0), at(5, 5), "restarted"),
        ] {
            let r = RemoteTelemetryStats::account(a, b, 40);
            assert!(r.method.contains(why), "{r:?}");
            assert_eq!((r.lost, r.decimated, r.sequence_gaps), (None, None, 40));
            let mut t = StreamStats {
                sequence_drops: 40,
                ..StreamStats::default()
            };
            r.apply(&mut t);
            assert_eq!((t.sequence_drops, t.decimated), (40, 0));
        }
    }
}
