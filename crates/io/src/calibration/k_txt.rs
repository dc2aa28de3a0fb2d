//! monocle's `K.txt`: the 3x3 intrinsics matrix, three rows of three numbers separated by
//! whitespace or commas (as the VAMR course's files are).

use std::path::Path;

use monocle_camera::Intrinsics;

use super::named::intrinsics_from_matrix;
use crate::text::{parse_numbers, read_text};
use crate::IoError;

/// Parses a `K.txt`: three rows of three numbers (the VAMR files separate them with commas).
pub fn read_k_txt(path: &Path) -> Result<Intrinsics, IoError> {
    parse_k_txt(path, &read_text(path)?)
}

/// Parses the text of a `K.txt` (see [`read_k_txt`]); `path` only names the file in errors.
pub fn parse_k_txt(path: &Path, text: &str) -> Result<Intrinsics, IoError> {
    let mut values = Vec::with_capacity(9);
    let mut rows = 0;
    for (i, line) in text.lines().enumerate() {
        let nums = parse_numbers(path, i + 1, line)?;
        if nums.is_empty() {
            continue;
        }
        if nums.len() != 3 {
            return Err(IoError::parse(
                path,
                i + 1,
                format!("expected 3 numbers per row of K, found {}", nums.len()),
            ));
        }
        rows += 1;
        if rows > 3 {
            return Err(IoError::parse(path, i + 1, "K has more than 3 rows"));
        }
        values.extend(nums);
    }
    if rows != 3 {
        return Err(IoError::parse(
            path,
            text.lines().count().max(1),
            format!("K needs 3 rows, found {rows}"),
        ));
    }
    intrinsics_from_matrix(path, &values)
}

/// The text of a `K.txt` for `k` (the inverse of [`parse_k_txt`]).
pub fn k_txt_string(k: &Intrinsics) -> String {
    format!("{} 0 {}\n0 {} {}\n0 0 1\n", k.fx, k.cx, k.fy, k.cy)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn k_txt_accepts_spaces_and_commas() {
        let p = Path::new("K.txt");
        let a = parse_k_txt(p, "331.37 0 320\n0 369.568 240\n0 0 1\n").unwrap();
        let b = parse_k_txt(p, "331.37,0,320\n0,369.568,240\n0,0,1").unwrap();
        assert_eq!(a, b);
        assert_eq!((a.fx, a.fy, a.cx, a.cy), (331.37, 369.568, 320.0, 240.0));
    }

    #[test]
    fn malformed_k_txt_names_the_line() {
        let p = Path::new("K.txt");
        let e = parse_k_txt(p, "1 0 2\n0 1 NaN\n0 0 1")
            .unwrap_err()
            .to_string();
        assert!(e.contains("K.txt:2"), "{e}");
        let e = parse_k_txt(p, "1 0 2\n0 1\n0 0 1").unwrap_err().to_string();
        assert!(e.contains("K.txt:2") && e.contains("3 numbers"), "{e}");
        assert!(parse_k_txt(p, "1 0 2\n0 1 3").is_err());
        assert!(parse_k_txt(p, "-1 0 2\n0 1 3\n0 0 1").is_err());
    }
}
