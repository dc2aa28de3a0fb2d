//! Mapping: candidates become landmarks when their bearing angle exceeds α, or, under pure
//! rotation where that angle stays small, when they are old enough and moved far enough (the
//! VAMR mini-project's two promotion rules). Points are triangulated from every view in the
//! window and checked for depth and reprojection; above the landmark cap, keypoints are
//! thinned by radius.

use monocle_camera::Camera;
use monocle_geometry::triangulate::bearing_angle;
use monocle_geometry::CameraFromWorld;
use nalgebra::{Point2, Vector3};

use super::{triangulate_checked, Backend, TriangulationLimits};
use crate::config::MappingConfig;
use crate::frontend::{TrackChanges, Tracks, CANDIDATE};
use crate::support::{bearing, pixel};

/// Thinning radii below one pixel would keep every keypoint in its own cell of a huge grid.
const MIN_THINNING_RADIUS: f32 = 1.0;

impl Backend {
    /// Promotes the candidates that qualify, adding their landmarks to the map. New points
    /// deeper than `max_depth_over_map_median` × `median_depth` (of this frame's landmarks)
    /// are refused; a candidate with enough parallax and still no sane point is a wrong track
    /// and is dropped. Returns how many became landmarks, and the changes.
    pub fn promote(
        &mut self,
        index: usize,
        tracks: &Tracks,
        median_depth: f64,
        cfg: &MappingConfig,
    ) -> (usize, TrackChanges) {
        let alpha = cfg.min_bearing_angle_deg.to_radians();
        let current = self.poses[index].inverse();
        let limits = TriangulationLimits {
            max_reprojection: cfg.max_reprojection,
            check_from: 0,
            max_depth: cfg.max_depth_over_map_median * median_depth,
        };
        let mut changes = TrackChanges::keep(vec![true; tracks.len()]);
        let mut views: Vec<CameraFromWorld> = Vec::new();
        let mut rays: Vec<Vector3<f64>> = Vec::new();
        let mut pixels: Vec<Point2<f64>> = Vec::new();
        for i in 0..tracks.len() {
            if tracks.landmark[i] != CANDIDATE {
                continue;
            }
            let f = tracks.bearing[i];
            let first_frame = tracks.first_frame[i];
            let first = self.poses[first_frame].inverse();
            let f0 = tracks.first_bearing[i];
            let angle = bearing_angle(
                &(first.rotation().inverse() * f0),
                &(current.rotation().inverse() * f),
            );
            let (p, q) = (tracks.px[i], tracks.first_px[i]);
            let moved = ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt() as f64;
            let by_angle = angle >= alpha;
            let by_age = tracks.age[i] as usize >= cfg.promote_age && moved >= cfg.promote_pixels;
            if !(by_angle || by_age) {
                continue;
            }
            // Every view of the track: its first, those in the window, and this one.
            let id = tracks.id[i];
            views.clear();
            rays.clear();
            pixels.clear();
            views.push(first);
            rays.push(f0);
            pixels.push(pixel(q));
            for r in &self.window.records {
                if r.index == first_frame || r.index == index {
                    continue;
                }
                if let Some(px) = r.find(id) {
                    if let Some(b) = bearing(&self.camera, &px) {
                        views.push(self.poses[r.index].inverse());
                        rays.push(b);
                        pixels.push(px);
                    }
                }
            }
            views.push(current);
            rays.push(f);
            pixels.push(pixel(p));
            let Some(x) = triangulate_checked(&self.camera, &views, &rays, &pixels, &limits) else {
                if by_angle {
                    changes.keep[i] = false;
                }
                continue;
            };
            let landmark = self.map.push(x, id);
            changes.promoted.push((i, landmark));
        }
        (changes.promoted.len(), changes)
    }
}

/// Above the landmark cap, keypoints are thinned greedily, oldest first: each kept keypoint
/// removes the others within the thinning radius; the youngest go if that is not enough.
pub(crate) fn thin_keypoints(
    camera: &Camera,
    tracks: &Tracks,
    cfg: &MappingConfig,
) -> TrackChanges {
    let keypoints: Vec<usize> = (0..tracks.len())
        .filter(|&i| tracks.landmark[i] != CANDIDATE)
        .collect();
    if keypoints.len() <= cfg.max_landmarks {
        return TrackChanges::default();
    }
    let mut order = keypoints;
    // Oldest first; ties by id (deterministic).
    order.sort_by_key(|&i| (std::cmp::Reverse(tracks.age[i]), tracks.id[i]));
    let r = cfg.thinning_radius.max(MIN_THINNING_RADIUS);
    let (w, h) = (camera.width() as f32, camera.height() as f32);
    let (gw, gh) = ((w / r).ceil() as usize + 1, (h / r).ceil() as usize + 1);
    let mut grid: Vec<Vec<[f32; 2]>> = vec![Vec::new(); gw * gh];
    let mut keep = vec![true; tracks.len()];
    let mut kept = 0;
    for &i in &order {
        let p = tracks.px[i];
        let (cx, cy) = (
            ((p[0] / r).max(0.0) as usize).min(gw - 1),
            ((p[1] / r).max(0.0) as usize).min(gh - 1),
        );
        let mut near = false;
        'search: for y in cy.saturating_sub(1)..(cy + 2).min(gh) {
            for x in cx.saturating_sub(1)..(cx + 2).min(gw) {
                for q in &grid[y * gw + x] {
                    if (q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2) < r * r {
                        near = true;
                        break 'search;
                    }
                }
            }
        }
        if near || kept >= cfg.max_landmarks {
            keep[i] = false;
        } else {
            grid[cy * gw + cx].push(p);
            kept += 1;
        }
    }
    TrackChanges::keep(keep)
}
