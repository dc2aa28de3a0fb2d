//! Timestamps kept exactly as the dataset wrote them.
//!
//! Users join monocle's output to their IMU logs and ground truth by timestamp, so a timestamp
//! must come out exactly as it went in. An f64 cannot hold EuRoC's nanosecond stamps
//! (`1403636579763555584` rounds to a multiple of 256), so a [`Timestamp`] keeps the decimal
//! text it was read from, orders by that exact decimal value, and carries an f64 only for
//! arithmetic (matching poses by time, frame rates).

use std::cmp::Ordering;
use std::fmt;
use std::path::Path;

use crate::text::read_text;
use crate::IoError;

/// Longest timestamp text accepted: far more digits than any clock has.
pub const MAX_TIMESTAMP_TEXT: usize = 64;

/// A timestamp: the decimal text it was written as, its exact value, and an f64 of it.
///
/// Equality and order are those of the exact decimal value (`1.50` equals `1.5`, and
/// `1403636579763555584` is less than `1403636579763555585`, which an f64 cannot tell).
#[derive(Debug, Clone)]
pub struct Timestamp {
    text: Box<str>,
    value: f64,
    /// The exact value is `(−1)^negative × 0.d₁d₂… × 10^exponent`, with `digits` holding
    /// d₁d₂… without leading or trailing zeros; zero has no digits.
    negative: bool,
    digits: Box<str>,
    exponent: i32,
}

impl Timestamp {
    /// Parses a finite decimal number: an optional sign, digits with an optional point, and an
    /// optional exponent (`1.037359e-01`). `None` for anything else (`nan`, `inf`, `0x10`, text
    /// longer than [`MAX_TIMESTAMP_TEXT`]).
    pub fn parse(text: &str) -> Option<Timestamp> {
        if text.len() > MAX_TIMESTAMP_TEXT {
            return None;
        }
        let value: f64 = text.parse().ok()?;
        if !value.is_finite() {
            return None;
        }
        let (negative, unsigned) = match text.as_bytes().first()? {
            b'-' => (true, &text[1..]),
            b'+' => (false, &text[1..]),
            _ => (false, text),
        };
        let (mantissa, power) = match unsigned.find(['e', 'E']) {
            Some(at) => (&unsigned[..at], unsigned[at + 1..].parse::<i32>().ok()?),
            None => (unsigned, 0),
        };
        let (whole, fraction) = mantissa.split_once('.').unwrap_or((mantissa, ""));
        let all_digits = |s: &str| s.bytes().all(|b| b.is_ascii_digit());
        if (whole.is_empty() && fraction.is_empty()) || !all_digits(whole) || !all_digits(fraction)
        {
            return None;
        }
        // 0.d₁d₂… × 10^exponent with the point after `whole`, then strip the zeros.
        let joined = format!("{whole}{fraction}");
        let leading = joined.len() - joined.trim_start_matches('0').len();
        let digits = joined.trim_matches('0');
        let exponent = if digits.is_empty() {
            0
        } else {
            power.checked_add(whole.len() as i32 - leading as i32)?
        };
        Some(Timestamp {
            text: text.into(),
            value,
            negative: negative && !digits.is_empty(),
            digits: digits.into(),
            exponent,
        })
    }

    /// The timestamp of frame `index` in a dataset without timestamps.
    pub fn from_index(index: usize) -> Timestamp {
        Self::parse(&index.to_string()).expect("an integer is a decimal number")
    }

    /// A timestamp of `seconds` written in Rust's shortest round-trip form (as the sim crate
    /// writes its `times.txt`). `None` when it is not finite.
    pub fn from_seconds(seconds: f64) -> Option<Timestamp> {
        Self::parse(&format!("{seconds}"))
    }

    /// A timestamp `10^power` times this one, exactly (`power = -9` turns nanoseconds into
    /// seconds), with `value` as its f64. The text is the exact decimal, without exponent.
    pub fn scaled(&self, power: i32, value: f64) -> Option<Timestamp> {
        let exponent = if self.digits.is_empty() {
            0
        } else {
            self.exponent.checked_add(power)?
        };
        let magnitude = decimal_text(&self.digits, exponent);
        let text = if self.negative {
            format!("-{magnitude}")
        } else {
            magnitude
        };
        (text.len() <= MAX_TIMESTAMP_TEXT && value.is_finite()).then(|| Timestamp {
            text: text.into(),
            value,
            negative: self.negative,
            digits: self.digits.clone(),
            exponent,
        })
    }

    /// The text it was read from (or the exact decimal of a [`Timestamp::scaled`] one).
    pub fn as_str(&self) -> &str {
        &self.text
    }

    /// The value as the nearest f64 (or the value given to [`Timestamp::scaled`]).
    pub fn value(&self) -> f64 {
        self.value
    }

    /// `self − origin` as an f64, computed exactly before the one rounding: two nanosecond
    /// stamps of 2014 differ by their exact nanoseconds, where the difference of their f64
    /// values is off by up to 256 ns. Falls back to the f64 difference when the digits do not
    /// fit 38 decimal places.
    pub fn since(&self, origin: &Timestamp) -> f64 {
        // |v| = D · 10^(e − n) with D the digits as an integer and n their count.
        let last = |t: &Timestamp| i64::from(t.exponent) - t.digits.len() as i64;
        let q = last(self).min(last(origin));
        let integer = |t: &Timestamp| -> Option<i128> {
            if t.digits.is_empty() {
                return Some(0);
            }
            let shift = u32::try_from(last(t) - q).ok()?;
            let d: i128 = t.digits.parse().ok()?;
            let v = d.checked_mul(10i128.checked_pow(shift)?)?;
            Some(if t.negative { -v } else { v })
        };
        match (integer(self), integer(origin)) {
            (Some(a), Some(b)) => match a.checked_sub(b) {
                Some(d) => d as f64 * 10f64.powi(q as i32),
                None => self.value - origin.value,
            },
            _ => self.value - origin.value,
        }
    }

    /// Compares magnitudes, `|self|` against `|other|`.
    fn cmp_magnitude(&self, other: &Timestamp) -> Ordering {
        match (self.digits.is_empty(), other.digits.is_empty()) {
            (true, true) => Ordering::Equal,
            (true, false) => Ordering::Less,
            (false, true) => Ordering::Greater,
            // Both start with a non-zero digit: the larger exponent is the larger number, and
            // at equal exponents the digit strings compare as text (no trailing zeros).
            (false, false) => self
                .exponent
                .cmp(&other.exponent)
                .then_with(|| self.digits.cmp(&other.digits)),
        }
    }
}

/// `0.digits × 10^exponent` as plain decimal text (`digits` non-empty, or zero).
fn decimal_text(digits: &str, exponent: i32) -> String {
    if digits.is_empty() {
        return "0".into();
    }
    let n = digits.len() as i64;
    let e = i64::from(exponent);
    if e <= 0 {
        format!("0.{}{digits}", "0".repeat((-e) as usize))
    } else if e >= n {
        format!("{digits}{}", "0".repeat((e - n) as usize))
    } else {
        format!("{}.{}", &digits[..e as usize], &digits[e as usize..])
    }
}

impl PartialEq for Timestamp {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}

impl Eq for Timestamp {}

impl PartialOrd for Timestamp {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Timestamp {
    fn cmp(&self, other: &Self) -> Ordering {
        match (self.negative, other.negative) {
            (false, false) => self.cmp_magnitude(other),
            (true, true) => other.cmp_magnitude(self),
            (false, true) => Ordering::Greater,
            (true, false) => Ordering::Less,
        }
    }
}

impl fmt::Display for Timestamp {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.text)
    }
}

/// Reads a `times.txt`: one timestamp per non-empty line, kept exactly as written, strictly
/// increasing (compared exactly: nanosecond stamps an f64 cannot tell apart still count).
pub fn read_times(path: &Path) -> Result<Vec<Timestamp>, IoError> {
    parse_times(path, &read_text(path)?)
}

/// Parses the text of a `times.txt` (see [`read_times`]); `path` names it in errors.
pub fn parse_times(path: &Path, text: &str) -> Result<Vec<Timestamp>, IoError> {
    let mut out: Vec<Timestamp> = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let fields: Vec<&str> = line
            .split(|c: char| c.is_whitespace() || c == ',')
            .filter(|s| !s.is_empty())
            .collect();
        let field = match fields.as_slice() {
            [] => continue,
            [one] => *one,
            more => {
                return Err(IoError::parse(
                    path,
                    i + 1,
                    format!("expected 1 timestamp, found {} fields", more.len()),
                ))
            }
        };
        let t = Timestamp::parse(field).ok_or_else(|| {
            IoError::parse(
                path,
                i + 1,
                format!("'{field}' is not a finite decimal number"),
            )
        })?;
        check_increasing(&out, &t, path, i + 1)?;
        out.push(t);
    }
    Ok(out)
}

/// Checks that `t` comes strictly after the last of `stamps` (exactly: see [`Timestamp`]);
/// `path` and `line` name it in the error.
pub fn check_increasing(
    stamps: &[Timestamp],
    t: &Timestamp,
    path: &Path,
    line: usize,
) -> Result<(), IoError> {
    match stamps.last() {
        Some(last) if t <= last => Err(IoError::parse(
            path,
            line,
            format!("timestamps must increase: {t} follows {last}"),
        )),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn t(s: &str) -> Timestamp {
        Timestamp::parse(s).unwrap()
    }

    #[test]
    fn nanosecond_stamps_keep_their_text_and_order() {
        let a = t("1403636579763555584");
        let b = t("1403636579763555585");
        assert_eq!(a.as_str(), "1403636579763555584");
        assert_eq!(a.value(), b.value(), "an f64 cannot tell them apart");
        assert!(a < b);
        let s = a.scaled(-9, a.value() * 1e-9).unwrap();
        assert_eq!(s.as_str(), "1403636579.763555584");
        assert_eq!(s, t("1403636579.763555584"));
    }

    #[test]
    fn differences_are_exact_before_rounding() {
        let (a, b) = (t("1403636579763555584"), t("1403636579763555585"));
        assert_eq!(b.since(&a), 1.0);
        assert_eq!(a.since(&b), -1.0);
        let s = t("1305031102.175304").since(&t("1305031102.17"));
        assert!((s - 0.005304).abs() < 1e-15, "{s}");
        assert_eq!(t("1.5e3").since(&t("-0.5")), 1500.5);
        assert_eq!(t("0").since(&t("0.000")), 0.0);
    }

    #[test]
    fn equal_values_written_differently_are_equal() {
        assert_eq!(t("1.50"), t("1.5"));
        assert_eq!(t("1.037359e-01"), t("0.1037359"));
        assert_eq!(t("-0"), t("0.000"));
        assert_eq!(t("+12"), t("1.2E1"));
        assert!(t("-2") < t("-1.5"));
        assert!(t("-0.1") < t("0"));
        assert!(t("0.09") < t(".1"));
        assert!(t("99") < t("100"));
        assert_eq!(t("5.").as_str(), "5.");
    }

    #[test]
    fn what_is_not_a_finite_decimal_is_refused() {
        for bad in [
            "",
            "-",
            ".",
            "e5",
            "1e",
            "nan",
            "inf",
            "-infinity",
            "0x10",
            "1.2.3",
            "1e99999",
            "1,5",
            " 1",
            "--1",
        ] {
            assert!(Timestamp::parse(bad).is_none(), "{bad:?}");
        }
        assert!(Timestamp::parse(&"1".repeat(MAX_TIMESTAMP_TEXT + 1)).is_none());
    }

    proptest! {
        #[test]
        fn order_agrees_with_f64_where_f64_can_tell(a in -1e12..1e12f64, b in -1e12..1e12f64) {
            let (x, y) = (Timestamp::from_seconds(a).unwrap(), Timestamp::from_seconds(b).unwrap());
            prop_assert_eq!(x.cmp(&y), a.partial_cmp(&b).unwrap());
            prop_assert_eq!(x.value(), a);
        }

        #[test]
        fn integers_order_exactly(a in any::<u64>(), b in any::<u64>()) {
            let (x, y) = (t(&a.to_string()), t(&b.to_string()));
            prop_assert_eq!(x.cmp(&y), a.cmp(&b));
            let scaled = x.scaled(-9, 0.0).unwrap();
            prop_assert_eq!(t(scaled.as_str()).cmp(&y.scaled(-9, 0.0).unwrap()), a.cmp(&b));
        }

        #[test]
        fn arbitrary_text_never_panics(s in "\\PC{0,80}") {
            if let Some(x) = Timestamp::parse(&s) {
                prop_assert!(x.value().is_finite());
                prop_assert_eq!(x.as_str(), s.as_str());
            }
        }
    }
}
