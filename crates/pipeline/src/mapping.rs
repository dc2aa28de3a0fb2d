//! Mapping: candidates become landmarks when their bearing angle exceeds α, or (pure rotation,
//! s000 §1.4) when they are old enough and moved far enough; triangulation from every view in
//! the window, rejected by depth and reprojection (s000 §1.2, §1.6); keypoints thinned by
//! radius above the cap.

use monocle_geometry::triangulate::{
    bearing_angle, refine_point, reprojection_error, triangulate_linear,
};
use monocle_geometry::CameraFromWorld;
use nalgebra::{Point2, Point3, Vector3};

use crate::tracks::{pixel, CANDIDATE};
use crate::vo::VisualOdometry;

impl VisualOdometry {
    /// Promotes the candidates that qualify; returns how many became landmarks. New points
    /// deeper than `max_depth_factor` × `median_depth` (of this frame's landmarks) are refused.
    pub(crate) fn promote_candidates(&mut self, index: usize, median_depth: f64) -> usize {
        let cfg = self.config.mapping.clone();
        let alpha = cfg.min_bearing_angle_deg.to_radians();
        let current = self.poses[index].inverse();
        let max_depth = cfg.max_depth_factor * median_depth;
        let mut keep = vec![true; self.tracks.len()];
        let mut promoted = 0;
        let mut views: Vec<CameraFromWorld> = Vec::new();
        let mut rays: Vec<Vector3<f64>> = Vec::new();
        let mut pixels: Vec<Point2<f64>> = Vec::new();
        for (i, keep_i) in keep.iter_mut().enumerate() {
            if self.tracks.landmark[i] != CANDIDATE {
                continue;
            }
            let Some(f) = self.bearing(self.tracks.px[i]) else {
                continue;
            };
            let first_frame = self.tracks.first_frame[i];
            let first = self.poses[first_frame].inverse();
            let f0 = self.tracks.first_bearing[i];
            let angle = bearing_angle(
                &(first.rotation().inverse() * f0),
                &(current.rotation().inverse() * f),
            );
            let (p, q) = (self.tracks.px[i], self.tracks.first_px[i]);
            let moved = ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt() as f64;
            let by_angle = angle >= alpha;
            let by_age =
                self.tracks.age[i] as usize >= cfg.promote_age && moved >= cfg.promote_pixels;
            if !(by_angle || by_age) {
                continue;
            }
            // Every view of the track: its first, those in the window, and this one.
            let id = self.tracks.id[i];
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
                    if let Some(b) = self.bearing_at(&px) {
                        views.push(self.poses[r.index].inverse());
                        rays.push(b);
                        pixels.push(px);
                    }
                }
            }
            views.push(current);
            rays.push(f);
            pixels.push(pixel(p));
            let Some(x) = self.triangulate_checked(&views, &rays, &pixels, max_depth) else {
                // With enough parallax and still no sane point, the track is wrong (s000 §1.6).
                if by_angle {
                    *keep_i = false;
                }
                continue;
            };
            let landmark = self.map.push(x, id);
            self.tracks.landmark[i] = landmark;
            promoted += 1;
        }
        self.tracks.retain(&keep);
        promoted
    }

    /// Multi-view triangulation refined on the bearings; `None` unless the point is in front
    /// of every view, no deeper than `max_depth` in the last one, and reprojects within the
    /// threshold in all of them.
    fn triangulate_checked(
        &self,
        views: &[CameraFromWorld],
        rays: &[Vector3<f64>],
        pixels: &[Point2<f64>],
        max_depth: f64,
    ) -> Option<Point3<f64>> {
        let x = triangulate_linear(views, rays).ok()?;
        let x = refine_point(views, rays, &x, 3);
        let last = views.last()?;
        let depth = last.transform_point(&x).z;
        if !(depth > 0.0) || (max_depth > 0.0 && depth > max_depth) {
            return None;
        }
        let limit = self.config.mapping.max_reprojection;
        for (v, px) in views.iter().zip(pixels) {
            match reprojection_error(&self.camera, v, &x, px) {
                Some(e) if e <= limit && v.transform_point(&x).z > 0.0 => {}
                _ => return None,
            }
        }
        Some(x)
    }

    /// Above the landmark cap, keypoints are thinned greedily, oldest first: each kept
    /// keypoint removes the others within the thinning radius (s000 §1.4); the youngest go if
    /// that is not enough.
    pub(crate) fn thin_keypoints(&mut self) {
        let cfg = &self.config.mapping;
        let keypoints: Vec<usize> = (0..self.tracks.len())
            .filter(|&i| self.tracks.landmark[i] != CANDIDATE)
            .collect();
        if keypoints.len() <= cfg.max_landmarks {
            return;
        }
        let mut order = keypoints.clone();
        // Oldest first; ties by id (deterministic).
        order.sort_by_key(|&i| (std::cmp::Reverse(self.tracks.age[i]), self.tracks.id[i]));
        let r = cfg.thinning_radius.max(1.0);
        let (w, h) = (self.camera.width() as f32, self.camera.height() as f32);
        let (gw, gh) = ((w / r).ceil() as usize + 1, (h / r).ceil() as usize + 1);
        let mut grid: Vec<Vec<[f32; 2]>> = vec![Vec::new(); gw * gh];
        let mut keep = vec![true; self.tracks.len()];
        let mut kept = 0;
        for &i in &order {
            let p = self.tracks.px[i];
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
        self.tracks.retain(&keep);
    }
}
