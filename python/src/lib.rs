//! The `monocle` Python module's native part (`monocle._monocle`): monocle's crates driven frame by frame from numpy. Thin: every
//! computation is the Rust crates'; this layer converts arrays and errors (bad input raises
//! `ValueError` with the Rust message) and releases the GIL while frames are decoded and
//! processed.

use pyo3::prelude::*;

mod camera;
mod config;
mod convert;
mod dataset;
mod eval;
mod run;
mod vo;

/// The native module; `monocle/__init__.py` re-exports it as `monocle`.
#[pymodule]
fn _monocle(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<camera::Camera>()?;
    m.add_class::<config::Config>()?;
    m.add_class::<config::ConfigSection>()?;
    m.add_class::<dataset::Dataset>()?;
    m.add_class::<dataset::DatasetIter>()?;
    m.add_class::<dataset::Frame>()?;
    m.add_class::<vo::VisualOdometry>()?;
    m.add_class::<vo::FrameResult>()?;
    m.add_function(wrap_pyfunction!(dataset::open_dataset, m)?)?;
    m.add_function(wrap_pyfunction!(eval::evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(run::run_folder, m)?)?;
    Ok(())
}
