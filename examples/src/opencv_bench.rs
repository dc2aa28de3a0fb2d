//! `run --bench`'s same-run reference: OpenCV's bare front end (Harris corners, the next
//! frame's pyramid, pyramidal LK forward and backward, one thread;
//! `scripts/bench_opencv_frontend.py`) timed by Python on the run's own frames, before and
//! after the run, the fastest timing kept: the machine's noise only ever slows a timing down.

use std::io::{BufWriter, Write};
use std::ops::Range;
use std::process::{Command, Stdio};

use monocle_datasets::Dataset;
use monocle_run::TimeStats;

/// The script, carried by the binary so that `--bench` works wherever monocle is installed.
const SCRIPT: &str = include_str!("../../scripts/bench_opencv_frontend.py");

/// Timings of OpenCV's front end on each side of the run.
const TIMINGS_EACH_SIDE: usize = 2;

/// The frames written for Python, and the timings so far.
pub struct OpencvFrontend {
    python: String,
    version: String,
    frames: tempfile::NamedTempFile,
    size: (u32, u32),
    count: usize,
    timings_ms: Vec<f64>,
}

/// The Python that runs the script: `MONOCLE_PYTHON`, else `python3`.
fn python() -> String {
    std::env::var("MONOCLE_PYTHON").unwrap_or_else(|_| "python3".into())
}

impl OpencvFrontend {
    /// Checks that Python imports OpenCV and writes the frames of `range` for it; the error
    /// says why the reference cannot be timed (it is not a failure of the run).
    pub fn prepare(ds: &dyn Dataset, range: Range<usize>) -> Result<Self, String> {
        let python = python();
        let probe = Command::new(&python)
            .args(["-c", "import cv2, numpy; print(cv2.__version__)"])
            .output()
            .map_err(|e| format!("{python} does not run ({e})"))?;
        if !probe.status.success() {
            return Err(format!(
                "{python} cannot import cv2 and numpy (pip install opencv-python-headless)"
            ));
        }
        let version = String::from_utf8_lossy(&probe.stdout).trim().to_string();
        let range = range.start..range.end.min(ds.len());
        if range.len() < 2 {
            return Err("fewer than two frames".into());
        }
        let frames = tempfile::NamedTempFile::new().map_err(|e| e.to_string())?;
        let mut out = BufWriter::new(frames.as_file());
        let mut size = None;
        for i in range.clone() {
            let image = ds.frame(i).map_err(|e| e.to_string())?.image;
            let this = image.dimensions();
            if *size.get_or_insert(this) != this {
                return Err(format!(
                    "frame {i} is {this:?}, not {:?}",
                    size.unwrap_or(this)
                ));
            }
            out.write_all(image.as_raw()).map_err(|e| e.to_string())?;
        }
        out.flush().map_err(|e| e.to_string())?;
        drop(out);
        Ok(Self {
            python,
            version,
            frames,
            size: size.unwrap_or((0, 0)),
            count: range.len(),
            timings_ms: Vec::new(),
        })
    }

    /// The timings of one side of the run: [`TIMINGS_EACH_SIDE`] of [`Self::time_once`].
    pub fn time_side(&mut self) -> Result<(), String> {
        (0..TIMINGS_EACH_SIDE).try_for_each(|_| self.time_once())
    }

    /// One timing over all the frames (its median per frame pair).
    fn time_once(&mut self) -> Result<(), String> {
        let mut child = Command::new(&self.python)
            .arg("-")
            .arg(self.frames.path())
            .args([
                self.size.0.to_string(),
                self.size.1.to_string(),
                self.count.to_string(),
            ])
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| format!("{} does not run ({e})", self.python))?;
        if let Some(mut stdin) = child.stdin.take() {
            stdin
                .write_all(SCRIPT.as_bytes())
                .map_err(|e| e.to_string())?;
        }
        let output = child.wait_with_output().map_err(|e| e.to_string())?;
        let stdout = String::from_utf8_lossy(&output.stdout);
        let median = parse_median(&stdout).ok_or_else(|| {
            format!(
                "the OpenCV timing printed no median: {}",
                String::from_utf8_lossy(&output.stderr).trim()
            )
        })?;
        self.timings_ms.push(median);
        Ok(())
    }

    /// The line `run --bench` prints: the pipeline's median, p90, p99, maximum and mean
    /// frame, and its median frame between keyframes (when it tracked any), each over
    /// OpenCV's fastest timing.
    pub fn line(
        &self,
        pipeline: &TimeStats,
        mean_ms: f64,
        between_keyframes_median_ms: Option<f64>,
    ) -> String {
        let fastest = self
            .timings_ms
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min);
        if !fastest.is_finite() {
            return "bench: OpenCV's front end was not timed".into();
        }
        format!(
            "bench: over OpenCV {} front end: median {:.2}, p90 {:.2}, p99 {:.2}, max {:.2}, mean {:.2}, frames between keyframes {} (OpenCV: the medians of goodFeaturesToTrack (Harris, 1500, quality 0.001), a 4-level buildOpticalFlowPyramid and calcOpticalFlowPyrLK forward and backward on 30 frame pairs, 1 thread, summed: {:.2} ms/frame, the fastest of {} timings around the run: {})",
            self.version,
            pipeline.median_ms / fastest,
            pipeline.p90_ms / fastest,
            pipeline.p99_ms / fastest,
            pipeline.max_ms / fastest,
            mean_ms / fastest,
            between_keyframes_median_ms
                .map_or_else(|| "none".into(), |m| format!("{:.2}", m / fastest)),
            fastest,
            self.timings_ms.len(),
            self.timings_ms
                .iter()
                .map(|t| format!("{t:.2}"))
                .collect::<Vec<_>>()
                .join(", ")
        )
    }
}

/// The value of the script's `median_ms` line.
fn parse_median(stdout: &str) -> Option<f64> {
    stdout
        .lines()
        .find_map(|l| l.strip_prefix("median_ms "))
        .and_then(|v| v.trim().parse::<f64>().ok())
        .filter(|v| v.is_finite() && *v > 0.0)
}

#[cfg(test)]
mod tests {
    use super::parse_median;

    #[test]
    fn the_median_line_is_read_and_nonsense_is_not() {
        assert_eq!(parse_median("opencv 4.10.0\nmedian_ms 8.25\n"), Some(8.25));
        assert_eq!(parse_median("median_ms nan\n"), None);
        assert_eq!(parse_median("median_ms -1\n"), None);
        assert_eq!(parse_median("Traceback ...\n"), None);
    }
}
