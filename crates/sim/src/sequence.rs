use std::ops::Range;
use std::path::Path;
use std::str::FromStr;

use image::GrayImage;
use monocle_camera::{Camera, CameraError, Distortion, Intrinsics};
use monocle_datasets::{Dataset, Frame, Layout};
use monocle_geometry::WorldFromCamera;
use monocle_io::{IoError, Timestamp};
use rand::SeedableRng;

use crate::motion::{trajectory, Motion};
use crate::render::Renderer;
use crate::scene::Scene;

/// Camera models the simulator renders through, with fixed, realistic coefficients.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CameraPreset {
    /// Ideal pinhole, focal length 0.75 × width.
    Pinhole,
    /// Radial-tangential barrel distortion (k1 −0.25, k2 0.06, p1 1e-4, p2 −1e-4).
    RadialTangential,
    /// Kannala–Brandt fisheye, focal length width / 3.2 (about 220° diagonal field of view).
    Fisheye,
    /// The VAMR radial model (k1 −8e-7 px⁻², k2 1e-12 px⁻⁴).
    VamrRadial,
}

impl CameraPreset {
    /// Every preset.
    pub const ALL: [CameraPreset; 4] = [
        CameraPreset::Pinhole,
        CameraPreset::RadialTangential,
        CameraPreset::Fisheye,
        CameraPreset::VamrRadial,
    ];

    /// The name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            CameraPreset::Pinhole => "pinhole",
            CameraPreset::RadialTangential => "radial-tangential",
            CameraPreset::Fisheye => "fisheye",
            CameraPreset::VamrRadial => "vamr-radial",
        }
    }

    /// The camera of this preset at the given size.
    pub fn camera(self, width: u32, height: u32) -> Result<Camera, CameraError> {
        let (cx, cy) = ((width as f64 - 1.0) / 2.0, (height as f64 - 1.0) / 2.0);
        let f = 0.75 * width as f64;
        let k = Intrinsics::new(f, f, cx, cy)?;
        match self {
            CameraPreset::Pinhole => Camera::pinhole(width, height, k),
            CameraPreset::RadialTangential => Camera::new(
                width,
                height,
                k,
                Distortion::RadialTangential {
                    k1: -0.25,
                    k2: 0.06,
                    p1: 1e-4,
                    p2: -1e-4,
                    k3: 0.0,
                },
            ),
            CameraPreset::Fisheye => {
                let f = width as f64 / 3.2;
                Camera::new(
                    width,
                    height,
                    Intrinsics::new(f, f, cx, cy)?,
                    Distortion::KannalaBrandt {
                        k1: 0.02,
                        k2: -0.005,
                        k3: 0.001,
                        k4: 0.0,
                    },
                )
            }
            CameraPreset::VamrRadial => Camera::new(
                width,
                height,
                k,
                Distortion::VamrRadial {
                    k1: -8e-7,
                    k2: 1e-12,
                },
            ),
        }
    }
}

impl FromStr for CameraPreset {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        crate::motion::parse_named(s, &CameraPreset::ALL, |c| c.name(), "camera")
    }
}

/// What to render.
#[derive(Debug, Clone, PartialEq)]
pub struct SimConfig {
    /// The camera motion.
    pub motion: Motion,
    /// Number of frames.
    pub frames: usize,
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// The camera model.
    pub camera: CameraPreset,
    /// Standard deviation of the Gaussian pixel noise, in grey levels.
    pub noise_sigma: f64,
    /// Seed of the scene, the shake and the noise.
    pub seed: u64,
    /// Frame rate (Hz), for the timestamps.
    pub fps: f64,
    /// Frames rendered black (a covered lens, a tunnel's dark stretch): exactly 0 everywhere,
    /// with no noise. The camera keeps moving: the ground truth goes on through them.
    pub blackout: Option<Range<usize>>,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            motion: Motion::Forward,
            frames: 200,
            width: 640,
            height: 480,
            camera: CameraPreset::Pinhole,
            noise_sigma: 1.0,
            seed: 0,
            fps: 10.0,
            blackout: None,
        }
    }
}

/// Errors of the simulator.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A config that renders nothing sensible.
    #[error("invalid simulation config: {0}")]
    InvalidConfig(String),
    /// Writing the sequence failed.
    #[error(transparent)]
    Io(#[from] IoError),
    /// The camera preset at this size defines no camera.
    #[error(transparent)]
    Camera(#[from] CameraError),
}

/// A rendered sequence: camera, exact poses, scene. Frames are rendered on demand.
#[derive(Debug)]
pub struct SimSequence {
    config: SimConfig,
    camera: Camera,
    poses: Vec<WorldFromCamera>,
    timestamps: Vec<Timestamp>,
    scene: Scene,
    renderer: Renderer,
}

impl SimSequence {
    /// Builds the trajectory and scene of `config`.
    pub fn new(config: &SimConfig) -> Result<Self, SimError> {
        if config.frames == 0 {
            return Err(SimError::InvalidConfig("frames must be at least 1".into()));
        }
        if config.width < 16 || config.height < 16 || config.width > 8192 || config.height > 8192 {
            return Err(SimError::InvalidConfig(format!(
                "image size {}x{} is outside 16..=8192",
                config.width, config.height
            )));
        }
        if !(config.noise_sigma.is_finite() && config.noise_sigma >= 0.0) {
            return Err(SimError::InvalidConfig(format!(
                "noise must be finite and ≥ 0, got {}",
                config.noise_sigma
            )));
        }
        if !(config.fps.is_finite() && config.fps > 0.0) {
            return Err(SimError::InvalidConfig(format!(
                "fps must be positive, got {}",
                config.fps
            )));
        }
        if let Some(b) = &config.blackout {
            if b.start >= b.end || b.end > config.frames {
                return Err(SimError::InvalidConfig(format!(
                    "blackout {}..{} is not a non-empty range of the {} frames",
                    b.start, b.end, config.frames
                )));
            }
        }
        let camera = config.camera.camera(config.width, config.height)?;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(config.seed);
        let poses = trajectory(config.motion, config.frames, &mut rng);
        let path: Vec<_> = poses.iter().map(|p| p.centre()).collect();
        let scene = Scene::around_path(&mut rng, &path, 1.5, 3.0);
        let renderer = Renderer::new(&camera);
        let timestamps = (0..config.frames)
            .map(|i| {
                Timestamp::from_seconds(i as f64 / config.fps).ok_or_else(|| {
                    SimError::InvalidConfig(format!("fps {} gives infinite times", config.fps))
                })
            })
            .collect::<Result<_, _>>()?;
        Ok(Self {
            config: config.clone(),
            camera,
            poses,
            timestamps,
            scene,
            renderer,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &SimConfig {
        &self.config
    }

    /// The exact camera-to-world poses.
    pub fn poses(&self) -> &[WorldFromCamera] {
        &self.poses
    }

    /// The scene.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// Renders frame `index`.
    pub fn render(&self, index: usize) -> Result<GrayImage, IoError> {
        let pose = self.poses.get(index).ok_or(IoError::FrameIndex {
            index,
            len: self.poses.len(),
        })?;
        if self
            .config
            .blackout
            .as_ref()
            .is_some_and(|b| b.contains(&index))
        {
            return Ok(GrayImage::new(self.config.width, self.config.height));
        }
        Ok(self.renderer.render(
            &self.scene,
            pose,
            self.config.noise_sigma,
            self.config.seed,
            index,
        ))
    }

    /// Writes the image-folder layout ([`monocle_datasets::write_image_folder`]):
    /// `images/NNNNNN.png`, `K.txt`, `poses.txt` (KITTI, camera-to-world), `times.txt` and,
    /// for distorted cameras, `camera.toml`.
    pub fn write_dataset(&self, dir: &Path) -> Result<(), SimError> {
        self.write_dataset_with_progress(dir, |_| {})
    }

    /// As [`Self::write_dataset`], calling `progress(frames written)` along the way.
    pub fn write_dataset_with_progress(
        &self,
        dir: &Path,
        progress: impl Fn(usize) + Sync,
    ) -> Result<(), SimError> {
        Ok(monocle_datasets::write_image_folder(self, dir, progress)?)
    }
}

impl Dataset for SimSequence {
    fn layout(&self) -> Layout {
        Layout::Synthetic
    }
    fn len(&self) -> usize {
        self.poses.len()
    }
    fn camera(&self) -> &Camera {
        &self.camera
    }
    fn timestamps(&self) -> &[Timestamp] {
        &self.timestamps
    }
    fn has_timestamps(&self) -> bool {
        true
    }
    fn ground_truth(&self) -> Option<&[WorldFromCamera]> {
        Some(&self.poses)
    }
    fn frame(&self, index: usize) -> Result<Frame, IoError> {
        Ok(Frame {
            index,
            timestamp: self.timestamps[index.min(self.timestamps.len() - 1)].clone(),
            image: self.render(index)?,
        })
    }
    fn frame_name(&self, index: usize) -> String {
        format!("synthetic {} frame {index}", self.config.motion)
    }
}
