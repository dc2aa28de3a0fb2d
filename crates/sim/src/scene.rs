use nalgebra::{Point3, Vector3};
use rand::RngExt;

use crate::texture::Texture;

/// An axis-aligned textured box standing on the ground.
#[derive(Debug, Clone, Copy)]
pub struct SceneBox {
    /// Corner with the smallest coordinates.
    pub min: Point3<f64>,
    /// Corner with the largest coordinates.
    pub max: Point3<f64>,
    /// Index into the scene's textures.
    pub texture: usize,
    /// Metres per texel.
    pub texel: f64,
    /// Texture offset in texels, so that boxes sharing a texture do not look alike.
    pub offset: (f64, f64),
}

impl SceneBox {
    /// Centre and radius of the bounding sphere.
    pub fn bounding_sphere(&self) -> (Point3<f64>, f64) {
        let c = nalgebra::center(&self.min, &self.max);
        (c, (self.max - self.min).norm() * 0.5)
    }
}

/// Where a ray meets the scene.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Hit {
    pub t: f64,
    pub texture: usize,
    /// Texture coordinates in texels.
    pub u: f64,
    pub v: f64,
    pub texel: f64,
    /// |cos| of the incidence angle.
    pub cos: f64,
    /// Lambert-like brightness of the face.
    pub shade: f32,
    /// Which surface: a box index, or [`GROUND`] / [`ROOM`].
    pub surface: u32,
}

/// Surface id of the ground plane.
pub(crate) const GROUND: u32 = u32::MAX - 1;
/// Surface id of the room.
pub(crate) const ROOM: u32 = u32::MAX - 2;

/// Boxes on a ground plane (`y = ground_y`, camera y points down) inside a room (an inside-out
/// box), all textured. World coordinates are those of the first camera.
#[derive(Debug, Clone)]
pub struct Scene {
    /// The boxes.
    pub boxes: Vec<SceneBox>,
    /// Height of the ground plane (y axis points down, so this is positive below the camera).
    pub ground_y: f64,
    /// The room's corners.
    pub room: (Point3<f64>, Point3<f64>),
    pub(crate) textures: Vec<Texture>,
}

/// Brightness of a face by its normal axis and sign, a fixed "sun".
fn face_shade(axis: usize, negative: bool) -> f32 {
    match (axis, negative) {
        (0, true) => 0.78,
        (0, false) => 0.9,
        (1, _) => 0.96,
        (2, true) => 1.0,
        _ => 0.84,
    }
}

impl Scene {
    /// A random scene around a path of camera centres: boxes at about one per `40 m²` within
    /// 30 m of the path, none closer than `clearance` metres to it; the ground `camera_height`
    /// below the first camera; a room 60 m beyond the boxes.
    pub fn around_path(
        rng: &mut impl RngExt,
        path: &[Point3<f64>],
        camera_height: f64,
        clearance: f64,
    ) -> Self {
        let textures: Vec<Texture> = (0..8).map(|_| Texture::random(rng, 512)).collect();
        let (mut lo, mut hi) = (
            Vector3::repeat(f64::INFINITY),
            Vector3::repeat(f64::NEG_INFINITY),
        );
        for p in path {
            lo = lo.inf(&p.coords);
            hi = hi.sup(&p.coords);
        }
        let margin = 30.0;
        let (x0, x1, z0, z1) = (lo.x - margin, hi.x + margin, lo.z - margin, hi.z + margin);
        let ground_y = camera_height;
        let area = (x1 - x0) * (z1 - z0);
        let attempts = ((area / 40.0) as usize).min(1500);
        // Subsample the path for the clearance test.
        let step = (path.len() / 400).max(1);
        let probes: Vec<_> = path.iter().step_by(step).collect();
        let mut boxes = Vec::new();
        for _ in 0..attempts {
            let (w, d) = (rng.random_range(1.0..5.0), rng.random_range(1.0..5.0));
            let height = rng.random_range(1.0..8.0);
            let (cx, cz) = (rng.random_range(x0..x1), rng.random_range(z0..z1));
            let min = Point3::new(cx - w / 2.0, ground_y - height, cz - d / 2.0);
            let max = Point3::new(cx + w / 2.0, ground_y, cz + d / 2.0);
            let too_close = probes.iter().any(|p| {
                let dx = (min.x - p.x).max(p.x - max.x).max(0.0);
                let dz = (min.z - p.z).max(p.z - max.z).max(0.0);
                dx * dx + dz * dz < clearance * clearance
            });
            if too_close {
                continue;
            }
            boxes.push(SceneBox {
                min,
                max,
                texture: rng.random_range(0..textures.len()),
                texel: rng.random_range(0.025..0.05),
                offset: (rng.random_range(0.0..512.0), rng.random_range(0.0..512.0)),
            });
        }
        let room_margin = 60.0;
        let room = (
            Point3::new(x0 - room_margin, ground_y - 40.0, z0 - room_margin),
            Point3::new(x1 + room_margin, ground_y + 1.0, z1 + room_margin),
        );
        Self {
            boxes,
            ground_y,
            room,
            textures,
        }
    }

    /// Intersects a ray with the ground, the room and the candidate boxes (`candidates` indexes
    /// `self.boxes`); the nearest hit.
    pub(crate) fn intersect(
        &self,
        o: &Point3<f64>,
        d: &Vector3<f64>,
        candidates: &[u32],
    ) -> Option<Hit> {
        let inv = Vector3::new(1.0 / d.x, 1.0 / d.y, 1.0 / d.z);
        let mut best: Option<Hit> = None;
        let mut best_t = f64::INFINITY;
        for &i in candidates {
            let b = &self.boxes[i as usize];
            if let Some((t, axis)) = slab_entry(o, &inv, &b.min, &b.max) {
                if t > 1e-6 && t < best_t {
                    best_t = t;
                    let p = o + d * t;
                    let (a, c) = tangent_axes(axis);
                    best = Some(Hit {
                        t,
                        texture: b.texture,
                        u: p[a] / b.texel + b.offset.0,
                        v: p[c] / b.texel + b.offset.1,
                        texel: b.texel,
                        cos: d[axis].abs(),
                        shade: face_shade(axis, d[axis] > 0.0),
                        surface: i,
                    });
                }
            }
        }
        // The ground, below the camera (y down).
        if d.y > 1e-12 {
            let t = (self.ground_y - o.y) / d.y;
            if t > 1e-6 && t < best_t {
                best_t = t;
                let p = o + d * t;
                let texel = 0.04;
                best = Some(Hit {
                    t,
                    texture: 0,
                    u: p.x / texel,
                    v: p.z / texel,
                    texel,
                    cos: d.y,
                    shade: 0.82,
                    surface: GROUND,
                });
            }
        }
        {
            // The room: leave the inside-out box through its nearest exit face.
            let (lo, hi) = (&self.room.0, &self.room.1);
            let mut t_exit = f64::INFINITY;
            let mut axis = 2;
            for k in 0..3 {
                let t = if d[k] > 0.0 {
                    (hi[k] - o[k]) * inv[k]
                } else {
                    (lo[k] - o[k]) * inv[k]
                };
                if t > 0.0 && t < t_exit {
                    t_exit = t;
                    axis = k;
                }
            }
            if t_exit < best_t {
                let p = o + d * t_exit;
                let (a, c) = tangent_axes(axis);
                let texel = 0.2;
                best = Some(Hit {
                    t: t_exit,
                    texture: 1,
                    u: p[a] / texel,
                    v: p[c] / texel,
                    texel,
                    cos: d[axis].abs(),
                    shade: 0.9,
                    surface: ROOM,
                });
            }
        }
        best
    }
}

/// The two axes spanning a face whose normal is `axis`.
fn tangent_axes(axis: usize) -> (usize, usize) {
    match axis {
        0 => (2, 1),
        1 => (0, 2),
        _ => (0, 1),
    }
}

/// Ray–box slab test: the entry distance and the axis of the entry face, or `None` when the
/// ray misses (or starts inside).
#[inline]
fn slab_entry(
    o: &Point3<f64>,
    inv: &Vector3<f64>,
    lo: &Point3<f64>,
    hi: &Point3<f64>,
) -> Option<(f64, usize)> {
    let mut t_near = f64::NEG_INFINITY;
    let mut t_far = f64::INFINITY;
    let mut axis = 0;
    for k in 0..3 {
        let t1 = (lo[k] - o[k]) * inv[k];
        let t2 = (hi[k] - o[k]) * inv[k];
        let (a, b) = if t1 < t2 { (t1, t2) } else { (t2, t1) };
        if a > t_near {
            t_near = a;
            axis = k;
        }
        t_far = t_far.min(b);
    }
    (t_near <= t_far && t_near > 0.0).then_some((t_near, axis))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slab_test_finds_the_entry_face() {
        let o = Point3::new(0.0, 0.0, 0.0);
        let d = Vector3::new(0.0, 0.0, 1.0);
        let inv = Vector3::new(1.0 / d.x, 1.0 / d.y, 1.0 / d.z);
        let hit = slab_entry(
            &o,
            &inv,
            &Point3::new(-1.0, -1.0, 5.0),
            &Point3::new(1.0, 1.0, 6.0),
        );
        assert_eq!(hit, Some((5.0, 2)));
        assert!(slab_entry(
            &o,
            &inv,
            &Point3::new(2.0, -1.0, 5.0),
            &Point3::new(3.0, 1.0, 6.0)
        )
        .is_none());
    }
}
