//! Place recognition on the rendered loop drive: every 8th frame is a place; in the second
//! lap each place should be retrieved as the first lap's place nearest to it, and places of
//! the first lap, which revisits nothing, should find nothing alike.
//!
//! `MONOCLE_LOOP_FRAMES` (default 800, at 320x240) sets the drive's length; the figures are
//! printed (`--nocapture`) for `docs/map.md`.

use image::GrayImage;
use monocle_features::{describe, BriefPattern, Descriptor, GridParams};
use monocle_map::{PlaceIndex, PlaceMatch, QueryWorkspace};
use monocle_sim::{Motion, SimConfig, SimSequence};

/// Frames between places.
const EVERY: usize = 8;
/// Places of the last this many are never a loop: they are the current stretch of road.
const RECENT: usize = 20;

/// The descriptors of a frame's grid corners, as the pipeline takes them: on the second
/// level of the frame's pyramid (half size, smoothed by the pyramid's binomial filter).
fn describe_frame(image: &GrayImage, pattern: &BriefPattern) -> Vec<Descriptor> {
    let params = GridParams {
        rows: 6,
        cols: 8,
        per_cell: 8,
        ..GridParams::default()
    };
    let corners = monocle_features::detect_grid(image, None, &[], &params).unwrap();
    let pyramid = monocle_tracking::Pyramid::new(image, 2);
    let level = &pyramid.levels()[1];
    let half = GrayImage::from_fn(level.width as u32, level.height as u32, |x, y| {
        image::Luma([(level.at(x as usize, y as usize) + 0.5).clamp(0.0, 255.0) as u8])
    });
    let points: Vec<_> = corners.iter().map(|c| (c.x / 2.0, c.y / 2.0)).collect();
    describe(&half, &points, pattern)
        .into_iter()
        .flatten()
        .collect()
}

#[test]
fn second_lap_places_find_the_first_laps_and_first_lap_ones_find_nothing() {
    let frames: usize = std::env::var("MONOCLE_LOOP_FRAMES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(800);
    let (width, height) = if frames > 800 { (640, 480) } else { (320, 240) };
    let seq = SimSequence::new(&SimConfig {
        motion: Motion::Loop,
        frames,
        width,
        height,
        ..SimConfig::default()
    })
    .unwrap();
    let pattern = BriefPattern::standard();
    let mut index = PlaceIndex::new();
    let (mut ws, mut found) = (QueryWorkspace::default(), Vec::<PlaceMatch>::new());
    let place_frames: Vec<usize> = (0..frames).step_by(EVERY).collect();
    // Per query place: the best older match (place, similarity, similarity to the previous
    // place), and whether a true revisit exists.
    let mut rows = Vec::new();
    for (p, &f) in place_frames.iter().enumerate() {
        let d = describe_frame(&seq.render(f).unwrap(), &pattern);
        let eligible = |q: u32| (q as usize) + RECENT < p;
        index.query(&d, eligible, 1, &mut ws, &mut found);
        let best = found.first().copied();
        index.query(&d, |q| q as usize + 1 == p, 1, &mut ws, &mut found);
        let neighbour = found.first().map_or(0.0, |m| m.similarity);
        index.add(&d);
        // The truth: the nearest older place beyond the recent ones, if within 3 m and 20°.
        let pose = &seq.poses()[f];
        let truth = (0..p.saturating_sub(RECENT))
            .map(|q| {
                let other = &seq.poses()[place_frames[q]];
                let dist = (other.centre() - pose.centre()).norm();
                let angle = other.rotation().angle_to(pose.rotation());
                (q, dist, angle)
            })
            .filter(|&(_, dist, angle)| dist < 3.0 && angle < 20f64.to_radians())
            .min_by(|a, b| a.1.total_cmp(&b.1));
        rows.push((p, best, neighbour, truth));
    }
    // A retrieved place is right when it is within 2 places (16 frames, 8 m) of the truth.
    let right = |best: Option<PlaceMatch>, truth: Option<(usize, f64, f64)>| match (best, truth) {
        (Some(b), Some(t)) => (b.place as usize).abs_diff(t.0) <= 2,
        _ => false,
    };
    let revisits = rows.iter().filter(|r| r.3.is_some()).count();
    let first_right = rows.iter().filter(|r| right(r.1, r.3)).count();
    println!(
        "{} places, {revisits} revisits; the first retrieved is right for {first_right}",
        rows.len()
    );
    // Accepting a match when its similarity is at least `ratio` times the previous place's.
    println!("ratio  accepted  right  precision  recall");
    for ratio in [0.5f32, 0.8, 1.0, 1.2, 1.5, 2.0] {
        let accepted: Vec<_> = rows
            .iter()
            .filter(|r| r.1.is_some_and(|b| b.similarity >= ratio * r.2))
            .collect();
        let good = accepted.iter().filter(|r| right(r.1, r.3)).count();
        println!(
            "{ratio:5.2}  {:8}  {good:5}  {:9.3}  {:6.3}",
            accepted.len(),
            good as f64 / accepted.len().max(1) as f64,
            good as f64 / revisits.max(1) as f64
        );
    }
    // The best similarity a first-lap place (no revisit) ever reached, relative to its
    // neighbour's, against the lowest of the right second-lap matches.
    let false_best = rows
        .iter()
        .filter(|r| r.3.is_none())
        .filter_map(|r| r.1.map(|b| b.similarity / r.2.max(1e-6)))
        .fold(0.0f32, f32::max);
    let mut right_ratios: Vec<f32> = rows
        .iter()
        .filter(|r| right(r.1, r.3))
        .map(|r| r.1.unwrap().similarity / r.2.max(1e-6))
        .collect();
    right_ratios.sort_by(f32::total_cmp);
    println!(
        "no-revisit places: best ratio {false_best:.3}; right revisits: ratios from {:.3}, median {:.3}",
        right_ratios.first().copied().unwrap_or(0.0),
        right_ratios.get(right_ratios.len() / 2).copied().unwrap_or(0.0)
    );
    assert!(revisits > 10, "{revisits}");
    assert!(
        first_right as f64 >= 0.9 * revisits as f64,
        "{first_right} of {revisits}"
    );
    assert!(
        false_best < right_ratios[right_ratios.len() / 2],
        "a place with no revisit scores as a revisit"
    );
}
