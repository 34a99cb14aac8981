//! Shared by the cdpr-rt bench binaries: percentiles of per-sample timings and the robot.
#![allow(dead_code)]

use cdpr_model::Robot;

/// Loads `configs/lifting-loops.toml`.
pub fn robot() -> Robot {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs/lifting-loops.toml");
    Robot::load(std::path::Path::new(path)).expect("lifting-loops config loads")
}

/// Median, p99, max (and p999, min) of samples in ns.
#[derive(Debug, Clone, Copy)]
pub struct Stats {
    pub n: usize,
    pub min: u64,
    pub median: u64,
    pub p99: u64,
    pub p999: u64,
    pub max: u64,
    pub mean: f64,
}

impl Stats {
    pub fn of(samples: &mut [u64]) -> Self {
        assert!(!samples.is_empty());
        samples.sort_unstable();
        let n = samples.len();
        let at = |q: f64| samples[((n - 1) as f64 * q).round() as usize];
        let mean = samples.iter().map(|&s| s as f64).sum::<f64>() / n as f64;
        Self {
            n,
            min: samples[0],
            median: at(0.5),
            p99: at(0.99),
            p999: at(0.999),
            max: samples[n - 1],
            mean,
        }
    }
}

/// `ns` as µs with two decimals.
pub fn us(ns: u64) -> String {
    format!("{:.2}", ns as f64 / 1e3)
}

/// One table row: label, n, median, p99, p99.9, max (µs).
pub fn row(label: &str, s: &Stats) {
    println!(
        "| {label} | {} | {} | {} | {} | {} |",
        s.n,
        us(s.median),
        us(s.p99),
        us(s.p999),
        us(s.max)
    );
}

pub fn header(unit: &str) {
    println!("| {unit} | n | median µs | p99 µs | p99.9 µs | max µs |");
    println!("|---|---:|---:|---:|---:|---:|");
}

/// Seconds from env `name`, else `default`.
pub fn env_secs(name: &str, default: f64) -> f64 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}
