//! Text files as monocle's parsers read them: without a byte-order mark, numbers split on
//! whitespace or commas, every error naming the file and line.

use std::path::Path;

use crate::IoError;

/// A text file, without the byte-order mark some editors write at its start.
pub fn read_text(path: &Path) -> Result<String, IoError> {
    let text = std::fs::read_to_string(path).map_err(|e| IoError::file(path, e))?;
    Ok(match text.strip_prefix('\u{feff}') {
        Some(rest) => rest.to_string(),
        None => text,
    })
}

/// Splits a line into numbers separated by whitespace and/or commas; names the line on error.
pub fn parse_numbers(path: &Path, line_no: usize, line: &str) -> Result<Vec<f64>, IoError> {
    line.split(|c: char| c.is_whitespace() || c == ',')
        .filter(|s| !s.is_empty())
        .map(|s| {
            let v: f64 = s
                .parse()
                .map_err(|_| IoError::parse(path, line_no, format!("'{s}' is not a number")))?;
            if v.is_finite() {
                Ok(v)
            } else {
                Err(IoError::parse(
                    path,
                    line_no,
                    format!("'{s}' is not finite"),
                ))
            }
        })
        .collect()
}
