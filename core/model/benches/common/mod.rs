//! Shared by the benchmark binaries: per-call latency distributions (median, p99) measured
//! in small batches, because criterion reports means and this VM is noisy.

#![allow(dead_code)]

use std::time::Instant;

/// Latency statistics per call, in nanoseconds.
pub struct Stats {
    pub median: f64,
    pub p99: f64,
    pub min: f64,
}

/// Times `batches` batches of `batch` calls of `f`; returns per-call statistics.
pub fn measure(batch: usize, batches: usize, mut f: impl FnMut()) -> Stats {
    for _ in 0..batch * 100 {
        f();
    }
    let mut v = Vec::with_capacity(batches);
    for _ in 0..batches {
        let t = Instant::now();
        for _ in 0..batch {
            f();
        }
        v.push(t.elapsed().as_nanos() as f64 / batch as f64);
    }
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    Stats {
        median: v[v.len() / 2],
        p99: v[v.len() * 99 / 100],
        min: v[0],
    }
}

/// One table row: name, median, p99 (and a ratio column when a baseline is given).
pub fn row(name: &str, s: &Stats, baseline: Option<&Stats>) {
    let ratio = baseline
        .map(|b| format!("{:>8.2}x", b.median / s.median))
        .unwrap_or_default();
    println!("{name:<52} {:>10.1} {:>10.1} {ratio}", s.median, s.p99);
}

pub fn header() {
    println!(
        "{:<52} {:>10} {:>10} {:>9}",
        "per call (ns)", "median", "p99", "speed-up"
    );
}

/// Cheap deterministic pseudo-random numbers in [0, 1).
pub struct Lcg(pub u64);
impl Lcg {
    pub fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}
