use nalgebra::Point3;

use crate::CalibError;

/// A checkerboard: its inner corners (`cols` along a row, `rows` down a column) and the side of
/// its squares in metres. A board printed with 10x7 squares has 9x6 inner corners.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Board {
    /// Inner corners along a row.
    pub cols: usize,
    /// Inner corners down a column.
    pub rows: usize,
    /// Square side in metres.
    pub square: f64,
}

impl Board {
    /// A board of `cols` x `rows` inner corners with squares of `square` metres.
    pub fn new(cols: usize, rows: usize, square: f64) -> Result<Board, CalibError> {
        if cols < 2 || rows < 2 || cols > 100 || rows > 100 {
            return Err(CalibError::Invalid(format!(
                "a board of {cols}x{rows} inner corners: each side needs 2 to 100"
            )));
        }
        if !(square.is_finite() && square > 0.0) {
            return Err(CalibError::Invalid(format!(
                "square side {square} m is not a positive length"
            )));
        }
        Ok(Board { cols, rows, square })
    }

    /// Parses `COLSxROWS` (`9x6`).
    pub fn parse_size(text: &str) -> Result<(usize, usize), CalibError> {
        let bad = || CalibError::Invalid(format!("board `{text}` is not COLSxROWS (e.g. 9x6)"));
        let (c, r) = text.trim().split_once(['x', 'X']).ok_or_else(bad)?;
        Ok((c.parse().map_err(|_| bad())?, r.parse().map_err(|_| bad())?))
    }

    /// Number of inner corners.
    pub fn len(&self) -> usize {
        self.cols * self.rows
    }

    /// Always false: a board has corners.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The corners in the board frame, row by row.
    pub fn points(&self) -> Vec<Point3<f64>> {
        (0..self.rows)
            .flat_map(|r| {
                (0..self.cols)
                    .map(move |c| Point3::new(c as f64 * self.square, r as f64 * self.square, 0.0))
            })
            .collect()
    }
}
