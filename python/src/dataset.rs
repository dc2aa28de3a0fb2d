//! `monocle.open_dataset`: every layout `monocle run` reads, frames decoded lazily.

use std::path::PathBuf;
use std::sync::Arc;

use monocle_datasets::{open_dataset_with, OpenOptions};
use numpy::{PyArray1, PyArray2, PyArray3, PyArrayMethods};
use pyo3::exceptions::{PyIndexError, PyStopIteration};
use pyo3::prelude::*;

use crate::camera::Camera;
use crate::convert::{poses_array, value_error};

/// A sequence of frames from one camera, with its camera, timestamps and, when the dataset has
/// one, its ground truth. Index it (`ds[i]`, negative from the end) or iterate over it; each
/// frame is decoded when it is asked for.
#[pyclass(module = "monocle", frozen)]
pub struct Dataset {
    pub inner: Arc<dyn monocle_datasets::Dataset>,
    path: PathBuf,
}

/// One frame: `index`, `timestamp` (the dataset's text, exactly), `time` (as a float) and
/// `image` (a uint8 array of shape (H, W)).
#[pyclass(module = "monocle", frozen)]
pub struct Frame {
    /// 0-based position in the sequence.
    #[pyo3(get)]
    index: usize,
    /// The timestamp as the dataset wrote it.
    #[pyo3(get)]
    timestamp: String,
    /// The timestamp as a float (the frame index when the dataset has none).
    #[pyo3(get)]
    time: f64,
    /// 8-bit gray, (H, W).
    #[pyo3(get)]
    image: Py<PyArray2<u8>>,
}

#[pymethods]
impl Frame {
    fn __repr__(&self) -> String {
        format!("Frame(index={}, timestamp={})", self.index, self.timestamp)
    }
}

/// Iterates over a dataset's frames in order.
#[pyclass(module = "monocle")]
pub struct DatasetIter {
    inner: Arc<dyn monocle_datasets::Dataset>,
    next: usize,
}

/// Decodes frame `index` without the GIL.
fn decode(
    py: Python<'_>,
    ds: &Arc<dyn monocle_datasets::Dataset>,
    index: usize,
) -> PyResult<Frame> {
    let ds = ds.clone();
    let frame = py.detach(move || ds.frame(index)).map_err(value_error)?;
    let (w, h) = frame.image.dimensions();
    let image = PyArray1::from_vec(py, frame.image.into_raw())
        .reshape([h as usize, w as usize])?
        .unbind();
    Ok(Frame {
        index,
        time: frame.timestamp.value(),
        timestamp: frame.timestamp.as_str().to_string(),
        image,
    })
}

/// Opens the dataset at `path` (a folder in any layout `monocle run` reads, a video file or a
/// ROS bag); `camera` (a calibration file of any supported format) replaces its own camera,
/// `mask` (an image file) its `mask.png`, and `topic` picks a bag's image topic.
#[pyfunction]
#[pyo3(signature = (path, camera = None, mask = None, topic = None))]
pub fn open_dataset(
    py: Python<'_>,
    path: PathBuf,
    camera: Option<PathBuf>,
    mask: Option<PathBuf>,
    topic: Option<String>,
) -> PyResult<Dataset> {
    let options = OpenOptions {
        camera,
        mask,
        topic,
    };
    let p = path.clone();
    let inner = py
        .detach(move || open_dataset_with(&p, &options))
        .map_err(value_error)?;
    Ok(Dataset {
        inner: Arc::from(inner),
        path,
    })
}

#[pymethods]
impl Dataset {
    fn __len__(&self) -> usize {
        self.inner.len()
    }

    fn __getitem__(&self, py: Python<'_>, index: isize) -> PyResult<Frame> {
        let n = self.inner.len() as isize;
        let i = if index < 0 { index + n } else { index };
        if !(0..n).contains(&i) {
            return Err(PyIndexError::new_err(format!(
                "frame {index} is out of range: the dataset has {n} frames"
            )));
        }
        decode(py, &self.inner, i as usize)
    }

    fn __iter__(&self) -> DatasetIter {
        DatasetIter {
            inner: self.inner.clone(),
            next: 0,
        }
    }

    /// The camera (its size is every frame's size).
    #[getter]
    fn camera(&self) -> Camera {
        Camera {
            inner: self.inner.camera().clone(),
        }
    }

    /// The layout it was read as, e.g. "EuRoC / ASL (mav0/cam0/data.csv + sensor.yaml)".
    #[getter]
    fn layout(&self) -> String {
        self.inner.layout().to_string()
    }

    /// Every frame's timestamp, exactly as the dataset wrote it.
    #[getter]
    fn timestamps(&self) -> Vec<String> {
        self.inner
            .timestamps()
            .iter()
            .map(|t| t.as_str().to_string())
            .collect()
    }

    /// The dataset's mask (uint8 (H, W): white used, black never), or None.
    #[getter]
    fn mask<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyArray2<u8>>>> {
        self.inner
            .mask()
            .map(|m| {
                PyArray1::from_vec(py, m.as_raw().clone())
                    .reshape([m.height() as usize, m.width() as usize])
            })
            .transpose()
    }

    /// Whether the timestamps came from the dataset (else they are frame indices).
    #[getter]
    fn has_timestamps(&self) -> bool {
        self.inner.has_timestamps()
    }

    /// What a user should hear about how the dataset was read (empty for a clean one).
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.inner.warnings()
    }

    /// The ground truth as an (N, 4, 4) array of camera-to-world poses (world = first
    /// camera), or None.
    fn ground_truth<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyArray3<f64>>>> {
        self.inner
            .ground_truth()
            .map(|gt| poses_array(py, gt))
            .transpose()
    }

    fn __repr__(&self) -> String {
        format!(
            "Dataset({}, {} frames, {})",
            self.path.display(),
            self.inner.len(),
            self.inner.layout()
        )
    }
}

#[pymethods]
impl DatasetIter {
    fn __iter__(slf: PyRef<'_, Self>) -> PyRef<'_, Self> {
        slf
    }

    fn __next__(&mut self, py: Python<'_>) -> PyResult<Frame> {
        if self.next >= self.inner.len() {
            return Err(PyStopIteration::new_err(()));
        }
        let frame = decode(py, &self.inner, self.next)?;
        self.next += 1;
        Ok(frame)
    }
}
