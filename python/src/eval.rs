//! `monocle.evaluate`: the figures of `monocle eval` on matched pose arrays.

use monocle_eval::Alignment;
use pyo3::prelude::*;
use pyo3::types::PyAny;

use crate::convert::{poses_from_array, value_error};

/// The figures of `monocle eval` (ATE, RPE, KITTI segments, scale, per-pose errors) for
/// `estimate` against `ground_truth`: (N, 4, 4) or (N, 3, 4) arrays of camera-to-world poses,
/// pose i matched with pose i. `align` is "sim3" (as `evo_ape -as`), "se3" (`-a`) or "none".
/// Returns a dict with the keys of `eval.json`.
#[pyfunction]
#[pyo3(signature = (estimate, ground_truth, align = "sim3"))]
pub fn evaluate<'py>(
    py: Python<'py>,
    estimate: &Bound<'py, PyAny>,
    ground_truth: &Bound<'py, PyAny>,
    align: &str,
) -> PyResult<Bound<'py, PyAny>> {
    let alignment = match align {
        "sim3" => Alignment::Sim3,
        "se3" => Alignment::Se3,
        "none" => Alignment::None,
        other => {
            return Err(value_error(format!(
                "align must be \"sim3\", \"se3\" or \"none\", got {other:?}"
            )))
        }
    };
    let est = poses_from_array("estimate", estimate)?;
    let gt = poses_from_array("ground_truth", ground_truth)?;
    let (report, _) = py
        .detach(|| monocle_eval::evaluate(&est, &gt, alignment))
        .map_err(value_error)?;
    let json = serde_json::to_string(&report).map_err(value_error)?;
    py.import("json")?.call_method1("loads", (json,))
}
