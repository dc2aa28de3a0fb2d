//! Camera models.
//!
//! Pixel convention: the centre of the top-left pixel is (0, 0), so a pixel with integer
//! coordinates (u, v) covers [u − ½, u + ½] × [v − ½, v + ½] (as OpenCV). Points are in the
//! camera frame: x right, y down, z along the optical axis, metres.

mod kannala_brandt;
mod pinhole;
mod radial_tangential;
mod undistort;
mod vamr_radial;

pub use kannala_brandt::KannalaBrandt;
pub use pinhole::Pinhole;
pub use radial_tangential::RadialTangential;
pub use undistort::{erode_mask, undistort_point, UndistortMap};
pub use vamr_radial::VamrRadial;

use nalgebra::{Matrix2, Matrix2x3, Matrix3, Point2, Point3, UnitVector3, Vector2};
use serde::{Deserialize, Serialize};

use crate::IoError;

/// A camera model: projection of camera-frame points to pixels and back to bearings.
pub trait CameraModel {
    /// Projects a point in the camera frame to a pixel, or `None` outside the model's valid
    /// domain (behind a perspective camera, or beyond the field of view where the distortion
    /// polynomial stops being monotonic).
    fn project(&self, p: &Point3<f64>) -> Option<Point2<f64>> {
        self.project_with_jacobian(p).map(|(px, _)| px)
    }

    /// The projection and its 2x3 Jacobian `∂pixel / ∂p`.
    fn project_with_jacobian(&self, p: &Point3<f64>) -> Option<(Point2<f64>, Matrix2x3<f64>)>;

    /// The unit bearing of a pixel, or `None` where the pixel has no preimage in the model's
    /// domain (or the iterative inversion does not converge).
    fn unproject(&self, pixel: &Point2<f64>) -> Option<UnitVector3<f64>>;

    /// The linear part of the model: focal lengths and principal point.
    fn intrinsics(&self) -> Intrinsics;
}

/// Focal lengths and principal point, in pixels.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Intrinsics {
    /// Focal length along x.
    pub fx: f64,
    /// Focal length along y.
    pub fy: f64,
    /// Principal point x.
    pub cx: f64,
    /// Principal point y.
    pub cy: f64,
}

impl Intrinsics {
    /// Validated intrinsics: finite, positive focal lengths.
    pub fn new(fx: f64, fy: f64, cx: f64, cy: f64) -> Result<Self, IoError> {
        let all = [fx, fy, cx, cy];
        if all.iter().any(|v| !v.is_finite()) {
            return Err(IoError::InvalidCamera(format!(
                "intrinsics must be finite, got fx {fx} fy {fy} cx {cx} cy {cy}"
            )));
        }
        if fx <= 0.0 || fy <= 0.0 {
            return Err(IoError::InvalidCamera(format!(
                "focal lengths must be positive, got fx {fx} fy {fy}"
            )));
        }
        Ok(Self { fx, fy, cx, cy })
    }

    /// The calibration matrix `K`.
    pub fn matrix(&self) -> Matrix3<f64> {
        Matrix3::new(self.fx, 0.0, self.cx, 0.0, self.fy, self.cy, 0.0, 0.0, 1.0)
    }

    /// Normalised image coordinates to pixels.
    pub fn to_pixel(&self, m: &Vector2<f64>) -> Point2<f64> {
        Point2::new(self.fx * m.x + self.cx, self.fy * m.y + self.cy)
    }

    /// Pixels to normalised image coordinates.
    pub fn to_normalized(&self, px: &Point2<f64>) -> Vector2<f64> {
        Vector2::new((px.x - self.cx) / self.fx, (px.y - self.cy) / self.fy)
    }

    pub(crate) fn scale(&self) -> Matrix2<f64> {
        Matrix2::new(self.fx, 0.0, 0.0, self.fy)
    }
}

/// The distortion part of a camera, as written in `camera.toml`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "model", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Distortion {
    /// No distortion.
    #[default]
    None,
    /// Brown–Conrady / OpenCV plumb bob on normalised coordinates.
    RadialTangential {
        /// r² coefficient.
        k1: f64,
        /// r⁴ coefficient.
        k2: f64,
        /// First tangential coefficient.
        p1: f64,
        /// Second tangential coefficient.
        p2: f64,
        /// r⁶ coefficient.
        #[serde(default)]
        k3: f64,
    },
    /// Kannala–Brandt / OpenCV fisheye (equidistant) on the incidence angle θ.
    KannalaBrandt {
        /// θ³ coefficient.
        k1: f64,
        /// θ⁵ coefficient.
        k2: f64,
        /// θ⁷ coefficient.
        k3: f64,
        /// θ⁹ coefficient.
        k4: f64,
    },
    /// The VAMR course's radial model on pixel offsets from the principal point.
    VamrRadial {
        /// r² coefficient (r in pixels).
        k1: f64,
        /// r⁴ coefficient (r in pixels).
        k2: f64,
    },
}

/// The models a [`Camera`] can hold.
#[derive(Debug, Clone, PartialEq)]
enum Model {
    Pinhole(Pinhole),
    RadialTangential(RadialTangential),
    KannalaBrandt(KannalaBrandt),
    VamrRadial(VamrRadial),
}

/// A calibrated camera: an image size and one of the models.
#[derive(Debug, Clone, PartialEq)]
pub struct Camera {
    width: u32,
    height: u32,
    model: Model,
}

impl Camera {
    /// A camera of the given size, intrinsics and distortion; rejects non-finite coefficients.
    pub fn new(
        width: u32,
        height: u32,
        intrinsics: Intrinsics,
        distortion: Distortion,
    ) -> Result<Self, IoError> {
        if width == 0 || height == 0 {
            return Err(IoError::InvalidCamera(format!(
                "image size must be positive, got {width}x{height}"
            )));
        }
        let k = Intrinsics::new(intrinsics.fx, intrinsics.fy, intrinsics.cx, intrinsics.cy)?;
        let model = match distortion {
            Distortion::None => Model::Pinhole(Pinhole::new(k)),
            Distortion::RadialTangential { k1, k2, p1, p2, k3 } => {
                Model::RadialTangential(RadialTangential::new(k, [k1, k2, p1, p2, k3])?)
            }
            Distortion::KannalaBrandt { k1, k2, k3, k4 } => {
                Model::KannalaBrandt(KannalaBrandt::new(k, [k1, k2, k3, k4])?)
            }
            Distortion::VamrRadial { k1, k2 } => Model::VamrRadial(VamrRadial::new(k, [k1, k2])?),
        };
        Ok(Self {
            width,
            height,
            model,
        })
    }

    /// A pinhole camera.
    pub fn pinhole(width: u32, height: u32, intrinsics: Intrinsics) -> Result<Self, IoError> {
        Self::new(width, height, intrinsics, Distortion::None)
    }

    /// Image width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Image height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The distortion parameters.
    pub fn distortion(&self) -> Distortion {
        match &self.model {
            Model::Pinhole(_) => Distortion::None,
            Model::RadialTangential(m) => {
                let [k1, k2, p1, p2, k3] = m.coefficients();
                Distortion::RadialTangential { k1, k2, p1, p2, k3 }
            }
            Model::KannalaBrandt(m) => {
                let [k1, k2, k3, k4] = m.coefficients();
                Distortion::KannalaBrandt { k1, k2, k3, k4 }
            }
            Model::VamrRadial(m) => {
                let [k1, k2] = m.coefficients();
                Distortion::VamrRadial { k1, k2 }
            }
        }
    }

    /// Whether the model has any distortion.
    pub fn is_distorted(&self) -> bool {
        !matches!(self.model, Model::Pinhole(_))
    }

    /// Whether a pixel lies inside the image (pixel-centre convention, borders included).
    pub fn contains(&self, px: &Point2<f64>) -> bool {
        px.x >= -0.5
            && px.y >= -0.5
            && px.x <= self.width as f64 - 0.5
            && px.y <= self.height as f64 - 0.5
    }

    /// A one-line description, e.g. `pinhole fx 331.37 fy 369.568 cx 320 cy 240`.
    pub fn describe(&self) -> String {
        let k = self.intrinsics();
        let name = match self.model {
            Model::Pinhole(_) => "pinhole",
            Model::RadialTangential(_) => "radial-tangential",
            Model::KannalaBrandt(_) => "kannala-brandt",
            Model::VamrRadial(_) => "vamr-radial",
        };
        let mut s = format!("{name} fx {} fy {} cx {} cy {}", k.fx, k.fy, k.cx, k.cy);
        match self.distortion() {
            Distortion::None => {}
            Distortion::RadialTangential { k1, k2, p1, p2, k3 } => {
                s += &format!(" k1 {k1} k2 {k2} p1 {p1} p2 {p2} k3 {k3}")
            }
            Distortion::KannalaBrandt { k1, k2, k3, k4 } => {
                s += &format!(" k1 {k1} k2 {k2} k3 {k3} k4 {k4}")
            }
            Distortion::VamrRadial { k1, k2 } => s += &format!(" k1 {k1} k2 {k2}"),
        }
        s
    }

    fn model(&self) -> &dyn CameraModel {
        match &self.model {
            Model::Pinhole(m) => m,
            Model::RadialTangential(m) => m,
            Model::KannalaBrandt(m) => m,
            Model::VamrRadial(m) => m,
        }
    }
}

impl CameraModel for Camera {
    fn project_with_jacobian(&self, p: &Point3<f64>) -> Option<(Point2<f64>, Matrix2x3<f64>)> {
        self.model().project_with_jacobian(p)
    }

    fn project(&self, p: &Point3<f64>) -> Option<Point2<f64>> {
        self.model().project(p)
    }

    fn unproject(&self, pixel: &Point2<f64>) -> Option<UnitVector3<f64>> {
        self.model().unproject(pixel)
    }

    fn intrinsics(&self) -> Intrinsics {
        self.model().intrinsics()
    }
}

/// Checks distortion coefficients for finiteness.
pub(crate) fn check_coefficients(name: &str, c: &[f64]) -> Result<(), IoError> {
    if c.iter().any(|v| !v.is_finite()) {
        return Err(IoError::InvalidCamera(format!(
            "{name} coefficients must be finite, got {c:?}"
        )));
    }
    Ok(())
}

/// The largest radius (up to `limit`) over which `r ↦ r · f(r)` keeps increasing, scanned in
/// `steps` steps: beyond it the distortion folds back and has no unique inverse.
pub(crate) fn monotonic_limit(limit: f64, steps: usize, g: impl Fn(f64) -> f64) -> f64 {
    let mut prev = g(0.0);
    for i in 1..=steps {
        let r = limit * i as f64 / steps as f64;
        let v = g(r);
        if !(v > prev) {
            // Stay one step inside the fold.
            return limit * (i.saturating_sub(1)) as f64 / steps as f64;
        }
        prev = v;
    }
    limit
}

/// `∂(x/z, y/z) / ∂(x, y, z)`.
pub(crate) fn perspective_jacobian(p: &Point3<f64>) -> Matrix2x3<f64> {
    let iz = 1.0 / p.z;
    Matrix2x3::new(iz, 0.0, -p.x * iz * iz, 0.0, iz, -p.y * iz * iz)
}

/// Bearing of normalised coordinates `(x, y, 1)`.
pub(crate) fn bearing(m: &Vector2<f64>) -> UnitVector3<f64> {
    UnitVector3::new_normalize(nalgebra::Vector3::new(m.x, m.y, 1.0))
}

#[cfg(test)]
mod tests;

/// Every camera model serves the geometry crate's refinements.
impl monocle_geometry::Projector for Camera {
    fn project_with_jacobian(&self, p: &Point3<f64>) -> Option<(Point2<f64>, Matrix2x3<f64>)> {
        CameraModel::project_with_jacobian(self, p)
    }
}
