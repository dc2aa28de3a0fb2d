//! Landmarks X (world points, each born from one track) and the window of recent frames with
//! every observation they made, for triangulation from many views and windowed BA.

use std::collections::VecDeque;

use nalgebra::{Point2, Point3};

/// One landmark.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapPoint {
    /// World position.
    pub position: Point3<f64>,
    /// Id of the track it was triangulated from.
    pub track: u64,
    /// Rejected by bundle adjustment (kept for the record, not used).
    pub bad: bool,
}

/// Every landmark of the run, addressable by its track id.
#[derive(Debug, Default, Clone)]
pub(crate) struct Map {
    pub points: Vec<MapPoint>,
    /// Landmark of each track id: looked up for every observation of every adjustment, so
    /// with a fast hash (ids are not attacker-chosen keys).
    by_track: rustc_hash::FxHashMap<u64, u32>,
    /// Marginalised out of the window: no longer adjusted.
    frozen: Vec<bool>,
}

impl Map {
    pub fn push(&mut self, position: Point3<f64>, track: u64) -> u32 {
        let index = self.points.len() as u32;
        self.points.push(MapPoint {
            position,
            track,
            bad: false,
        });
        self.frozen.push(false);
        self.by_track.insert(track, index);
        index
    }

    /// The usable landmark of a track, if any.
    pub fn of_track(&self, track: u64) -> Option<u32> {
        self.by_track
            .get(&track)
            .copied()
            .filter(|&l| !self.points[l as usize].bad)
    }

    /// The landmark of a track that bundle adjustment may move: usable and not marginalised.
    pub fn adjustable(&self, track: u64) -> Option<u32> {
        self.of_track(track).filter(|&l| !self.frozen[l as usize])
    }

    /// Takes a landmark out of bundle adjustment (it was marginalised).
    pub fn freeze(&mut self, landmark: u32) {
        self.frozen[landmark as usize] = true;
    }
}

/// What one frame saw: every track's pixel, sorted by track id.
#[derive(Debug, Clone, Default)]
pub(crate) struct FrameRecord {
    /// Frame index in the run.
    pub index: usize,
    /// (track id, pixel), ascending ids.
    pub observations: Vec<(u64, Point2<f64>)>,
}

impl FrameRecord {
    /// The pixel at which this frame saw `track`.
    pub fn find(&self, track: u64) -> Option<Point2<f64>> {
        self.observations
            .binary_search_by_key(&track, |o| o.0)
            .ok()
            .map(|i| self.observations[i].1)
    }
}

/// The last `capacity` frames.
#[derive(Debug, Clone, Default)]
pub(crate) struct Window {
    pub records: VecDeque<FrameRecord>,
    pub capacity: usize,
}

impl Window {
    /// An empty window of `capacity` frames.
    pub fn new(capacity: usize) -> Self {
        Self {
            records: VecDeque::new(),
            capacity,
        }
    }

    pub fn push(&mut self, record: FrameRecord) {
        self.records.push_back(record);
        while self.records.len() > self.capacity.max(1) {
            self.records.pop_front();
        }
    }
}
