//! `monocle.VisualOdometry`: the pipeline fed one numpy frame at a time.

use std::path::PathBuf;

use monocle_map::saved::{SavedMap, MAGIC};
use monocle_pipeline::PipelineConfig;
use numpy::{PyArray2, PyArray3};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::camera::Camera;
use crate::config::Config;
use crate::convert::{gray_from_array, pose_array, poses_array, rows_array, value_error};

/// Monocular visual odometry over a stream of frames from one camera. `process` each frame in
/// order; `trajectory()` holds every pose with the later bundle-adjustment refinements.
/// Poses are camera-to-world, world = the first camera, in the scale of the first
/// initialisation.
#[pyclass(module = "monocle")]
pub struct VisualOdometry {
    inner: monocle_pipeline::VisualOdometry,
    /// Whether it started from a saved map (`map=`), which `save_map(extend=True)` extends.
    from_map: bool,
}

/// What the pipeline reports for one frame.
#[pyclass(module = "monocle", frozen)]
pub struct FrameResult {
    /// Index of the frame in the stream.
    #[pyo3(get)]
    index: usize,
    /// 4x4 camera-to-world pose as estimated now (bundle adjustment may refine it later).
    #[pyo3(get)]
    pose: Py<PyArray2<f64>>,
    /// "bootstrapping", "initialised", "tracked" or "lost".
    #[pyo3(get)]
    status: String,
    /// Points tracked into this frame by KLT (keypoints and candidates).
    #[pyo3(get)]
    tracked: usize,
    /// Localisation inliers (0 unless tracked).
    #[pyo3(get)]
    inliers: usize,
    /// (N, 2) pixels of the keypoints that have a landmark after this frame.
    #[pyo3(get)]
    keypoints: Py<PyArray2<f64>>,
    /// (N, 3) world positions of those keypoints' landmarks, row for row.
    #[pyo3(get)]
    landmarks: Py<PyArray2<f64>>,
    /// (M, 2) pixels of the candidates (tracks without a landmark yet).
    #[pyo3(get)]
    candidates: Py<PyArray2<f64>>,
    /// Landmarks triangulated on this frame.
    #[pyo3(get)]
    new_landmarks: usize,
    /// Stages that failed on this frame, as messages (empty on a normal frame).
    #[pyo3(get)]
    failures: Vec<String>,
    /// Seconds per stage: pyramid, tracking, localisation, mapping, ba, loop_closure, total.
    #[pyo3(get)]
    times: Py<PyDict>,
}

#[pymethods]
impl FrameResult {
    fn __repr__(&self) -> String {
        format!(
            "FrameResult(index={}, status={}, tracked={}, inliers={})",
            self.index, self.status, self.tracked, self.inliers
        )
    }
}

#[pymethods]
impl VisualOdometry {
    /// A pipeline for frames of `camera`, with `config` (the defaults when None) and `mask`
    /// (a uint8 (H, W) array: white pixels are used, black ones never yield corners or
    /// tracks; e.g. `ds.mask`), starting from the map saved in the file `map` if given
    /// (`save_map`, `monocle run --save-map`): poses then come out in its frame once the
    /// stream relocalises into it. A file that is no map, a damaged one or a map of another
    /// camera raises ValueError naming the file.
    #[new]
    #[pyo3(signature = (camera, config = None, mask = None, map = None))]
    fn new(
        camera: &Camera,
        config: Option<&Config>,
        mask: Option<&Bound<'_, PyAny>>,
        map: Option<PathBuf>,
    ) -> PyResult<Self> {
        let config: PipelineConfig = config.map(|c| c.inner.clone()).unwrap_or_default();
        let mask = mask
            .filter(|m| !m.is_none())
            .map(gray_from_array)
            .transpose()?;
        let inner = monocle_pipeline::VisualOdometry::with_mask(
            camera.inner.clone(),
            config,
            mask.as_ref(),
        )
        .map_err(value_error)?;
        let mut vo = Self {
            inner,
            from_map: map.is_some(),
        };
        if let Some(path) = map {
            let named = |e: String| value_error(format!("{}: {e}", path.display()));
            let bytes = std::fs::read(&path).map_err(|e| named(e.to_string()))?;
            let saved = SavedMap::from_bytes(&bytes).map_err(|e| named(e.to_string()))?;
            vo.inner
                .load_map(&saved)
                .map_err(|e| named(e.to_string()))?;
        }
        Ok(vo)
    }

    /// Saves the map so far (every keyframe with its final pose, its descriptors and
    /// landmarks, the camera and the config) into the file `path`, whole or not at all;
    /// returns its keyframes. With `extend=True`, the map this one started from (`map=`),
    /// extended by the keyframes relocalised into it where it had none. Never replaces a
    /// file that is not a monocle map; needs `[loop_closure] enabled`.
    #[pyo3(signature = (path, extend = false))]
    fn save_map(&mut self, path: PathBuf, extend: bool) -> PyResult<usize> {
        let named = |e: String| value_error(format!("{}: {e}", path.display()));
        if std::fs::read(&path).is_ok_and(|b| !b.starts_with(&MAGIC)) || path.is_dir() {
            return Err(named(
                "exists and is not a monocle map; refusing to replace it".into(),
            ));
        }
        if extend && !self.from_map {
            return Err(named(
                "extend=True needs a map to extend: VisualOdometry(..., map=PATH)".into(),
            ));
        }
        self.inner.finish();
        let poses = self.inner.final_trajectory();
        let saved = self
            .inner
            .saved_map(
                &poses,
                if extend {
                    monocle_pipeline::MapScope::Extended
                } else {
                    monocle_pipeline::MapScope::Run
                },
            )
            .ok_or_else(|| named("saving a map needs [loop_closure] enabled".into()))?;
        monocle_io::atomic::write_atomic(&path, &saved.to_bytes())
            .map_err(|e| value_error(e.to_string()))?;
        Ok(saved.keyframes.len())
    }

    /// Processes the next frame: a C-contiguous uint8 array of shape (H, W), or (H, W, 3)
    /// RGB (converted to gray by BT.601 luma, as the CLI converts colour files). The GIL is
    /// released while the frame is processed. A wrong shape, dtype or size raises ValueError.
    fn process(&mut self, py: Python<'_>, image: &Bound<'_, PyAny>) -> PyResult<FrameResult> {
        let gray = gray_from_array(image)?;
        let inner = &mut self.inner;
        let r = py.detach(|| inner.process(&gray)).map_err(value_error)?;
        let (mut keypoints, mut landmarks, mut candidates) = (Vec::new(), Vec::new(), Vec::new());
        for t in self.inner.tracks() {
            match t.landmark {
                Some(l) => {
                    keypoints.push([t.pixel.x, t.pixel.y]);
                    landmarks.push([l.x, l.y, l.z]);
                }
                None => candidates.push([t.pixel.x, t.pixel.y]),
            }
        }
        let times = PyDict::new(py);
        let s = &r.times;
        for (name, d) in s.named() {
            times.set_item(name, d.as_secs_f64())?;
        }
        Ok(FrameResult {
            index: r.index,
            pose: pose_array(py, &r.pose)?.unbind(),
            status: r.status.name().to_string(),
            tracked: r.tracked,
            inliers: r.inliers,
            keypoints: rows_array(py, keypoints.into_iter())?.unbind(),
            landmarks: rows_array(py, landmarks.into_iter())?.unbind(),
            candidates: rows_array(py, candidates.into_iter())?.unbind(),
            new_landmarks: r.new_landmarks,
            failures: r
                .failures
                .iter()
                .map(|f| format!("{:?}: {}", f.stage, f.message))
                .collect(),
            times: times.unbind(),
        })
    }

    /// Every frame's pose so far, (N, 4, 4) camera-to-world, with the refinements of bundle
    /// adjustment after each frame was reported (an adjustment still in the background is
    /// applied first) and the loops closed so far; `adjusted=True` (once, at the end) adds the
    /// global adjustment after the loops, as the command line's `trajectory.tum` has it.
    #[pyo3(signature = (adjusted = false))]
    fn trajectory<'py>(
        &mut self,
        py: Python<'py>,
        adjusted: bool,
    ) -> PyResult<Bound<'py, PyArray3<f64>>> {
        self.inner.finish();
        let poses = if adjusted {
            self.inner.final_trajectory()
        } else {
            self.inner.corrected_trajectory()
        };
        poses_array(py, &poses)
    }

    /// The map: (M, 3) world positions of every landmark that bundle adjustment kept.
    fn map_points<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.inner.finish();
        rows_array(
            py,
            self.inner
                .landmarks()
                .map(|p| [p.position.x, p.position.y, p.position.z]),
        )
    }

    /// How many times tracking was lost and the map re-initialised.
    #[getter]
    fn reinitialisations(&self) -> usize {
        self.inner.reinitialisations()
    }

    /// The maps the trajectory is made of: 1, plus one per re-initialisation that no loop
    /// relocalised into an earlier map.
    #[getter]
    fn maps(&self) -> usize {
        self.inner.maps()
    }

    /// The configuration in use (a copy).
    #[getter]
    fn config(&self) -> Config {
        Config {
            inner: self.inner.config().clone(),
        }
    }

    fn __repr__(&self) -> String {
        format!(
            "VisualOdometry({} frames, {} landmarks)",
            self.inner.trajectory().len(),
            self.inner.landmarks().count()
        )
    }
}
