//! The process's resident host memory (RSS) and how it grows per frame, read from Linux's
//! /proc/self/status: what `bench` reports as `host_memory` and what the leak test bounds.
//! Elsewhere (no /proc) every figure is absent rather than made up.

use serde::Serialize;

/// A field of /proc/self/status in kB (`VmRSS`, `VmHWM`), as bytes.
fn status_bytes(field: &str) -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with(field) && l[field.len()..].starts_with(':'))?;
    let kb: u64 = line[field.len() + 1..].trim().trim_end_matches("kB").trim().parse().ok()?;
    Some(kb * 1024)
}

/// Resident set size now, bytes.
pub fn resident_bytes() -> Option<u64> {
    status_bytes("VmRSS")
}

/// The largest resident set size of the process so far (high-water mark), bytes.
pub fn peak_resident_bytes() -> Option<u64> {
    status_bytes("VmHWM")
}

/// Host memory over a run of frames.
#[derive(Clone, Debug, Default, Serialize, PartialEq)]
pub struct HostMemoryReport {
    /// RSS at the first measured frame (after warm-up), bytes.
    pub start_bytes: u64,
    /// RSS after the last measured frame, bytes.
    pub final_bytes: u64,
    /// Peak RSS of the whole process up to the end of the run (VmHWM), bytes.
    pub peak_bytes: u64,
    /// Least-squares slope of RSS against the frame number over the measured frames, bytes
    /// per frame: a steady leak shows here, one-off growth (a cache warming) barely does.
    pub growth_bytes_per_frame: f64,
    /// Frames sampled (one sample after each measured frame's submission).
    pub frames: usize,
}

/// RSS samples, one per frame.
#[derive(Default)]
pub struct RssSampler {
    samples: Vec<u64>,
}

impl RssSampler {
    pub fn new(frames: usize) -> Self {
        RssSampler { samples: Vec::with_capacity(frames) }
    }

    /// Take one sample (nothing where /proc is missing).
    pub fn sample(&mut self) {
        if let Some(b) = resident_bytes() {
            self.samples.push(b);
        }
    }

    /// The report; None without samples (no /proc).
    pub fn report(&self) -> Option<HostMemoryReport> {
        let (first, last) = (*self.samples.first()?, *self.samples.last()?);
        Some(HostMemoryReport {
            start_bytes: first,
            final_bytes: last,
            peak_bytes: peak_resident_bytes().unwrap_or(0).max(last),
            growth_bytes_per_frame: slope(&self.samples),
            frames: self.samples.len(),
        })
    }
}

/// Least-squares slope of `ys` against 0, 1, 2, ... (0 for fewer than two points).
pub fn slope(ys: &[u64]) -> f64 {
    let n = ys.len() as f64;
    if ys.len() < 2 {
        return 0.0;
    }
    let mx = (n - 1.0) / 2.0;
    let my = ys.iter().map(|&y| y as f64).sum::<f64>() / n;
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (i, &y) in ys.iter().enumerate() {
        let dx = i as f64 - mx;
        sxy += dx * (y as f64 - my);
        sxx += dx * dx;
    }
    sxy / sxx
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slope_of_a_line_and_of_noise() {
        let line: Vec<u64> = (0..100).map(|i| 1_000_000 + 1_100_000 * i).collect();
        assert!((slope(&line) - 1_100_000.0).abs() < 1e-3);
        assert_eq!(slope(&[5]), 0.0);
        // A flat series with one step (a cache filling once) has a small slope.
        let step: Vec<u64> = (0..300).map(|i| if i < 10 { 100 << 20 } else { (100 << 20) + (4 << 20) }).collect();
        assert!(slope(&step) < 4096.0 * 2.0, "{}", slope(&step));
    }

    #[test]
    fn reads_this_process() {
        if cfg!(target_os = "linux") {
            let r = resident_bytes().expect("VmRSS in /proc/self/status");
            assert!(r > 1 << 20, "a test process holds more than 1 MiB: {r}");
            assert!(peak_resident_bytes().unwrap() >= r);
        }
    }
}
