//! [`RateHistory`]: the last ~10 s of sphere rates, desired, measured and (simulated) true,
//! for the charts.
//!
//! A fixed-capacity ring, allocated once: telemetry arrives for as long as the UI runs, and
//! a display that grows without bound (or allocates per sample) would be the first thing to
//! fail on a long session. Samples closer together than `window / capacity` are dropped,
//! so the ring always spans the whole window whatever the telemetry rate (1 kHz telemetry
//! keeps one sample in ten; 50 Hz keeps them all).

/// The time window the charts show, s.
pub const HISTORY_WINDOW_S: f64 = 10.0;
/// Samples the ring holds.
pub const HISTORY_CAPACITY: usize = 1000;

/// One stored sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RateSample {
    /// Telemetry time, s (the core's clock).
    pub t: f64,
    pub desired: [f64; 3],
    /// `None` when the sample's measured rate was not valid.
    pub measured: Option<[f64; 3]>,
    /// The simulated drive's true sphere rate at the time (`None` without a truth stream:
    /// a real robot, a remote link, a recording without it).
    pub truth: Option<[f64; 3]>,
}

/// The ring (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct RateHistory {
    buf: Vec<RateSample>,
    /// The ring's size (`Vec::capacity` may round up, so it is kept apart).
    cap: usize,
    /// Index of the oldest sample.
    start: usize,
    len: usize,
    min_spacing: f64,
}

impl RateHistory {
    /// A ring of `capacity` samples (at least 2) spanning `window_s`.
    pub fn new(capacity: usize, window_s: f64) -> Self {
        let capacity = capacity.max(2);
        Self {
            buf: Vec::with_capacity(capacity),
            cap: capacity,
            start: 0,
            len: 0,
            min_spacing: window_s / capacity as f64,
        }
    }

    pub fn capacity(&self) -> usize {
        self.cap
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    pub fn clear(&mut self) {
        self.buf.clear();
        self.start = 0;
        self.len = 0;
    }

    /// The newest sample.
    pub fn latest(&self) -> Option<&RateSample> {
        (self.len > 0).then(|| &self.buf[(self.start + self.len - 1) % self.cap])
    }

    /// Adds a sample; whether it was kept. A time going backwards (a player seeking, a core
    /// restarting) clears the ring first, since the old samples belong to another timeline.
    pub fn push(&mut self, s: RateSample) -> bool {
        if let Some(last) = self.latest() {
            if s.t < last.t {
                self.clear();
            } else if s.t - last.t < self.min_spacing * (1.0 - 1e-6) {
                // (The tolerance keeps a sample whose spacing is the minimum up to rounding.)
                return false;
            }
        }
        let cap = self.cap;
        if self.buf.len() < cap {
            self.buf.push(s);
            self.len += 1;
        } else if self.len < cap {
            self.buf[(self.start + self.len) % cap] = s;
            self.len += 1;
        } else {
            self.buf[self.start] = s;
            self.start = (self.start + 1) % cap;
        }
        true
    }

    /// Samples oldest first.
    pub fn iter(&self) -> impl Iterator<Item = &RateSample> + '_ {
        let cap = self.cap;
        (0..self.len).map(move |i| &self.buf[(self.start + i) % cap])
    }
}

impl Default for RateHistory {
    fn default() -> Self {
        Self::new(HISTORY_CAPACITY, HISTORY_WINDOW_S)
    }
}
