//! `monocle.Camera`: an image size and a lens model, as `monocle_camera::Camera`.

use std::path::PathBuf;

use monocle_camera::{CameraModel, Distortion, Intrinsics};
use nalgebra::{Point2, Point3};
use numpy::{PyArray2, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{rows_array, value_error};

/// A camera: image size, intrinsics and lens model (pinhole, radial-tangential,
/// Kannala-Brandt fisheye, VAMR radial, FOV). Build one with the static constructors or
/// `Camera.from_file`.
#[pyclass(module = "monocle", frozen)]
#[derive(Clone)]
pub struct Camera {
    pub inner: monocle_camera::Camera,
}

fn build(width: u32, height: u32, k: [f64; 4], distortion: Distortion) -> PyResult<Camera> {
    let intrinsics = Intrinsics::new(k[0], k[1], k[2], k[3]).map_err(value_error)?;
    let inner =
        monocle_camera::Camera::new(width, height, intrinsics, distortion).map_err(value_error)?;
    Ok(Camera { inner })
}

/// `f` over the rows of an (N, I) array, into an (N, O) array: NaN rows where `f` gives none.
fn map_rows<'py, const I: usize, const O: usize>(
    py: Python<'py>,
    input: &PyReadonlyArray2<f64>,
    name: &str,
    f: impl Fn([f64; I]) -> Option<[f64; O]>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    if input.shape()[1] != I {
        return Err(value_error(format!(
            "expected {name} of shape (N, {I}), got {:?}",
            input.shape()
        )));
    }
    let a = input.as_array();
    rows_array(
        py,
        a.rows()
            .into_iter()
            .map(|r| f(std::array::from_fn(|k| r[k])).unwrap_or([f64::NAN; O])),
    )
}

#[pymethods]
impl Camera {
    /// An ideal pinhole camera.
    #[staticmethod]
    fn pinhole(width: u32, height: u32, fx: f64, fy: f64, cx: f64, cy: f64) -> PyResult<Self> {
        build(width, height, [fx, fy, cx, cy], Distortion::None)
    }

    /// Brown-Conrady / OpenCV plumb bob (k1, k2, p1, p2, k3).
    #[staticmethod]
    #[pyo3(signature = (width, height, fx, fy, cx, cy, k1, k2, p1, p2, k3 = 0.0))]
    #[allow(clippy::too_many_arguments)]
    fn radial_tangential(
        width: u32,
        height: u32,
        fx: f64,
        fy: f64,
        cx: f64,
        cy: f64,
        k1: f64,
        k2: f64,
        p1: f64,
        p2: f64,
        k3: f64,
    ) -> PyResult<Self> {
        build(
            width,
            height,
            [fx, fy, cx, cy],
            Distortion::RadialTangential { k1, k2, p1, p2, k3 },
        )
    }

    /// Kannala-Brandt / OpenCV fisheye (equidistant) with k1..k4.
    #[staticmethod]
    #[allow(clippy::too_many_arguments)]
    fn kannala_brandt(
        width: u32,
        height: u32,
        fx: f64,
        fy: f64,
        cx: f64,
        cy: f64,
        k1: f64,
        k2: f64,
        k3: f64,
        k4: f64,
    ) -> PyResult<Self> {
        build(
            width,
            height,
            [fx, fy, cx, cy],
            Distortion::KannalaBrandt { k1, k2, k3, k4 },
        )
    }

    /// The VAMR course's radial model on pixel offsets (k1, k2).
    #[staticmethod]
    #[allow(clippy::too_many_arguments)]
    fn vamr_radial(
        width: u32,
        height: u32,
        fx: f64,
        fy: f64,
        cx: f64,
        cy: f64,
        k1: f64,
        k2: f64,
    ) -> PyResult<Self> {
        build(
            width,
            height,
            [fx, fy, cx, cy],
            Distortion::VamrRadial { k1, k2 },
        )
    }

    /// The FOV (arctan) model of DSO and TUM mono VO, with its ω (radians).
    #[staticmethod]
    #[allow(clippy::too_many_arguments)]
    fn fov(
        width: u32,
        height: u32,
        fx: f64,
        fy: f64,
        cx: f64,
        cy: f64,
        omega: f64,
    ) -> PyResult<Self> {
        build(width, height, [fx, fy, cx, cy], Distortion::Fov { omega })
    }

    /// A camera from a calibration file: K.txt, camera.toml, OpenCV YAML / XML, Kalibr
    /// camchain.yaml, ROS camera_info YAML or EuRoC sensor.yaml. `width` and `height` are
    /// needed when the file does not state the image size, and must agree when it does.
    #[staticmethod]
    #[pyo3(signature = (path, width = None, height = None))]
    fn from_file(path: PathBuf, width: Option<u32>, height: Option<u32>) -> PyResult<Self> {
        let c = monocle_io::calibration::read_calibration(&path).map_err(value_error)?;
        let (w, h) = match (c.resolution, width, height) {
            (_, Some(w), Some(h)) => (w, h),
            (Some(size), None, None) => size,
            _ => {
                return Err(value_error(format!(
                    "{}: give both width and height{}",
                    path.display(),
                    if c.resolution.is_none() {
                        " (the file does not state the image size)"
                    } else {
                        ""
                    }
                )))
            }
        };
        Ok(Self {
            inner: c.camera(w, h, None).map_err(value_error)?,
        })
    }

    /// Image width in pixels.
    #[getter]
    fn width(&self) -> u32 {
        self.inner.width()
    }
    /// Image height in pixels.
    #[getter]
    fn height(&self) -> u32 {
        self.inner.height()
    }
    /// Focal length in x (pixels).
    #[getter]
    fn fx(&self) -> f64 {
        self.inner.intrinsics().fx
    }
    /// Focal length in y (pixels).
    #[getter]
    fn fy(&self) -> f64 {
        self.inner.intrinsics().fy
    }
    /// Principal point x (pixels, pixel-centre convention).
    #[getter]
    fn cx(&self) -> f64 {
        self.inner.intrinsics().cx
    }
    /// Principal point y.
    #[getter]
    fn cy(&self) -> f64 {
        self.inner.intrinsics().cy
    }
    /// The model's name: pinhole, radial-tangential, kannala-brandt, vamr-radial or fov.
    #[getter]
    fn model(&self) -> String {
        self.inner
            .describe()
            .split(' ')
            .next()
            .unwrap_or("")
            .to_string()
    }
    /// The lens coefficients as a dict (`model` and its coefficients, as camera.toml writes
    /// them).
    #[getter]
    fn distortion<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let value = serde_json::to_value(self.inner.distortion()).map_err(value_error)?;
        if let serde_json::Value::Object(map) = value {
            for (k, v) in map {
                match v {
                    serde_json::Value::String(s) => d.set_item(k, s)?,
                    v => d.set_item(k, v.as_f64())?,
                }
            }
        }
        Ok(d)
    }

    /// Projects (N, 3) camera-frame points to (N, 2) pixels; NaN for points the camera
    /// cannot see (behind it, or outside the model's valid range).
    fn project<'py>(
        &self,
        py: Python<'py>,
        points: PyReadonlyArray2<f64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        map_rows(py, &points, "points", |r: [f64; 3]| {
            self.inner.project(&Point3::from(r)).map(|px| [px.x, px.y])
        })
    }

    /// Unprojects (N, 2) pixels to (N, 3) unit bearing vectors; NaN where the model has no
    /// inverse.
    fn unproject<'py>(
        &self,
        py: Python<'py>,
        pixels: PyReadonlyArray2<f64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        map_rows(py, &pixels, "pixels", |r: [f64; 2]| {
            self.inner
                .unproject(&Point2::from(r))
                .map(|b| [b.x, b.y, b.z])
        })
    }

    fn __repr__(&self) -> String {
        format!(
            "Camera({}x{}, {})",
            self.inner.width(),
            self.inner.height(),
            self.inner.describe()
        )
    }
}
