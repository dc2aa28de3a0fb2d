//! Wheel odometry logs: `timestamp,x,y,yaw` (the integrated planar pose in the odometry frame:
//! metres, radians, x forward, y left, yaw counter-clockwise about up) or `timestamp,speed`
//! (m/s), at any rate, interpolated to the frames' times.

use crate::planar::{wrap_angle, Planar};
use crate::FusionError;

/// What an odometry log holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OdometryKind {
    /// The integrated planar pose.
    Pose,
    /// Only the forward speed.
    Speed,
}

/// The odometry between two frames.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OdometryStep {
    /// Signed distance driven (metres; negative in reverse).
    pub distance: f64,
    /// Heading change (radians), when the log has headings.
    pub yaw: Option<f64>,
}

/// The odometry across a gap in a pose log: the frame steps `from → … → to` are not covered,
/// but both frames are inside the log, and the integrated pose relates them (the wheels kept
/// counting while the log was silent).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OdometryGap {
    /// The last frame before the gap.
    pub from: usize,
    /// The first frame after it.
    pub to: usize,
    /// The vehicle's pose at `to` in its pose at `from`.
    pub motion: Planar,
}

/// The largest position a pose log may hold, metres from its origin (a thousand kilometres).
pub const MAX_POSITION_M: f64 = 1e6;

/// The largest heading a pose log may hold, radians (unwrapped headings grow with every turn).
pub const MAX_HEADING_RAD: f64 = 1e6;

/// The largest speed a speed log may hold, m/s (360 km/h).
pub const MAX_SPEED_M_S: f64 = 100.0;

/// Why a row's values (`[t, x, y, yaw]` or `[t, speed, ..]`) are not a vehicle's, if they are
/// not: finite numbers far outside any drive would turn the filter's arithmetic into
/// infinities and NaN.
fn implausible(kind: OdometryKind, v: &[f64; 4]) -> Option<String> {
    match kind {
        OdometryKind::Pose => {
            if let Some(&p) = v[1..3].iter().find(|p| !(p.abs() <= MAX_POSITION_M)) {
                return Some(format!(
                    "position {} m is implausible (more than {MAX_POSITION_M} m from the log's origin)",
                    shown(p)
                ));
            }
            (!(v[3].abs() <= MAX_HEADING_RAD)).then(|| {
                format!(
                    "heading {} rad is implausible (beyond ±{MAX_HEADING_RAD} rad)",
                    shown(v[3])
                )
            })
        }
        OdometryKind::Speed => (!(v[1].abs() <= MAX_SPEED_M_S)).then(|| {
            format!(
                "speed {} m/s is implausible (beyond ±{MAX_SPEED_M_S} m/s)",
                shown(v[1])
            )
        }),
    }
}

/// A number as a message shows it: large ones in exponent form (`1e300`, not 301 digits).
fn shown(v: f64) -> String {
    if v.abs() >= 1e6 {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// An odometry log, sorted by time, with headings unwrapped.
#[derive(Debug, Clone, PartialEq)]
pub struct OdometryLog {
    source_name: String,
    kind: OdometryKind,
    times: Vec<f64>,
    /// `[x, y, yaw]` for poses, `[speed, 0, 0]` for speeds.
    values: Vec<[f64; 3]>,
}

impl OdometryLog {
    /// Parses the CSV text of a log; `source_name` names it in errors. The header is
    /// `timestamp,x,y,yaw` or `timestamp,speed`; `#` starts a comment line. Timestamps must
    /// increase strictly.
    pub fn parse(source_name: &str, text: &str) -> Result<Self, FusionError> {
        let parse_err = |line: usize, message: String| FusionError::Parse {
            source_name: source_name.to_string(),
            line,
            message,
        };
        // The csv crate reads the fields (quoted or not, any line ending, a byte-order
        // mark); `#` lines are comments and blank lines are skipped.
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .trim(csv::Trim::All)
            .comment(Some(b'#'))
            // Records end at `\n` only (a CRLF's `\r` is trimmed): the CRLF terminator would
            // number lines wrongly (measured: a CRLF file's third line reported as its second).
            .terminator(csv::Terminator::Any(b'\n'))
            .from_reader(text.as_bytes());
        let mut rows = reader.records().map(|record| {
            let line = |e: &csv::Error| e.position().map_or(1, |p| p.line() as usize);
            match record {
                Ok(r) => Ok((r.position().map_or(1, |p| p.line() as usize), r)),
                Err(e) => Err(parse_err(line(&e), format!("not CSV: {e}"))),
            }
        });
        let (header_line, header) = rows
            .next()
            .transpose()?
            .ok_or_else(|| parse_err(1, "empty odometry file".into()))?;
        let columns: Vec<String> = header.iter().map(str::to_ascii_lowercase).collect();
        let header = columns.join(",");
        let kind = match columns.iter().map(String::as_str).collect::<Vec<_>>()[..] {
            ["timestamp", "x", "y", "yaw"] => OdometryKind::Pose,
            ["timestamp", "speed"] => OdometryKind::Speed,
            _ => {
                return Err(parse_err(
                    header_line,
                    format!("expected the header `timestamp,x,y,yaw` or `timestamp,speed`, found `{header}`"),
                ))
            }
        };
        let width = columns.len();
        let mut times: Vec<f64> = Vec::new();
        let mut values = Vec::new();
        for row in rows {
            let (line, fields) = row?;
            if fields.len() != width {
                return Err(parse_err(
                    line,
                    format!("expected {width} fields ({header}), found {}", fields.len()),
                ));
            }
            let mut v = [0.0; 4];
            for (slot, field) in v.iter_mut().zip(fields.iter()) {
                *slot = field
                    .parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .ok_or_else(|| parse_err(line, format!("'{field}' is not a finite number")))?;
            }
            if let Some(why) = implausible(kind, &v) {
                return Err(parse_err(line, why));
            }
            if let Some(&last) = times.last() {
                if !(v[0] > last) {
                    return Err(parse_err(
                        line,
                        format!("timestamps must increase: {} follows {last}", v[0]),
                    ));
                }
            }
            times.push(v[0]);
            values.push(match kind {
                OdometryKind::Pose => [v[1], v[2], v[3]],
                OdometryKind::Speed => [v[1], 0.0, 0.0],
            });
        }
        if times.len() < 2 {
            return Err(FusionError::Log {
                source_name: source_name.to_string(),
                message: format!("{} samples: at least 2 are needed", times.len()),
            });
        }
        if kind == OdometryKind::Pose {
            // Unwrap the heading so that interpolation never crosses ±π the long way.
            for k in 1..values.len() {
                let step = wrap_angle(values[k][2] - values[k - 1][2]);
                values[k][2] = values[k - 1][2] + step;
            }
        }
        Ok(Self {
            source_name: source_name.to_string(),
            kind,
            times,
            values,
        })
    }

    /// Reads a log file.
    pub fn read(path: &std::path::Path) -> Result<Self, FusionError> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| FusionError::Log {
            source_name: name.clone(),
            message: e.to_string(),
        })?;
        Self::parse(&name, &text)
    }

    /// Whether the log has headings or only speeds.
    pub fn kind(&self) -> OdometryKind {
        self.kind
    }

    /// The samples' times.
    pub fn times(&self) -> &[f64] {
        &self.times
    }

    /// The sample spacing above which the log counts as having a gap: `max_gap`, or five
    /// times the median spacing.
    pub fn gap_threshold(&self, max_gap: Option<f64>) -> f64 {
        max_gap.unwrap_or_else(|| {
            let mut d: Vec<f64> = self.times.windows(2).map(|w| w[1] - w[0]).collect();
            d.sort_by(f64::total_cmp);
            5.0 * d[d.len() / 2]
        })
    }

    /// Whether the log covers the interval `[a, b]`: inside its span, with no gap.
    fn covers(&self, a: f64, b: f64, gap: f64) -> bool {
        let (first, last) = (self.times[0], self.times[self.times.len() - 1]);
        if !(a >= first && b <= last && a <= b) {
            return false;
        }
        // Samples bracketing [a, b]: every spacing among them must be within the gap.
        let lo = self.times.partition_point(|&t| t <= a).saturating_sub(1);
        let hi = self
            .times
            .partition_point(|&t| t < b)
            .min(self.times.len() - 1);
        self.times[lo..=hi].windows(2).all(|w| w[1] - w[0] <= gap)
    }

    /// The interpolated sample at `t` (inside the span): `[x, y, yaw]` or `[speed, 0, 0]`.
    fn at(&self, t: f64) -> [f64; 3] {
        let k = self
            .times
            .partition_point(|&s| s <= t)
            .clamp(1, self.times.len() - 1);
        let (t0, t1) = (self.times[k - 1], self.times[k]);
        let w = ((t - t0) / (t1 - t0)).clamp(0.0, 1.0);
        let (a, b) = (self.values[k - 1], self.values[k]);
        [0, 1, 2].map(|i| a[i] + w * (b[i] - a[i]))
    }

    /// The distance driven between `a` and `b` of a speed log (trapezoids on the
    /// piecewise-linear speed).
    fn distance(&self, a: f64, b: f64) -> f64 {
        let mut knots = vec![a];
        knots.extend(self.times.iter().copied().filter(|&t| t > a && t < b));
        knots.push(b);
        knots
            .windows(2)
            .map(|w| 0.5 * (self.at(w[0])[0] + self.at(w[1])[0]) * (w[1] - w[0]))
            .sum()
    }

    /// The vehicle's planar pose at each frame time, where the log covers it (dead
    /// reckoning); `None` for a speed log.
    pub fn poses_at(&self, frame_times: &[f64]) -> Option<Vec<Option<Planar>>> {
        (self.kind == OdometryKind::Pose).then(|| {
            frame_times
                .iter()
                .map(|&t| {
                    self.covers(t, t, f64::INFINITY).then(|| {
                        let [x, y, yaw] = self.at(t);
                        Planar::new(x, y, yaw)
                    })
                })
                .collect()
        })
    }

    /// The odometry of each frame step `k → k+1` where the log covers it without a gap
    /// (see [`Self::gap_threshold`]). Errors when it covers none (no overlap with the frames).
    pub fn steps(
        &self,
        frame_times: &[f64],
        max_gap: Option<f64>,
    ) -> Result<Vec<Option<OdometryStep>>, FusionError> {
        let gap = self.gap_threshold(max_gap);
        let steps: Vec<Option<OdometryStep>> = frame_times
            .windows(2)
            .map(|w| {
                let (a, b) = (w[0], w[1]);
                if !self.covers(a, b, gap) {
                    return None;
                }
                Some(match self.kind {
                    OdometryKind::Speed => OdometryStep {
                        distance: self.distance(a, b),
                        yaw: None,
                    },
                    OdometryKind::Pose => {
                        let (p, q) = (self.at(a), self.at(b));
                        let from = Planar::new(p[0], p[1], p[2]);
                        let local = from.local(&Planar::new(q[0], q[1], q[2]));
                        OdometryStep {
                            distance: local.translation.norm().copysign(local.translation.x),
                            yaw: Some(q[2] - p[2]),
                        }
                    }
                })
            })
            .collect();
        if frame_times.len() > 1 && steps.iter().all(Option::is_none) {
            return Err(FusionError::Log {
                source_name: self.source_name.clone(),
                message: format!(
                    "does not overlap the frames: they span {} .. {}, the odometry {} .. {} (timestamps are in the frames' clock: times.txt values, or frame indices)",
                    frame_times[0],
                    frame_times[frame_times.len() - 1],
                    self.times[0],
                    self.times[self.times.len() - 1]
                ),
            });
        }
        Ok(steps)
    }

    /// The gaps of a pose log between the frames (maximal runs of frame steps that
    /// [`Self::steps`] leaves uncovered, with both ends inside the log), each with the relative
    /// pose across it. Empty for a speed log: a speed says nothing of the distance across a
    /// gap.
    pub fn gaps(&self, frame_times: &[f64], max_gap: Option<f64>) -> Vec<OdometryGap> {
        if self.kind != OdometryKind::Pose {
            return Vec::new();
        }
        let gap = self.gap_threshold(max_gap);
        let inside = |t: f64| self.covers(t, t, f64::INFINITY);
        let pose = |t: f64| {
            let [x, y, yaw] = self.at(t);
            Planar::new(x, y, yaw)
        };
        let mut out = Vec::new();
        let mut k = 0;
        while k + 1 < frame_times.len() {
            if self.covers(frame_times[k], frame_times[k + 1], gap) {
                k += 1;
                continue;
            }
            let from = k;
            while k + 1 < frame_times.len() && !self.covers(frame_times[k], frame_times[k + 1], gap)
            {
                k += 1;
            }
            let (a, b) = (frame_times[from], frame_times[k]);
            if k > from && inside(a) && inside(b) {
                out.push(OdometryGap {
                    from,
                    to: k,
                    motion: pose(a).local(&pose(b)),
                });
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn implausible_values_are_errors_naming_the_line() {
        for (text, says) in [
            (
                "timestamp,x,y,yaw\n1,0,0,0\n2,1e300,0,0\n",
                "position 1e300 m",
            ),
            (
                "timestamp,x,y,yaw\n1,0,0,0\n2,0,-2e6,0\n",
                "position -2e6 m",
            ),
            ("timestamp,x,y,yaw\n1,0,0,1e9\n2,0,0,0\n", "heading 1e9 rad"),
            ("timestamp,speed\n1,0\n2,1e300\n", "speed 1e300 m/s"),
            ("timestamp,speed\n1,-101\n2,0\n", "speed -101 m/s"),
        ] {
            let e = OdometryLog::parse("o.csv", text).unwrap_err().to_string();
            assert!(e.starts_with("o.csv:") && e.contains(says), "{e}");
        }
        let line = OdometryLog::parse("o.csv", "timestamp,speed\n1,0\n2,1e300\n")
            .unwrap_err()
            .to_string();
        assert!(line.starts_with("o.csv:3:"), "{line}");
    }

    #[test]
    fn poses_are_interpolated_to_frame_times() {
        let log = OdometryLog::parse(
            "o.csv",
            "timestamp,x,y,yaw\n0,0,0,0\n1,1,0,0\n2,1.0e0,1,1.5707963267948966\n",
        )
        .unwrap();
        let steps = log.steps(&[0.0, 0.5, 1.0, 3.0], None).unwrap();
        assert!((steps[0].unwrap().distance - 0.5).abs() < 1e-12);
        assert_eq!(steps[0].unwrap().yaw, Some(0.0));
        assert!(steps[2].is_none(), "frame 3 is past the log");
        let dr = log.poses_at(&[2.0]).unwrap();
        assert!((dr[0].unwrap().yaw - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    }

    #[test]
    fn reverse_driving_is_a_negative_distance_and_headings_unwrap() {
        let log = OdometryLog::parse(
            "o.csv",
            "timestamp,x,y,yaw\n0,0,0,3.1\n1,0.0998,-0.0041,-3.1\n",
        )
        .unwrap();
        let s = log.steps(&[0.0, 1.0], None).unwrap()[0].unwrap();
        assert!((s.yaw.unwrap() - (2.0 * std::f64::consts::PI - 6.2)).abs() < 1e-12);
        assert!(s.distance < 0.0, "{s:?}");
    }

    #[test]
    fn speeds_integrate_to_distances() {
        let log = OdometryLog::parse("s.csv", "timestamp,speed\n0,1\n1,3\n2,3\n").unwrap();
        let s = log.steps(&[0.0, 1.5], None).unwrap()[0].unwrap();
        // ∫₀¹ (1 + 2t) dt + 0.5 · 3 = 2 + 1.5.
        assert!((s.distance - 3.5).abs() < 1e-12);
        assert_eq!(s.yaw, None);
    }

    #[test]
    fn a_gap_leaves_its_frames_uncovered() {
        let mut text = String::from("timestamp,x,y,yaw\n");
        for t in (0..10).chain(20..30) {
            text += &format!("{t},{t},0,0\n");
        }
        let log = OdometryLog::parse("o.csv", &text).unwrap();
        let times: Vec<f64> = (0..30).map(f64::from).collect();
        let steps = log.steps(&times, None).unwrap();
        assert!(steps[5].is_some() && steps[25].is_some());
        assert!(steps[9].is_none() && steps[15].is_none());
        // The integrated pose relates frame 9, the last before the gap, to frame 20.
        let gaps = log.gaps(&times, None);
        assert_eq!(gaps.len(), 1, "{gaps:?}");
        assert_eq!((gaps[0].from, gaps[0].to), (9, 20));
        assert!((gaps[0].motion.translation - nalgebra::Vector2::new(11.0, 0.0)).norm() < 1e-12);
        // Past the log's end is no gap: nothing relates the frames there.
        let longer: Vec<f64> = (0..40).map(f64::from).collect();
        assert_eq!(log.gaps(&longer, None).len(), 1);
        // A speed log says nothing across a gap.
        let speeds =
            OdometryLog::parse("s.csv", "timestamp,speed\n0,1\n1,1\n2,1\n9,1\n10,1\n").unwrap();
        let times: Vec<f64> = (0..11).map(f64::from).collect();
        assert!(speeds.steps(&times, None).unwrap()[5].is_none());
        assert!(speeds.gaps(&times, None).is_empty());
    }

    #[test]
    fn malformed_logs_are_clear_errors() {
        let bad = [
            ("timestamp,x,y\n0,0,0\n", "header"),
            ("timestamp,speed\n0,1\n0,2\n", "must increase"),
            ("timestamp,speed\n0,1\n1,nan\n", "not a finite number"),
            ("timestamp,speed\n0,1\n1\n", "expected 2 fields"),
            ("timestamp,speed\n0,1\n", "at least 2"),
            ("", "empty"),
        ];
        for (text, needle) in bad {
            let e = OdometryLog::parse("o.csv", text).unwrap_err().to_string();
            assert!(e.contains(needle) && e.contains("o.csv"), "{text:?}: {e}");
        }
        let log = OdometryLog::parse("o.csv", "timestamp,speed\n100,1\n101,1\n").unwrap();
        let e = log.steps(&[0.0, 1.0, 2.0], None).unwrap_err().to_string();
        assert!(e.contains("does not overlap"), "{e}");
        // Scientific notation is fine.
        assert!(OdometryLog::parse("o.csv", "timestamp,speed\n1.037359e-01,1\n2e-1,1\n").is_ok());
        // As spreadsheets export it: a byte-order mark, CRLF line ends, quoted fields.
        let exported = "\u{feff}\"timestamp\",\"speed\"\r\n\"0.1\",\"1\"\r\n0.2,\"1.5\"\r\n";
        let log = OdometryLog::parse("o.csv", exported).unwrap();
        assert_eq!(
            (log.times.as_slice(), log.values[1][0]),
            ([0.1, 0.2].as_slice(), 1.5)
        );
        let e = OdometryLog::parse("o.csv", "timestamp,speed\r\n0.1,1\r\n0.2,x\r\n")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("o.csv:3:"), "{e}");
    }
}

#[cfg(test)]
mod parse_anything {
    use super::*;
    use proptest::prelude::*;

    /// Text shaped like a log: a header, then rows of numbers and junk.
    fn log_like() -> impl Strategy<Value = String> {
        let field = prop_oneof![
            any::<f64>().prop_map(|v| v.to_string()),
            (-1e3f64..1e3).prop_map(|v| v.to_string()),
            "[a-z#, .e+-]{0,6}",
        ];
        let row = proptest::collection::vec(field, 1..5).prop_map(|f| f.join(","));
        (
            prop_oneof![
                Just("timestamp,x,y,yaw"),
                Just("timestamp,speed"),
                Just("t,x")
            ],
            proptest::collection::vec(row, 0..20),
        )
            .prop_map(|(h, rows)| format!("{h}\n{}", rows.join("\n")))
    }

    proptest! {
        /// Any bytes: an error or a log, never a panic; a parsed log's frame steps are finite.
        #[test]
        fn any_bytes_parse_without_panicking(bytes in proptest::collection::vec(any::<u8>(), 0..300)) {
            let _ = OdometryLog::parse("fuzz.csv", &String::from_utf8_lossy(&bytes));
        }

        #[test]
        fn a_parsed_log_gives_finite_steps(text in log_like(), t0 in -10.0f64..10.0, dt in 0.01f64..5.0) {
            if let Ok(log) = OdometryLog::parse("fuzz.csv", &text) {
                let times: Vec<f64> = (0..8).map(|k| t0 + dt * k as f64).collect();
                if let Ok(steps) = log.steps(&times, None) {
                    for s in steps.into_iter().flatten() {
                        prop_assert!(s.distance.is_finite());
                        prop_assert!(s.yaw.is_none_or(f64::is_finite));
                    }
                }
            }
        }
    }
}
