//! Milliseconds per frame: median, 90th and 99th percentiles, maximum, total.

use std::time::Duration;

use serde::{Deserialize, Serialize};

/// Milliseconds per frame of one stage: median, 90th and 99th percentiles, maximum, total.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct TimeStats {
    /// Median, ms.
    pub median_ms: f64,
    /// 90th percentile, ms.
    pub p90_ms: f64,
    /// 99th percentile, ms.
    #[serde(default)]
    pub p99_ms: f64,
    /// The slowest frame, ms.
    #[serde(default)]
    pub max_ms: f64,
    /// Sum, ms.
    pub total_ms: f64,
}

impl TimeStats {
    /// Statistics of per-frame durations.
    pub fn of(times: impl Iterator<Item = Duration>) -> Self {
        let mut ms: Vec<f64> = times.map(|d| d.as_secs_f64() * 1e3).collect();
        if ms.is_empty() {
            return Self::default();
        }
        ms.sort_by(f64::total_cmp);
        let at = |q: f64| ms[((ms.len() - 1) as f64 * q).round() as usize];
        Self {
            median_ms: at(0.5),
            p90_ms: at(0.9),
            p99_ms: at(0.99),
            max_ms: ms[ms.len() - 1],
            total_ms: ms.iter().sum(),
        }
    }
}
