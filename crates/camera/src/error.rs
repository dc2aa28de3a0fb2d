/// Camera parameters that define no usable camera.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("invalid camera: {0}")]
pub struct CameraError(pub String);
