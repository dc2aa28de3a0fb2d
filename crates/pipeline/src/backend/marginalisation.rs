//! The window's memory: when the oldest keyframe leaves the window, it and the landmarks it
//! saw that are no longer tracked are marginalised into a prior on the keyframes that remain
//! (`monocle_optim::marginalise`), instead of being forgotten. Its observations of landmarks
//! still tracked are dropped, so that nothing is counted twice; the marginalised landmarks
//! stay in the map for localisation but leave bundle adjustment for good.

use std::collections::HashSet;

use monocle_optim::{marginalise, PosePrior, RobustLoss};

use super::Backend;
use crate::config::BaConfig;
use crate::frontend::{Tracks, CANDIDATE};

/// The prior on keyframes of the window, by frame index.
#[derive(Debug, Clone)]
pub(crate) struct WindowPrior {
    /// The frame of each of the prior's cameras.
    pub frames: Vec<usize>,
    /// The prior, its `cameras` numbered as `frames` (rewritten for each problem).
    pub prior: PosePrior,
}

impl WindowPrior {
    /// The prior with its cameras numbered by position in `window_frames`; `None` if one of
    /// its frames is not there.
    pub fn for_window(&self, window_frames: &[usize]) -> Option<PosePrior> {
        let cameras = self
            .frames
            .iter()
            .map(|f| window_frames.iter().position(|w| w == f))
            .collect::<Option<Vec<usize>>>()?;
        Some(PosePrior {
            cameras,
            ..self.prior.clone()
        })
    }
}

impl Backend {
    /// Marginalises the window's oldest keyframe before it is dropped (see the module).
    pub fn marginalise_oldest(&mut self, tracks: &Tracks, cfg: &BaConfig) {
        if self.window.records.len() < 2 {
            return;
        }
        let Some((mut job, frames)) = self.window_problem(vec![]) else {
            return;
        };
        let alive: HashSet<u32> = tracks
            .landmark
            .iter()
            .copied()
            .filter(|&l| l != CANDIDATE)
            .collect();
        let alive_point: Vec<bool> = job.keys.iter().map(|l| alive.contains(l)).collect();
        let mut gone = vec![false; job.keys.len()];
        for o in &job.problem.observations {
            if o.camera == 0 && !alive_point[o.point] {
                gone[o.point] = true;
            }
        }
        job.problem
            .observations
            .retain(|o| !(o.camera == 0 && alive_point[o.point]));
        let points: Vec<usize> = (0..gone.len()).filter(|&j| gone[j]).collect();
        let loss = RobustLoss::Huber(cfg.huber);
        match marginalise(&job.problem, &self.camera, &loss, 0, &points) {
            Ok(Some(prior)) => {
                self.prior = Some(WindowPrior {
                    frames: prior.cameras.iter().map(|&c| frames[c]).collect(),
                    prior,
                });
                for &j in &points {
                    self.map.freeze(job.keys[j]);
                }
            }
            Ok(None) => {}
            Err(e) => {
                tracing::warn!(frame = frames[0], "marginalisation failed: {e}");
                self.prior = None;
            }
        }
    }
}
