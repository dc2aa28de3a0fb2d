//! The pipeline's memory: at every keyframe, a descriptor at each track and the landmark it
//! observes, handed to the loop closer (`monocle_map`), which may find a loop and correct the
//! trajectory. It reads the frontend's tracks and the backend's map; it changes neither.

use image::GrayImage;
use monocle_features::smooth::{gaussian_blur_into, SmoothWorkspace};
use monocle_features::{describe_into, BriefPattern, Descriptor};
use monocle_map::{
    FrameCorners, KeyframeObservation, LoopCloser, LoopEvent, Relocalisation, SavedMap,
};
use nalgebra::Point3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::backend::Backend;
use crate::config::PipelineConfig;
use crate::frontend::{Frontend, CANDIDATE};

/// The pyramid level descriptors are taken on: half size, already smoothed by the pyramid's
/// binomial filter (σ = 1 full-image pixel), so it costs nothing to prepare, and each 31x31
/// patch spans 62 full-image pixels.
const DESCRIPTOR_LEVEL: usize = 1;
/// Without that level (a one-level pyramid), the full image smoothed with this σ (pixels),
/// as BRIEF's paper does.
const DESCRIPTOR_SIGMA: f32 = 2.0;

/// Descriptors per keyframe at most, spread evenly over its landmark tracks: enough to
/// recognise and verify a place, few enough that matching two keyframes stays cheap.
const MAX_DESCRIPTORS: usize = 600;

/// Kept apart from the odometry's generator, so that looking for loops leaves the
/// odometry's random choices (and so its poses) as they are without it.
const SEED_SALT: u64 = 0x6c6f_6f70; // "loop"

#[derive(Debug)]
pub(crate) struct Memory {
    /// The loop closer, which the pipeline asks for corrections, loops and maps.
    pub closer: LoopCloser,
    rng: ChaCha8Rng,
    pattern: BriefPattern,
    smooth_ws: SmoothWorkspace,
    smoothed: GrayImage,
    chosen: Vec<usize>,
    pixels: Vec<(f32, f32)>,
    descriptors: Vec<Option<Descriptor>>,
    /// A keyframe whose look-up waits for its adjustment to land at the start of the next
    /// frame, with its image if the pyramid has no descriptor level.
    deferred: Option<(usize, Option<GrayImage>)>,
}

impl Memory {
    /// The memory of `config`, starting from `map` if given; `None` when loop closure is off.
    pub fn new(config: &PipelineConfig, map: Option<&SavedMap>) -> Option<Self> {
        let params = config.loop_closure.params(config.ba.window);
        config.loop_closure.enabled.then(|| Self {
            closer: map.map_or_else(
                || LoopCloser::new(params),
                |m| LoopCloser::with_map(params, m),
            ),
            rng: ChaCha8Rng::seed_from_u64(config.seed ^ SEED_SALT),
            pattern: BriefPattern::standard(),
            smooth_ws: SmoothWorkspace::default(),
            smoothed: GrayImage::new(0, 0),
            chosen: Vec::new(),
            pixels: Vec::new(),
            descriptors: Vec::new(),
            deferred: None,
        })
    }

    /// Keyframe `index`, seen in `image` (the equalised frame) through `tracks`.
    pub fn keyframe(
        &mut self,
        index: usize,
        image: &GrayImage,
        frontend: &Frontend,
        backend: &Backend,
    ) -> Option<LoopEvent> {
        let tracks = frontend.tracks();
        self.describe(image, frontend, |i| tracks.landmark[i] != CANDIDATE);
        let camera_from_world = backend.poses()[index].inverse();
        let mut observation = KeyframeObservation {
            frame: index,
            ..Default::default()
        };
        for (d, &i) in self.descriptors.iter().zip(&self.chosen) {
            let Some(d) = d else { continue };
            let p: Point3<f64> = backend.landmarks()[tracks.landmark[i] as usize].position;
            observation.descriptors.push(*d);
            observation
                .points
                .push(Some(camera_from_world.transform_point(&p)));
            observation.landmarks.push(Some(tracks.landmark[i]));
        }
        observation.seen = (0..tracks.len())
            .filter(|&i| tracks.landmark[i] != CANDIDATE)
            .map(|i| (tracks.landmark[i], crate::support::pixel(tracks.px[i])))
            .collect();
        self.closer
            .add_keyframe(observation, backend.poses(), &mut self.rng)
    }

    /// Keyframe `index` (seen in `image`), looked up by [`Self::take_deferred`] at the start
    /// of the next frame, once the keyframe's adjustment has landed and before the next
    /// image replaces the pyramid: what [`Self::keyframe`] would find after the adjustment.
    pub fn defer(&mut self, index: usize, image: &GrayImage, frontend: &Frontend) {
        let copy = (!frontend.has_level(DESCRIPTOR_LEVEL)).then(|| image.clone());
        self.deferred = Some((index, copy));
    }

    /// The deferred keyframe's look-up ([`Self::defer`]), if one waits.
    pub fn take_deferred(&mut self, frontend: &Frontend, backend: &Backend) -> Option<LoopEvent> {
        let (index, image) = self.deferred.take()?;
        let image = image.unwrap_or_else(|| GrayImage::new(0, 0));
        self.keyframe(index, &image, frontend, backend)
    }

    /// After a loss of tracking, frame `index` (seen in `image`, its extrapolated pose the
    /// backend's last) posed against the places seen before it, through its tracks; with the
    /// inliers' landmarks given by track. The next keyframe is then linked to the place.
    pub fn relocalise(
        &mut self,
        index: usize,
        image: &GrayImage,
        frontend: &Frontend,
        backend: &Backend,
        config: &PipelineConfig,
    ) -> Option<Relocalisation> {
        let tracks = frontend.tracks();
        self.describe(image, frontend, |_| true);
        let (mut found, mut bearings, mut corners) = (Vec::new(), Vec::new(), Vec::new());
        for (d, &i) in self.descriptors.iter().zip(&self.chosen) {
            if let Some(d) = d {
                found.push(*d);
                bearings.push(tracks.bearing[i]);
                corners.push(i);
            }
        }
        let frame = FrameCorners {
            frame: index,
            descriptors: &found,
            bearings: &bearings,
            focal: backend.focal(),
        };
        let pnp = config.localisation.ransac();
        let mut r = self
            .closer
            .relocalise(&frame, &pnp, backend.poses(), &mut self.rng)?;
        // Per inlier, the track instead of the descriptor.
        for (corner, _) in &mut r.landmarks {
            *corner = corners[*corner];
        }
        Some(r)
    }

    /// Descriptors (in `self.descriptors`) at the tracks `select` keeps (in `self.chosen`),
    /// every k-th of them to stay within the budget, on the current frame `image`.
    fn describe(&mut self, image: &GrayImage, frontend: &Frontend, select: impl Fn(usize) -> bool) {
        let tracks = frontend.tracks();
        let scale = if frontend.level_gray(DESCRIPTOR_LEVEL, &mut self.smoothed) {
            1.0 / (1u32 << DESCRIPTOR_LEVEL) as f32
        } else {
            gaussian_blur_into(
                image,
                DESCRIPTOR_SIGMA,
                &mut self.smooth_ws,
                &mut self.smoothed,
            );
            1.0
        };
        let selected = (0..tracks.len()).filter(|&i| select(i));
        let stride = selected.clone().count().div_ceil(MAX_DESCRIPTORS).max(1);
        self.chosen.clear();
        self.chosen.extend(selected.step_by(stride));
        self.pixels.clear();
        self.pixels.extend(
            self.chosen
                .iter()
                .map(|&i| (tracks.px[i][0] * scale, tracks.px[i][1] * scale)),
        );
        describe_into(
            &self.smoothed,
            &self.pixels,
            &self.pattern,
            &mut self.descriptors,
        );
    }
}
