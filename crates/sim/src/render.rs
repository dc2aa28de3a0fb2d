use image::GrayImage;
use monocle_geometry::WorldFromCamera;
use monocle_io::{Camera, CameraModel};
use nalgebra::{Point2, Point3, Vector3};
use rand::{Rng, SeedableRng};
use rayon::prelude::*;

use crate::scene::Scene;

/// Side of the square pixel tiles whose bearing cones cull the boxes.
const TILE: usize = 16;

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
    tiles_x: usize,
    cones: Vec<Option<Cone>>,
}

impl Renderer {
    /// Prepares the rays of `camera`.
    pub fn new(camera: &Camera) -> Self {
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
            tiles_x,
            cones,
        }
    }

    /// Renders the scene seen from `pose`, with Gaussian pixel noise of standard deviation
    /// `noise_sigma` (grey levels) drawn from an RNG seeded by `(seed, frame, tile row)`, so
    /// that the image does not depend on thread timing.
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
        let w = self.width;
        let mut data = vec![0u8; w * self.height];
        data.par_chunks_mut(w * TILE)
            .enumerate()
            .for_each(|(ty, band)| {
                let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(
                    seed ^ (frame as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
                        ^ (ty as u64).wrapping_mul(0xD1B5_4A32_D192_ED03),
                );
                let mut candidates: Vec<u32> = Vec::with_capacity(spheres.len());
                let rows = band.len() / w;
                let mut values = vec![0f32; band.len()];
                for tx in 0..self.tiles_x {
                    candidates.clear();
                    if let Some(cone) = self.cones[ty * self.tiles_x + tx] {
                        for (i, (c, r)) in spheres.iter().enumerate() {
                            let dist = c.norm();
                            if dist <= *r
                                || c.angle(&cone.axis) <= cone.half_angle + (r / dist).asin()
                            {
                                candidates.push(i as u32);
                            }
                        }
                    }
                    for ry in 0..rows {
                        let y = ty * TILE + ry;
                        for x in tx * TILE..((tx + 1) * TILE).min(w) {
                            let i = y * w + x;
                            let Some(ray) = self.rays[i] else { continue };
                            let d = rot * ray;
                            values[ry * w + x] =
                                shade(scene, &origin, &d, &candidates, self.pixel_angle[i]);
                        }
                    }
                }
                for (out, v) in band.iter_mut().zip(&values) {
                    let noise = if noise_sigma > 0.0 {
                        noise_sigma * gaussian(&mut rng)
                    } else {
                        0.0
                    };
                    *out = (*v as f64 * 255.0 + noise).round().clamp(0.0, 255.0) as u8;
                }
            });
        GrayImage::from_raw(w as u32, self.height as u32, data)
            .unwrap_or_else(|| GrayImage::new(w as u32, self.height as u32))
    }
}

/// Brightness in [0, 1] of the scene along one ray.
fn shade(
    scene: &Scene,
    origin: &Point3<f64>,
    d: &Vector3<f64>,
    candidates: &[u32],
    pixel_angle: f64,
) -> f32 {
    match scene.intersect(origin, d, candidates) {
        Some(hit) => {
            let footprint = hit.t * pixel_angle / (hit.texel * hit.cos.max(0.1));
            scene.textures[hit.texture].sample(hit.u, hit.v, footprint) * hit.shade
        }
        None => 0.0,
    }
}

/// A standard normal draw (Box–Muller).
fn gaussian(rng: &mut impl Rng) -> f64 {
    let u1: f64 = rng.gen_range(f64::MIN_POSITIVE..1.0);
    let u2: f64 = rng.gen::<f64>();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}
