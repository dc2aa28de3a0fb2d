//! What a state's step works with on one frame.

use image::GrayImage;
use rand_chacha::ChaCha8Rng;

use crate::backend::Backend;
use crate::config::PipelineConfig;
use crate::frame::StageTimes;
use crate::frontend::Frontend;

/// The stages, the configuration and the frame, lent to one step.
#[derive(Debug)]
pub(crate) struct Step<'a> {
    pub config: &'a PipelineConfig,
    pub frontend: &'a mut Frontend,
    pub backend: &'a mut Backend,
    /// Every random choice draws from it.
    pub rng: &'a mut ChaCha8Rng,
    /// Index of the frame.
    pub index: usize,
    /// The frame, equalised (detection runs on it).
    pub image: &'a GrayImage,
    pub times: &'a mut StageTimes,
}
