/// Why a geometric estimate could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GeometryError {
    /// Fewer correspondences than the solver's minimal set.
    #[error("{solver} needs at least {needed} correspondences, got {got}")]
    NotEnoughPoints {
        /// The solver.
        solver: &'static str,
        /// Its minimum.
        needed: usize,
        /// What it was given.
        got: usize,
    },
    /// Inputs of different lengths.
    #[error("{what}: {a} vs {b} entries")]
    LengthMismatch {
        /// Which inputs.
        what: &'static str,
        /// First length.
        a: usize,
        /// Second length.
        b: usize,
    },
    /// A NaN or infinite coordinate.
    #[error("non-finite input to {0}")]
    NonFinite(&'static str),
    /// The configuration does not determine the model (collinear points, zero baseline, ...).
    #[error("degenerate configuration: {0}")]
    Degenerate(&'static str),
    /// The solver found no valid solution (e.g. no pose with the points in front).
    #[error("no valid solution: {0}")]
    NoSolution(&'static str),
    /// A parameter out of its range.
    #[error("invalid parameter: {0}")]
    InvalidParameter(String),
}

pub(crate) fn check_len(what: &'static str, a: usize, b: usize) -> Result<(), GeometryError> {
    if a != b {
        return Err(GeometryError::LengthMismatch { what, a, b });
    }
    Ok(())
}

pub(crate) fn check_min(
    solver: &'static str,
    needed: usize,
    got: usize,
) -> Result<(), GeometryError> {
    if got < needed {
        return Err(GeometryError::NotEnoughPoints {
            solver,
            needed,
            got,
        });
    }
    Ok(())
}

pub(crate) fn check_finite<'a>(
    what: &'static str,
    values: impl IntoIterator<Item = &'a f64>,
) -> Result<(), GeometryError> {
    if values.into_iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(GeometryError::NonFinite(what))
    }
}

/// Checks that world points and direction vectors (bearings) are all finite.
pub(crate) fn check_points_and_vectors_finite(
    what: &'static str,
    points: &[nalgebra::Point3<f64>],
    vectors: &[nalgebra::Vector3<f64>],
) -> Result<(), GeometryError> {
    check_finite(
        what,
        points
            .iter()
            .flat_map(|p| p.coords.iter())
            .chain(vectors.iter().flat_map(|v| v.iter())),
    )
}

/// Checks two bearing lists: equal lengths, at least `needed`, all finite.
pub(crate) fn check_bearings(
    what: &'static str,
    f1: &[nalgebra::Vector3<f64>],
    f2: &[nalgebra::Vector3<f64>],
    needed: usize,
) -> Result<(), GeometryError> {
    check_len(what, f1.len(), f2.len())?;
    check_min(what, needed, f1.len())?;
    check_finite(what, f1.iter().chain(f2).flat_map(|v| v.iter()))
}
