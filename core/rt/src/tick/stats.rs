//! Loop statistics over a sliding window of ticks (what telemetry reports).

/// Ticks the loop statistics of telemetry cover: the last 100 ticks (100 ms at 1 kHz),
/// the current one included.
pub const STATS_WINDOW: usize = 100;

/// Per-tick period and compute time of the last [`STATS_WINDOW`] ticks, in fixed arrays
/// (no allocation). Telemetry reports, over that window: the mean period, the largest
/// `|period - nominal|` (jitter) and the largest compute time. Overruns are counted since
/// the core started (a tick whose compute time exceeded the nominal period).
#[derive(Debug, Clone)]
pub(super) struct LoopStats {
    period: [u64; STATS_WINDOW],
    compute: [u64; STATS_WINDOW],
    /// Ticks recorded (saturates at the window length) and the next slot.
    len: usize,
    next: usize,
    period_sum: u64,
}

/// What one window says.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub(super) struct Window {
    pub mean_period_ns: u64,
    pub max_jitter_ns: u64,
    pub max_compute_ns: u64,
}

impl LoopStats {
    pub(super) fn new() -> Self {
        Self {
            period: [0; STATS_WINDOW],
            compute: [0; STATS_WINDOW],
            len: 0,
            next: 0,
            period_sum: 0,
        }
    }

    /// Records one tick (its period and the previous tick's compute time).
    pub(super) fn push(&mut self, period_ns: u64, compute_ns: u64) {
        if self.len == STATS_WINDOW {
            self.period_sum -= self.period[self.next];
        } else {
            self.len += 1;
        }
        self.period[self.next] = period_ns;
        self.compute[self.next] = compute_ns;
        self.period_sum += period_ns;
        self.next = (self.next + 1) % STATS_WINDOW;
    }

    /// The window's statistics against the `nominal` period.
    pub(super) fn window(&self, nominal_ns: u64) -> Window {
        if self.len == 0 {
            return Window::default();
        }
        let n = self.len;
        Window {
            mean_period_ns: self.period_sum / n as u64,
            max_jitter_ns: self.period[..n]
                .iter()
                .map(|p| p.abs_diff(nominal_ns))
                .max()
                .unwrap_or(0),
            max_compute_ns: self.compute[..n].iter().copied().max().unwrap_or(0),
        }
    }
}
