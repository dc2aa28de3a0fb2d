//! [`Camera`]: an image size and one of the models, chosen at run time from a [`Distortion`].

use nalgebra::{Matrix2x3, Point2, Point3, UnitVector3};
use serde::{Deserialize, Serialize};

use crate::{
    CameraError, CameraModel, Fov, Intrinsics, KannalaBrandt, Pinhole, RadialTangential, VamrRadial,
};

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
    /// The FOV (arctan) model of DSO and the TUM mono VO dataset.
    Fov {
        /// The field-of-view parameter ω (radians).
        omega: f64,
    },
}

/// The models a [`Camera`] can hold.
#[derive(Debug, Clone, PartialEq)]
enum Model {
    Pinhole(Pinhole),
    RadialTangential(RadialTangential),
    KannalaBrandt(KannalaBrandt),
    VamrRadial(VamrRadial),
    Fov(Fov),
}

/// The narrowest field of view a camera may have across either axis, degrees (a 1000 mm lens
/// on a full-frame sensor sees about 2°).
pub const MIN_FIELD_OF_VIEW_DEG: f64 = 0.5;

/// How far off its axis a perspective model (pinhole, radial-tangential, VAMR radial) may see
/// at the image's edges, degrees: it sees only ahead, and a real lens of this kind far less.
pub const MAX_PERSPECTIVE_HALF_ANGLE_DEG: f64 = 89.0;

/// The share of an image a camera model must give bearings for (see `Camera::new`).
pub const MIN_COVERED_FRACTION: f64 = 0.9;

/// A calibrated camera: an image size and one of the models.
#[derive(Debug, Clone, PartialEq)]
pub struct Camera {
    width: u32,
    height: u32,
    model: Model,
}

impl Camera {
    /// A camera of the given size, intrinsics and distortion. Rejects non-finite coefficients,
    /// a principal point outside the image, a distortion that folds back over more than a
    /// tenth of the image (the coefficients describe no lens there, as radial-tangential
    /// `k1 = -1.5` on a normal field of view; pixels beyond a fold in the far corners have no
    /// bearing), and a field of view no lens has.
    pub fn new(
        width: u32,
        height: u32,
        intrinsics: Intrinsics,
        distortion: Distortion,
    ) -> Result<Self, CameraError> {
        if width == 0 || height == 0 {
            return Err(CameraError(format!(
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
            Distortion::Fov { omega } => Model::Fov(Fov::new(k, omega)?),
        };
        let camera = Self {
            width,
            height,
            model,
        };
        camera.check_covers_image()?;
        Ok(camera)
    }

    /// The principal point lies in the image, and the model gives a bearing to at least
    /// [`MIN_COVERED_FRACTION`] of it. A distortion polynomial fitted to a wide lens (OpenCV's
    /// `calibrateCamera` with k3) often folds back in the image's far corners, where no board
    /// was seen: those pixels have no bearing and are not used, as a mask's black pixels.
    /// Folding back over more of the image describes no lens (radial-tangential `k1 = -1.5`
    /// on a normal field of view leaves a quarter of it).
    fn check_covers_image(&self) -> Result<(), CameraError> {
        let k = self.intrinsics();
        if !self.contains(&Point2::new(k.cx, k.cy)) {
            return Err(CameraError(format!(
                "principal point ({}, {}) lies outside the {}x{} image",
                k.cx, k.cy, self.width, self.height
            )));
        }
        let covered = self.covered_fraction();
        if covered < MIN_COVERED_FRACTION {
            return Err(CameraError(format!(
                "the distortion of '{}' folds back inside the {}x{} image: only {:.0} % of its pixels have a unique bearing (at least {:.0} % must), so the coefficients describe no lens over this image",
                self.describe(),
                self.width,
                self.height,
                100.0 * covered,
                100.0 * MIN_COVERED_FRACTION
            )));
        }
        self.check_field_of_view()
    }

    /// The share of the image whose pixels have a bearing, sampled on a grid of 48 x 36
    /// points spanning it edge to edge.
    pub fn covered_fraction(&self) -> f64 {
        const NX: usize = 48;
        const NY: usize = 36;
        let (w, h) = (self.width as f64, self.height as f64);
        let mut covered = 0;
        for j in 0..NY {
            for i in 0..NX {
                let x = -0.5 + w * i as f64 / (NX - 1) as f64;
                let y = -0.5 + h * j as f64 / (NY - 1) as f64;
                covered += usize::from(self.unproject(&Point2::new(x, y)).is_some());
            }
        }
        covered as f64 / (NX * NY) as f64
    }

    /// The field of view is one a lens can have: at least [`MIN_FIELD_OF_VIEW_DEG`] across
    /// each axis (a focal length of 1e300 pixels, or `k1 = 1e9`, squeeze the whole image into
    /// a pinprick of bearings), and for the perspective models (which see only ahead) less
    /// than [`MAX_PERSPECTIVE_HALF_ANGLE_DEG`] from the axis at the image's edges (a focal
    /// length of 1e-12 pixels spreads it over the whole half-space).
    fn check_field_of_view(&self) -> Result<(), CameraError> {
        let k = self.intrinsics();
        let (w, h) = (self.width as f64 - 0.5, self.height as f64 - 0.5);
        // The angle off the axis at the edge pixel (x, y), or at the outermost pixel with a
        // bearing on the way from it to the principal point.
        let off_axis = |x: f64, y: f64| {
            (0..=64)
                .find_map(|i| {
                    let t = 1.0 - i as f64 / 64.0;
                    let p = Point2::new(k.cx + t * (x - k.cx), k.cy + t * (y - k.cy));
                    self.unproject(&p)
                })
                .map(|r| r.xy().norm().atan2(r.z).to_degrees())
                .unwrap_or(f64::NAN)
        };
        let edges = [
            ("across", off_axis(-0.5, k.cy), off_axis(w, k.cy)),
            ("down", off_axis(k.cx, -0.5), off_axis(k.cx, h)),
        ];
        let perspective = !matches!(self.model, Model::KannalaBrandt(_) | Model::Fov(_));
        for (axis, a, b) in edges {
            if !(a + b >= MIN_FIELD_OF_VIEW_DEG) {
                return Err(CameraError(format!(
                    "'{}' sees {:.2e}° {axis} the {}x{} image, less than any lens ({MIN_FIELD_OF_VIEW_DEG}°): check the focal length and the distortion's coefficients",
                    self.describe(),
                    a + b,
                    self.width,
                    self.height
                )));
            }
            let widest = a.max(b);
            if perspective && !(widest < MAX_PERSPECTIVE_HALF_ANGLE_DEG) {
                return Err(CameraError(format!(
                    "'{}' sees {widest:.3}° off its axis at the {axis} edge of the {}x{} image: a perspective model sees less than {MAX_PERSPECTIVE_HALF_ANGLE_DEG}° (check the focal length; a fisheye lens wants the kannala-brandt model)",
                    self.describe(),
                    self.width,
                    self.height
                )));
            }
        }
        Ok(())
    }

    /// A pinhole camera.
    pub fn pinhole(width: u32, height: u32, intrinsics: Intrinsics) -> Result<Self, CameraError> {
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
            Model::Fov(m) => Distortion::Fov { omega: m.omega() },
        }
    }

    /// Pixels per radian at the image's centre: the mean focal length, which turns pixel
    /// thresholds into thresholds on bearings.
    pub fn mean_focal(&self) -> f64 {
        self.intrinsics().mean_focal()
    }

    /// The radial coefficient k1 of a pinhole (0) or radial-tangential camera, the models
    /// whose k1 a calibration may re-estimate alone; `None` for the others.
    pub fn radial_k1(&self) -> Option<f64> {
        match self.distortion() {
            Distortion::None => Some(0.0),
            Distortion::RadialTangential { k1, .. } => Some(k1),
            _ => None,
        }
    }

    /// This camera with its radial k1 replaced (a pinhole camera becomes radial-tangential,
    /// unless `k1` is 0); `None` for the models [`Self::radial_k1`] does not know.
    pub fn with_radial_k1(&self, k1: f64) -> Option<Camera> {
        let (k2, p1, p2, k3) = match self.distortion() {
            Distortion::None if k1 == 0.0 => return Some(self.clone()),
            Distortion::None => (0.0, 0.0, 0.0, 0.0),
            Distortion::RadialTangential { k2, p1, p2, k3, .. } => (k2, p1, p2, k3),
            _ => return None,
        };
        let distortion = Distortion::RadialTangential { k1, k2, p1, p2, k3 };
        Camera::new(self.width, self.height, self.intrinsics(), distortion).ok()
    }

    /// Pixels the image's farthest corner moves per unit of k1: `f r³` at the corner's
    /// normalised radius r.
    pub fn corner_pixels_per_k1(&self) -> f64 {
        let k = self.intrinsics();
        let (w, h) = (self.width as f64 - 1.0, self.height as f64 - 1.0);
        let x = k.cx.max(w - k.cx) / k.fx;
        let y = k.cy.max(h - k.cy) / k.fy;
        k.mean_focal() * (x * x + y * y).powf(1.5)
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

    /// The size and [`Self::describe`]: two cameras with the same are the same camera (the
    /// numbers are printed exactly), as a saved map compares them.
    pub fn identity(&self) -> String {
        format!("{}x{} {}", self.width(), self.height(), self.describe())
    }

    /// A one-line description, e.g. `pinhole fx 331.37 fy 369.568 cx 320 cy 240`.
    pub fn describe(&self) -> String {
        let k = self.intrinsics();
        let name = match self.model {
            Model::Pinhole(_) => "pinhole",
            Model::RadialTangential(_) => "radial-tangential",
            Model::KannalaBrandt(_) => "kannala-brandt",
            Model::VamrRadial(_) => "vamr-radial",
            Model::Fov(_) => "fov",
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
            Distortion::Fov { omega } => s += &format!(" omega {omega}"),
        }
        s
    }

    fn model(&self) -> &dyn CameraModel {
        match &self.model {
            Model::Pinhole(m) => m,
            Model::RadialTangential(m) => m,
            Model::KannalaBrandt(m) => m,
            Model::VamrRadial(m) => m,
            Model::Fov(m) => m,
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
