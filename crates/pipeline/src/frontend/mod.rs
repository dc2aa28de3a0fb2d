//! The frontend: image preparation (equalisation, pyramid), KLT of every track, corner
//! detection, and the track store. It turns each frame into observations, one per live
//! track (pixel and bearing, keyed by track id), and knows nothing of poses beyond the
//! prediction it is handed.

mod mask;
mod tracks;

use std::borrow::Cow;

use image::GrayImage;
use monocle_camera::Camera;
use monocle_features::detect::{Corner, DetectError, DetectWorkspace};
use monocle_features::{GridParams, Response, ResponseParams};
use monocle_tracking::affine::{self, AffineParams, AffineScratch, Alignment};
use monocle_tracking::{KltParams, Level, Pyramid, Track, TrackError, TrackStatus};
use rayon::prelude::*;

pub(crate) use mask::binary_mask;
pub(crate) use tracks::{TrackChanges, Tracks, CANDIDATE};

use crate::config::{Equalize, FeatureConfig, PipelineConfig, Realign};
use crate::support::{bearing, pixel};

/// Where KLT starts each track in the new frame.
pub(crate) enum Prediction<'a> {
    /// Where it was: no motion model yet (the bootstrap).
    Stationary,
    /// Keypoints where the predicted pose projects their landmark (the function gives the
    /// pixel of a landmark, `None` when it does not project into the image: the keypoint then
    /// starts where it was); candidates continue their last image motion.
    Keypoints(&'a dyn Fn(u32) -> Option<[f32; 2]>),
}

/// Whether `mask` lets a track be at `px` (its nearest pixel is white; no mask: anywhere).
fn usable(mask: Option<&GrayImage>, px: [f32; 2]) -> bool {
    let Some(m) = mask else {
        return true;
    };
    let (x, y) = (px[0].round(), px[1].round());
    x >= 0.0
        && y >= 0.0
        && (x as u32) < m.width()
        && (y as u32) < m.height()
        && m.get_pixel(x as u32, y as u32)[0] != 0
}

/// Image preparation, tracking and detection, with the track store.
#[derive(Debug)]
pub(crate) struct Frontend {
    camera: Camera,
    /// Where corners and tracks may be: 255 used, 0 never (`None`: everywhere).
    mask: Option<GrayImage>,
    features: FeatureConfig,
    klt: KltParams,
    /// The detector's parameters at `detection_level`'s scale.
    grid: GridParams,
    /// The pyramid level corners are detected on.
    detection_level: usize,
    /// `mask` at `detection_level`'s size (level 0: unused).
    detection_mask: Option<GrayImage>,
    levels: usize,
    previous: Pyramid,
    current: Pyramid,
    tracks: Tracks,
    realign: RealignSettings,
    alignments: Vec<Option<Alignment>>,
    next_id: u64,
    // Per-frame scratch, reused.
    detect_ws: DetectWorkspace,
    /// The detection level as 8-bit grey, and the tracks' pixels at its scale.
    detection_image: GrayImage,
    detection_existing: Vec<[f32; 2]>,
    corners: Vec<Corner>,
    klt_out: Vec<Track>,
    guesses: Vec<[f32; 2]>,
    kept: Vec<bool>,
}

impl Frontend {
    pub fn new(camera: &Camera, config: &PipelineConfig, mask: Option<GrayImage>) -> Self {
        let f = &config.features;
        let level = f.detection_level as usize;
        let scale = (1u32 << level) as f32;
        let grid = GridParams {
            rows: f.rows,
            cols: f.cols,
            per_cell: f.per_cell,
            nms_radius: f.nms_radius / scale,
            min_quality: f.min_quality,
            min_distance: f.min_distance / scale,
            response: ResponseParams {
                response: Response::Harris { kappa: f.kappa },
                smoothing: monocle_tracking::remaining_sigma(f.smoothing, level),
                ..ResponseParams::default()
            },
            ..GridParams::default()
        };
        let detection_mask = match (&mask, level) {
            (Some(m), l) if l > 0 => Some(subsample_mask(m, l)),
            _ => None,
        };
        Self {
            camera: camera.clone(),
            mask,
            features: f.clone(),
            klt: config.tracking.klt(),
            grid,
            detection_level: level,
            detection_mask,
            levels: config.tracking.levels as usize,
            previous: Pyramid::default(),
            current: Pyramid::default(),
            tracks: Tracks {
                patch_len: if config.tracking.realign != Realign::Off {
                    affine::patch_len(config.tracking.window)
                } else {
                    0
                },
                ..Tracks::default()
            },
            realign: RealignSettings {
                scope: config.tracking.realign,
                params: AffineParams {
                    window: config.tracking.window,
                    epsilon: config.tracking.realign_epsilon,
                    ..AffineParams::default()
                },
                max_shift: config.tracking.realign_max_shift,
                min_correlation: config.tracking.realign_min_correlation,
            },
            alignments: Vec::new(),
            next_id: 0,
            detect_ws: DetectWorkspace::default(),
            detection_image: GrayImage::default(),
            detection_existing: Vec::new(),
            corners: Vec::new(),
            klt_out: Vec::new(),
            guesses: Vec::new(),
            kept: Vec::new(),
        }
    }

    /// Equalises a new frame and builds its pyramid (the last frame's becomes the previous
    /// one); returns the equalised image, on which detection runs.
    pub fn prepare<'a>(&mut self, image: &'a GrayImage) -> Cow<'a, GrayImage> {
        std::mem::swap(&mut self.previous, &mut self.current);
        let f = &self.features;
        let image = match f.equalize {
            Equalize::None => Cow::Borrowed(image),
            Equalize::Global => Cow::Owned(monocle_features::equalize::equalize_histogram(image)),
            Equalize::Clahe => Cow::Owned(monocle_features::equalize::clahe(
                image,
                f.clahe_tiles,
                f.clahe_tiles,
                f.clahe_clip_limit,
            )),
        };
        self.current.rebuild(&image, self.levels);
        image
    }

    /// Level `level` of the current frame's pyramid as 8-bit grey into `out`; `false` (and
    /// `out` untouched) when the pyramid has no such level.
    pub fn level_gray(&self, level: usize, out: &mut GrayImage) -> bool {
        match self.current.levels().get(level) {
            Some(l) => {
                l.to_gray_into(out);
                true
            }
            None => false,
        }
    }

    /// Whether the current frame's pyramid has level `level`.
    pub fn has_level(&self, level: usize) -> bool {
        level < self.current.levels().len()
    }

    /// The pyramid of an image prepared earlier, as [`Self::prepare`] builds it.
    pub fn pyramid_of(&self, image: &GrayImage) -> Pyramid {
        Pyramid::new(image, self.levels)
    }

    /// The camera model the bearings are taken through.
    pub fn camera(&self) -> &Camera {
        &self.camera
    }

    /// Replaces the camera model (self-calibration changed it): every track's bearings are
    /// taken again from its pixels.
    pub fn set_camera(&mut self, camera: Camera) {
        self.camera = camera;
        let t = &mut self.tracks;
        for i in 0..t.len() {
            if let Some(b) = bearing(&self.camera, &pixel(t.px[i])) {
                t.bearing[i] = b;
            }
            if let Some(b) = bearing(&self.camera, &pixel(t.first_px[i])) {
                t.first_bearing[i] = b;
            }
        }
    }

    /// The KLT settings of every track.
    pub fn klt(&self) -> &KltParams {
        &self.klt
    }

    /// The observations of the current frame: every live track.
    pub fn tracks(&self) -> &Tracks {
        &self.tracks
    }

    /// One KLT step of every track from the previous frame into this one. A track is kept
    /// when KLT tracks it and the camera model covers its new pixel; [`Self::kept`] says
    /// which. Returns the number of tracks; on an error every track is lost.
    pub fn track(&mut self, prediction: Prediction) -> Result<usize, TrackError> {
        let guesses = match prediction {
            Prediction::Stationary => None,
            Prediction::Keypoints(project) => {
                self.guesses.clear();
                let t = &self.tracks;
                for i in 0..t.len() {
                    let prev = t.px[i];
                    let guess = if t.landmark[i] == CANDIDATE {
                        let f = t.flow[i];
                        [prev[0] + f[0], prev[1] + f[1]]
                    } else {
                        project(t.landmark[i]).unwrap_or(prev)
                    };
                    self.guesses.push(guess);
                }
                Some(self.guesses.as_slice())
            }
        };
        let outcome = monocle_tracking::track_into(
            &self.previous,
            &self.current,
            &self.tracks.px,
            guesses,
            &self.klt,
            &mut self.klt_out,
        );
        self.kept.clear();
        self.kept.resize(self.tracks.len(), false);
        if let Err(e) = outcome {
            self.tracks.clear();
            return Err(e);
        }
        let t = &mut self.tracks;
        for (i, out) in self.klt_out.iter().enumerate() {
            if out.status != TrackStatus::Tracked || !usable(self.mask.as_ref(), out.position) {
                continue;
            }
            if let Some(b) = bearing(&self.camera, &pixel(out.position)) {
                let old = t.px[i];
                t.flow[i] = [out.position[0] - old[0], out.position[1] - old[1]];
                t.px[i] = out.position;
                t.bearing[i] = b;
                t.age[i] += 1;
                self.kept[i] = true;
            }
        }
        t.retain(&self.kept);
        Ok(t.len())
    }

    /// Re-aligns the tracks `tracking.realign` covers against their template patches (at a
    /// keyframe): the aligned pixel replaces the frame-to-frame one when it is near it,
    /// matches the template well, and `closer` accepts the move (the step lets a keypoint
    /// move only toward its landmark's projection); otherwise the track takes a new template
    /// where it is. Returns how many moved.
    pub fn realign(&mut self, closer: &dyn Fn(&Realignment) -> bool) -> usize {
        if self.tracks.patch_len == 0 {
            return 0;
        }
        let Some(level) = self.current.levels().first() else {
            return 0;
        };
        let settings = &self.realign;
        let t = &self.tracks;
        (0..t.len())
            .into_par_iter()
            .with_min_len(32)
            .map_init(AffineScratch::default, |s, i| {
                if !t.has_patch[i] || !settings.covers(t.landmark[i]) {
                    return None;
                }
                affine::align_affine(level, t.patch(i), t.px[i], t.warp[i], &settings.params, s)
            })
            .collect_into_vec(&mut self.alignments);
        let t = &mut self.tracks;
        let mut moved = 0;
        for (i, a) in self.alignments.iter().enumerate() {
            if !settings.covers(t.landmark[i]) {
                continue;
            }
            let old = t.px[i];
            let accepted = a.filter(|a| {
                let shift = (a.centre[0] - old[0]).hypot(a.centre[1] - old[1]);
                a.converged
                    && a.correlation >= settings.min_correlation
                    && shift <= settings.max_shift
                    && plausible(&a.warp)
                    && usable(self.mask.as_ref(), a.centre)
                    && closer(&Realignment {
                        landmark: t.landmark[i],
                        old,
                        new: a.centre,
                    })
            });
            let Some((a, b)) =
                accepted.and_then(|a| bearing(&self.camera, &pixel(a.centre)).map(|b| (a, b)))
            else {
                t.has_patch[i] = false;
                continue;
            };
            t.flow[i][0] += a.centre[0] - old[0];
            t.flow[i][1] += a.centre[1] - old[1];
            t.px[i] = a.centre;
            t.bearing[i] = b;
            t.warp[i] = a.warp;
            moved += 1;
        }
        take_patches(level, t, settings);
        moved
    }

    /// Which of the tracks before the last [`Self::track`] survived it, in their old order.
    pub fn kept(&self) -> &[bool] {
        &self.kept
    }

    /// Detects corners of `image` (frame `frame`) away from the live tracks and adds them as
    /// candidates. `budget: None` adds every corner in the detector's (grid) order, as a new
    /// bootstrap reference does; `Some(n)` adds the strongest `n` across cells.
    pub fn detect(
        &mut self,
        image: &GrayImage,
        frame: usize,
        budget: Option<usize>,
    ) -> Result<usize, DetectError> {
        if budget == Some(0) {
            return Ok(0);
        }
        self.corners.clear();
        let level = self.detection_level;
        match self.current.levels().get(level) {
            Some(pyramid_level) if level > 0 => {
                pyramid_level.to_gray_into(&mut self.detection_image);
                let scale = 1.0 / (1u32 << level) as f32;
                self.detection_existing.clear();
                self.detection_existing
                    .extend(self.tracks.px.iter().map(|p| [p[0] * scale, p[1] * scale]));
                monocle_features::detect::detect_grid_into(
                    &self.detection_image,
                    self.detection_mask.as_ref(),
                    &self.detection_existing,
                    &self.grid,
                    &mut self.detect_ws,
                    &mut self.corners,
                )?;
                // A level-L pixel x is centred on full-image pixel 2^L x (pyrDown's taps).
                for c in &mut self.corners {
                    c.x /= scale;
                    c.y /= scale;
                }
            }
            _ => monocle_features::detect::detect_grid_into(
                image,
                self.mask.as_ref(),
                &self.tracks.px,
                &self.grid,
                &mut self.detect_ws,
                &mut self.corners,
            )?,
        }
        if budget.is_some() {
            // Strongest first across cells, so that a tight budget keeps the best corners.
            self.corners.sort_by(|a, b| b.score.total_cmp(&a.score));
        }
        let budget = budget.unwrap_or(usize::MAX);
        let mut added = 0;
        for c in &self.corners {
            if added == budget {
                break;
            }
            let px = [c.x, c.y];
            if let Some(b) = bearing(&self.camera, &pixel(px)) {
                self.tracks.push(self.next_id, px, frame, b);
                self.next_id += 1;
                added += 1;
            }
        }
        if let Some(level) = self.current.levels().first() {
            take_patches(level, &mut self.tracks, &self.realign);
        }
        Ok(added)
    }

    /// New candidates on `image` (frame `frame`), the strongest first, until there are
    /// `max_candidates`.
    pub fn detect_candidates(
        &mut self,
        image: &GrayImage,
        frame: usize,
        max_candidates: usize,
    ) -> Result<usize, DetectError> {
        let budget = max_candidates.saturating_sub(self.tracks.count_candidates());
        self.detect(image, frame, Some(budget))
    }

    /// Applies the backend's changes to the track store.
    pub fn apply(&mut self, changes: &TrackChanges) {
        self.tracks.apply(changes);
    }

    /// Drops every track.
    pub fn clear(&mut self) {
        self.tracks.clear();
    }
}

/// The mask at pyramid level `level`: a level pixel is usable where the full-image pixel
/// it is centred on is.
fn subsample_mask(mask: &GrayImage, level: usize) -> GrayImage {
    let step = 1u32 << level;
    let (w, h) = (mask.width().div_ceil(step), mask.height().div_ceil(step));
    GrayImage::from_fn(w, h, |x, y| *mask.get_pixel(x * step, y * step))
}

/// A track's re-aligned observation, as [`Frontend::realign`] proposes it.
pub(crate) struct Realignment {
    /// The track's landmark, or [`CANDIDATE`].
    pub landmark: u32,
    /// The frame-to-frame pixel.
    pub old: [f32; 2],
    /// The re-aligned pixel.
    pub new: [f32; 2],
}

/// How tracks are re-aligned against their templates.
#[derive(Debug, Clone)]
struct RealignSettings {
    scope: Realign,
    params: AffineParams,
    max_shift: f32,
    min_correlation: f32,
}

/// A warp that keeps the patch recognisable: neither flipped nor more than 3x shrunk or
/// grown in area.
fn plausible(m: &[f32; 4]) -> bool {
    let det = m[0] * m[3] - m[1] * m[2];
    (1.0 / 3.0..=3.0).contains(&det) && m.iter().all(|v| v.abs() <= 3.0)
}

impl RealignSettings {
    /// Whether tracks of `landmark` (or candidates) are re-aligned.
    fn covers(&self, landmark: u32) -> bool {
        match self.scope {
            Realign::Off => false,
            Realign::Candidates => landmark == CANDIDATE,
            Realign::All => true,
        }
    }
}

/// Gives every track re-aligned under `settings` that has no template one from `level` (the
/// frame it is in now), with the identity warp; a track whose patch would leave the image
/// stays without.
fn take_patches(level: &Level, tracks: &mut Tracks, settings: &RealignSettings) {
    if tracks.patch_len == 0 {
        return;
    }
    for i in 0..tracks.len() {
        if !tracks.has_patch[i] && settings.covers(tracks.landmark[i]) {
            let px = tracks.px[i];
            let window = settings.params.window;
            let ok = affine::sample_patch(level, px, window, tracks.patch_mut(i));
            tracks.has_patch[i] = ok;
            tracks.warp[i] = affine::IDENTITY;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use monocle_camera::Intrinsics;

    /// A checkerboard of 16-pixel squares: corners detected on the half-size level land on
    /// its corners in full-image pixels (x = 15.5 + 16 k between pixels 15 and 16) and
    /// cover the whole image, as corners detected on the full image do (the smoothed Harris
    /// response peaks up to 1.3 px inside a square's corner).
    #[test]
    fn corners_detected_on_the_half_level_are_the_full_images_corners() {
        let (w, h) = (320u32, 240u32);
        let image = GrayImage::from_fn(w, h, |x, y| {
            image::Luma([if (x / 16 + y / 16) % 2 == 0 { 200 } else { 40 }])
        });
        let camera =
            Camera::pinhole(w, h, Intrinsics::new(300.0, 300.0, 160.0, 120.0).unwrap()).unwrap();
        for level in [0, 1] {
            let mut config = PipelineConfig::default();
            config.features.detection_level = level;
            config.features.equalize = Equalize::None;
            let mut frontend = Frontend::new(&camera, &config, None);
            let prepared = frontend.prepare(&image).into_owned();
            let added = frontend.detect(&prepared, 0, None).unwrap();
            assert!(added > 100, "level {level}: {added} corners");
            let off = |v: f32| {
                let r = (v - 15.5).rem_euclid(16.0);
                r.min(16.0 - r)
            };
            let px = &frontend.tracks().px;
            for p in px {
                assert!(
                    off(p[0]) <= 2.0 && off(p[1]) <= 2.0,
                    "level {level}: a corner at {p:?}"
                );
            }
            let far = px
                .iter()
                .fold([0f32; 2], |m, p| [m[0].max(p[0]), m[1].max(p[1])]);
            assert!(
                far[0] > 0.8 * w as f32 && far[1] > 0.8 * h as f32,
                "level {level}: {far:?}"
            );
        }
    }
}
