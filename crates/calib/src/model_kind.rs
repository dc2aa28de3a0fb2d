//! The camera models a calibration fits, by name.

use crate::CalibError;

/// The camera models a calibration can fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CameraModelKind {
    /// No distortion.
    Pinhole,
    /// Plumb bob: k1, k2, p1, p2 and, with [`CalibOptions::fit_k3`], k3.
    RadialTangential,
    /// Kannala–Brandt / OpenCV fisheye: k1..k4.
    Fisheye,
    /// The VAMR course's radial model: k1, k2 on pixel radii.
    VamrRadial,
}

impl CameraModelKind {
    /// Number of distortion coefficients.
    pub fn distortion_len(self) -> usize {
        match self {
            CameraModelKind::Pinhole => 0,
            CameraModelKind::RadialTangential => 5,
            CameraModelKind::Fisheye => 4,
            CameraModelKind::VamrRadial => 2,
        }
    }

    /// Parses `pinhole`, `radial-tangential` (`radtan`, `plumb-bob`), `fisheye`
    /// (`kannala-brandt`, `equidistant`) or `vamr-radial`.
    pub fn parse(text: &str) -> Result<CameraModelKind, CalibError> {
        Ok(match text.trim().to_ascii_lowercase().as_str() {
            "pinhole" => CameraModelKind::Pinhole,
            "radial-tangential" | "radtan" | "plumb-bob" | "plumb_bob" => CameraModelKind::RadialTangential,
            "fisheye" | "kannala-brandt" | "equidistant" => CameraModelKind::Fisheye,
            "vamr-radial" | "vamr" => CameraModelKind::VamrRadial,
            other => {
                return Err(CalibError::Invalid(format!(
                    "camera model `{other}`: expected pinhole, radial-tangential, fisheye or vamr-radial"
                )))
            }
        })
    }
}
