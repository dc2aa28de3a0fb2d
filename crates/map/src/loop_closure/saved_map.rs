//! A saved map to start from, and the run's keyframes as a map to save (alone, or extending
//! the one it started from).

use monocle_geometry::WorldFromCamera;

use super::{Keyframe, LoopCloser, LoopClosureParams};
use crate::saved::{SavedKeyframe, SavedMap};

/// A run's keyframe within this angle (radians, 30°) of a saved one nearby sees what that
/// one sees ([`MapScope::Extended`]).
const NEW_VIEW_ANGLE: f64 = std::f64::consts::PI / 6.0;

/// Which keyframes [`LoopCloser::saved_map`] keeps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MapScope {
    /// The run's own keyframes; a saved map the run started from is left out.
    #[default]
    Run,
    /// The saved map the run started from, extended: its keyframes as they were saved, then
    /// the run's keyframes that a loop relocalised into it and that see somewhere new: none
    /// of the saved keyframes is within their spacing (the median distance between
    /// consecutive saved keyframes) and 30° of them. A run over the mapped stretch adds
    /// nothing, so a map extended again and again grows only with new ground. The keyframes
    /// of a map never linked to the saved one are left out, since their poses are in another
    /// frame and scale. Without a saved map, as [`MapScope::Run`].
    Extended,
}

impl LoopCloser {
    /// A memory that starts from a saved map: its keyframes are places and nodes held at
    /// their saved poses, the run's keyframes a map of their own until a loop relocalises it
    /// into the saved one (then every pose comes out in the saved map's frame).
    pub fn with_map(params: LoopClosureParams, map: &SavedMap) -> Self {
        let mut closer = Self::new(params);
        if map.keyframes.is_empty() {
            return closer;
        }
        for k in &map.keyframes {
            closer.index.add(&k.descriptors);
            closer.keyframes.push(Keyframe {
                frame: k.frame,
                points: k.points.clone(),
                // A saved map's landmarks are not the run's: nothing to fuse or adjust.
                landmarks: vec![],
                seen: vec![],
                map: 0,
                saved: Some(k.world_from_camera),
            });
        }
        closer.saved = map.keyframes.len();
        closer.merged_into.push(1);
        closer
    }

    /// The run's keyframes as a saved map, posed by `corrected` (the run's final poses),
    /// with `camera` and `config` as given; `scope` says whether a saved map this memory
    /// started from is in it. Each keyframe keeps the frame number of the run that saw it.
    pub fn saved_map(
        &self,
        corrected: &[WorldFromCamera],
        camera: String,
        config: String,
        scope: MapScope,
    ) -> SavedMap {
        let extended = scope == MapScope::Extended && self.saved > 0;
        let first = if extended { 0 } else { self.saved };
        // The saved keyframes' poses, against which an extension's keyframes are new ground.
        let saved: Vec<&WorldFromCamera> = match extended {
            true => self.keyframes[..self.saved]
                .iter()
                .filter_map(|k| k.saved.as_ref())
                .collect(),
            false => Vec::new(),
        };
        let mut steps: Vec<f64> = saved
            .windows(2)
            .map(|w| (w[1].centre() - w[0].centre()).norm())
            .collect();
        steps.sort_by(f64::total_cmp);
        let spacing = steps.get(steps.len() / 2).copied().unwrap_or(0.0);
        let mapped = |pose: &WorldFromCamera| {
            saved.iter().any(|s| {
                (s.centre() - pose.centre()).norm() <= spacing
                    && s.rotation().angle_to(pose.rotation()) <= NEW_VIEW_ANGLE
            })
        };
        let keyframes = (first..self.keyframes.len())
            .filter_map(|id| {
                let k = &self.keyframes[id];
                let world_from_camera = match k.saved {
                    Some(pose) => pose,
                    // Only keyframes in the saved map's frame extend it, where it has none.
                    None if extended && self.root(k.map) != 0 => return None,
                    None if extended && mapped(corrected.get(k.frame)?) => return None,
                    None => *corrected.get(k.frame)?,
                };
                Some(SavedKeyframe {
                    frame: k.frame,
                    world_from_camera,
                    descriptors: self.index.descriptors(id as u32).to_vec(),
                    points: k.points.clone(),
                })
            })
            .collect();
        SavedMap {
            camera,
            config,
            keyframes,
        }
    }
}
