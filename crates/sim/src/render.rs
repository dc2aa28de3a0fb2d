use image::GrayImage;
use monocle_camera::{Camera, CameraModel};
use monocle_geometry::WorldFromCamera;
use nalgebra::{Point2, Point3, Vector3};
use rand::{RngExt, SeedableRng};
use rayon::prelude::*;

use crate::scene::Scene;

/// Side of the square pixel tiles whose bearing cones cull the boxes.
const TILE: usize = 16;

/// Texture prefilter width in pixel footprints.
const LOD_BLUR: f64 = 2.0;

/// Rays per axis on silhouette pixels.
const SILHOUETTE_RAYS: usize = 4;

/// A cone that contains the bearings of one tile of pixels.
#[derive(Debug, Clone, Copy)]
struct Cone {
    axis: Vector3<f64>,
    /// Half-angle (rad).
    half_angle: f64,
}

/// Ray caster for one camera: the per-pixel bearings and tile cones are computed once and
/// reused for every frame.
#[derive(Debug, Clone)]
pub struct Renderer {
    width: usize,
    height: usize,
    /// Unit bearing per pixel (row-major), `None` where the camera model has no ray.
    rays: Vec<Option<Vector3<f64>>>,
    /// Angle between neighbouring pixels' rays: the pixel footprint for texture filtering.
    pixel_angle: Vec<f64>,
    /// Change of the ray per pixel along x and y, for sub-pixel rays.
    ray_dx: Vec<Vector3<f64>>,
    ray_dy: Vec<Vector3<f64>>,
    /// Rays per pixel along each axis (1 = one ray through the centre).
    supersample: usize,
    tiles_x: usize,
    cones: Vec<Option<Cone>>,
}

impl Renderer {
    /// Prepares the rays of `camera`, one ray per pixel.
    pub fn new(camera: &Camera) -> Self {
        Self::with_supersampling(camera, 1)
    }

    /// Prepares the rays of `camera` with `n x n` rays per pixel (box-filtered), as a sensor
    /// integrates over the pixel: without it, sharp edges alias and subpixel motion is not a
    /// subpixel shift of the image.
    pub fn with_supersampling(camera: &Camera, n: u32) -> Self {
        let (w, h) = (camera.width() as usize, camera.height() as usize);
        let rays: Vec<Option<Vector3<f64>>> = (0..w * h)
            .into_par_iter()
            .map(|i| {
                camera
                    .unproject(&Point2::new((i % w) as f64, (i / w) as f64))
                    .map(|b| b.into_inner())
            })
            .collect();
        let pixel_angle = (0..w * h)
            .map(|i| {
                let (x, y) = (i % w, i / w);
                let j = if x + 1 < w { i + 1 } else { i - 1 };
                let k = if y + 1 < h { i + w } else { i - w };
                match (rays[i], rays[j], rays[k]) {
                    (Some(a), Some(b), Some(c)) => a.angle(&b).max(a.angle(&c)).max(1e-6),
                    _ => 1e-3,
                }
            })
            .collect();
        let derivative = |i: usize, step: usize, forward: bool, backward: bool| -> Vector3<f64> {
            let centre = rays[i].unwrap_or_else(Vector3::z);
            let (a, b, div) = match (forward, backward) {
                (true, true) => (rays[i + step], rays[i - step], 2.0),
                (true, false) => (rays[i + step], Some(centre), 1.0),
                (false, true) => (Some(centre), rays[i - step], 1.0),
                _ => (Some(centre), Some(centre), 1.0),
            };
            match (a, b) {
                (Some(a), Some(b)) => (a - b) / div,
                _ => Vector3::zeros(),
            }
        };
        let ray_dx = (0..w * h)
            .map(|i| derivative(i, 1, i % w + 1 < w, i % w > 0))
            .collect();
        let ray_dy = (0..w * h)
            .map(|i| derivative(i, w, i / w + 1 < h, i / w > 0))
            .collect();
        let tiles_x = w.div_ceil(TILE);
        let tiles_y = h.div_ceil(TILE);
        let cones = (0..tiles_x * tiles_y)
            .map(|t| {
                let (x0, y0) = ((t % tiles_x) * TILE, (t / tiles_x) * TILE);
                let (x1, y1) = ((x0 + TILE).min(w), (y0 + TILE).min(h));
                let tile_rays = (y0..y1).flat_map(|y| (x0..x1).map(move |x| y * w + x));
                let sum: Vector3<f64> = tile_rays.clone().filter_map(|i| rays[i]).sum();
                let axis = sum.try_normalize(1e-12)?;
                let half_angle = tile_rays
                    .filter_map(|i| rays[i])
                    .map(|r| r.angle(&axis))
                    .fold(0.0, f64::max);
                // Half a pixel more, for the pixels' own extent.
                Some(Cone {
                    axis,
                    half_angle: half_angle + 2e-3,
                })
            })
            .collect();
        Self {
            width: w,
            height: h,
            rays,
            pixel_angle,
            ray_dx,
            ray_dy,
            supersample: n.clamp(1, 4) as usize,
            tiles_x,
            cones,
        }
    }

    /// Renders the scene seen from `pose`, with Gaussian pixel noise of standard deviation
    /// `noise_sigma` (grey levels) drawn from an RNG seeded by `(seed, frame, tile row)`, so
    /// that the image does not depend on thread timing.
    ///
    /// Pixels on a silhouette (whose surface differs from a 4-neighbour's) are antialiased
    /// with 4x4 rays, as a sensor integrates over the pixel: point-sampled depth edges would
    /// step under subpixel motion and bias subpixel tracking.
    pub fn render(
        &self,
        scene: &Scene,
        pose: &WorldFromCamera,
        noise_sigma: f64,
        seed: u64,
        frame: usize,
    ) -> GrayImage {
        let rot = *pose.rotation();
        let origin = pose.centre();
        let inv = rot.inverse();
        // Bounding spheres of the boxes in the camera frame.
        let spheres: Vec<(Vector3<f64>, f64)> = scene
            .boxes
            .iter()
            .map(|b| {
                let (c, r) = b.bounding_sphere();
                (inv * (c - origin), r)
            })
            .collect();
        let (w, h) = (self.width, self.height);
        let candidates_of = |ty: usize, tx: usize, out: &mut Vec<u32>| {
            out.clear();
            if let Some(cone) = self.cones[ty * self.tiles_x + tx] {
                for (i, (c, r)) in spheres.iter().enumerate() {
                    let dist = c.norm();
                    if dist <= *r || c.angle(&cone.axis) <= cone.half_angle + (r / dist).asin() {
                        out.push(i as u32);
                    }
                }
            }
        };
        let tile_pixels = |ty: usize, tx: usize| {
            let (x0, x1) = (tx * TILE, ((tx + 1) * TILE).min(w));
            (ty * TILE..((ty + 1) * TILE).min(h))
                .flat_map(move |y| (x0..x1).map(move |x| y * w + x))
        };
        let mut values = vec![0f32; w * h];
        let mut ids = vec![u32::MAX; w * h];
        // Pass 1: one ray per pixel (or n x n when asked), and the surface it hits.
        values
            .par_chunks_mut(w * TILE)
            .zip(ids.par_chunks_mut(w * TILE))
            .enumerate()
            .for_each(|(ty, (vals, idb))| {
                let mut candidates = Vec::with_capacity(spheres.len());
                for tx in 0..self.tiles_x {
                    candidates_of(ty, tx, &mut candidates);
                    for i in tile_pixels(ty, tx) {
                        let Some(ray) = self.rays[i] else { continue };
                        let (v, id) = shade(
                            scene,
                            &origin,
                            &(rot * ray),
                            &candidates,
                            self.pixel_angle[i],
                        );
                        let k = i - ty * TILE * w;
                        idb[k] = id;
                        vals[k] = if self.supersample > 1 {
                            self.supersampled(
                                scene,
                                &origin,
                                &rot,
                                i,
                                &candidates,
                                self.supersample,
                            )
                        } else {
                            v
                        };
                    }
                }
            });
        // Pass 2: antialias the silhouettes.
        let ids = &ids;
        let edge = |i: usize| {
            let (x, y) = (i % w, i / w);
            let id = ids[i];
            (x > 0 && ids[i - 1] != id)
                || (x + 1 < w && ids[i + 1] != id)
                || (y > 0 && ids[i - w] != id)
                || (y + 1 < h && ids[i + w] != id)
        };
        values
            .par_chunks_mut(w * TILE)
            .enumerate()
            .for_each(|(ty, vals)| {
                let mut candidates = Vec::with_capacity(spheres.len());
                for tx in 0..self.tiles_x {
                    let mut prepared = false;
                    for i in tile_pixels(ty, tx) {
                        if self.rays[i].is_none() {
                            continue;
                        }
                        if !edge(i) {
                            continue;
                        }
                        if !prepared {
                            candidates_of(ty, tx, &mut candidates);
                            prepared = true;
                        }
                        vals[i - ty * TILE * w] = self.supersampled(
                            scene,
                            &origin,
                            &rot,
                            i,
                            &candidates,
                            SILHOUETTE_RAYS.max(self.supersample),
                        );
                    }
                }
            });
        // Pass 3: noise and quantisation, seeded per band.
        let mut data = vec![0u8; w * h];
        data.par_chunks_mut(w * TILE)
            .zip(values.par_chunks(w * TILE))
            .enumerate()
            .for_each(|(ty, (band, vals))| {
                let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(
                    seed ^ (frame as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
                        ^ (ty as u64).wrapping_mul(0xD1B5_4A32_D192_ED03),
                );
                for (out, v) in band.iter_mut().zip(vals) {
                    let noise = if noise_sigma > 0.0 {
                        noise_sigma * gaussian(&mut rng)
                    } else {
                        0.0
                    };
                    *out = (*v as f64 * 255.0 + noise).round().clamp(0.0, 255.0) as u8;
                }
            });
        GrayImage::from_raw(w as u32, h as u32, data)
            .unwrap_or_else(|| GrayImage::new(w as u32, h as u32))
    }
}

impl Renderer {
    /// The mean brightness over `n x n` sub-pixel rays of pixel `i`.
    fn supersampled(
        &self,
        scene: &Scene,
        origin: &Point3<f64>,
        rot: &nalgebra::Rotation3<f64>,
        i: usize,
        candidates: &[u32],
        n: usize,
    ) -> f32 {
        let Some(ray) = self.rays[i] else { return 0.0 };
        let sub_angle = self.pixel_angle[i] / n as f64;
        let mut acc = 0.0;
        for sy in 0..n {
            for sx in 0..n {
                let (du, dv) = (
                    (sx as f64 + 0.5) / n as f64 - 0.5,
                    (sy as f64 + 0.5) / n as f64 - 0.5,
                );
                let r = (ray + self.ray_dx[i] * du + self.ray_dy[i] * dv).normalize();
                acc += shade(scene, origin, &(rot * r), candidates, sub_angle).0;
            }
        }
        acc / (n * n) as f32
    }
}

/// Brightness in [0, 1] of the scene along one ray, and the surface it hit.
fn shade(
    scene: &Scene,
    origin: &Point3<f64>,
    d: &Vector3<f64>,
    candidates: &[u32],
    pixel_angle: f64,
) -> (f32, u32) {
    match scene.intersect(origin, d, candidates) {
        Some(hit) => {
            // Prefiltered for twice the pixel footprint, like the slight blur of real optics:
            // texel-scale detail above the pixel grid's Nyquist limit would alias.
            let footprint = LOD_BLUR * hit.t * pixel_angle / (hit.texel * hit.cos.max(0.1));
            (
                scene.textures[hit.texture].sample(hit.u, hit.v, footprint) * hit.shade,
                hit.surface,
            )
        }
        None => (0.0, u32::MAX),
    }
}

/// A standard normal draw (Box–Muller).
pub(crate) fn gaussian(rng: &mut impl RngExt) -> f64 {
    let u1: f64 = rng.random_range(f64::MIN_POSITIVE..1.0);
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}
