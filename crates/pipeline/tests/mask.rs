//! A mask keeps corners and tracks off its black pixels; a mask that does not fit, or leaves
//! nothing, is an error.

use image::GrayImage;
use monocle_datasets::Dataset;
use monocle_pipeline::{FrameStatus, PipelineConfig, PipelineError, VisualOdometry};
use monocle_sim::{Motion, SimConfig, SimSequence};

fn sequence() -> SimSequence {
    SimSequence::new(&SimConfig {
        motion: Motion::Forward,
        frames: 40,
        ..SimConfig::default()
    })
    .unwrap()
}

#[test]
fn no_track_lives_on_the_black_part_of_the_mask() {
    let seq = sequence();
    let (w, h) = (seq.camera().width(), seq.camera().height());
    // The left third black, as a robot's wheel in view would be.
    let mask = GrayImage::from_fn(w, h, |x, _| image::Luma([if x < w / 3 { 0 } else { 255 }]));
    let mut vo =
        VisualOdometry::with_mask(seq.camera().clone(), PipelineConfig::default(), Some(&mask))
            .unwrap();
    let mut tracked = 0;
    for i in 0..seq.len() {
        let r = vo.process(&seq.frame(i).unwrap().image).unwrap();
        tracked += usize::from(r.status == FrameStatus::Tracked);
        for t in vo.tracks() {
            // Off the black part, by the mask's margin.
            assert!(
                t.pixel.x >= (w / 3) as f64 + 3.5,
                "frame {i}: a track at {:?}",
                t.pixel
            );
        }
    }
    assert!(tracked > 20, "only {tracked} frames tracked with the mask");
    // Without the mask the same frames have tracks on the left third: the mask is what
    // keeps them off.
    let mut free = VisualOdometry::new(seq.camera().clone(), PipelineConfig::default()).unwrap();
    free.process(&seq.frame(0).unwrap().image).unwrap();
    assert!(free.tracks().any(|t| t.pixel.x < (w / 3) as f64));
}

/// Frame `i` of `seq` with a high-contrast checkered block moving across the left half (as a
/// robot's arm or a passer-by would), kept 40 px off the half's edge.
fn with_moving_object(seq: &SimSequence, i: usize) -> GrayImage {
    let mut img = seq.frame(i).unwrap().image;
    let (w, h) = img.dimensions();
    let size = 90;
    let span = w / 2 - 40 - size;
    let x0 = (i as u32 * 7) % span;
    let y0 = (h - size) / 2 + ((i as u32 * 3) % 60);
    for y in y0..y0 + size {
        for x in x0..x0 + size {
            let dark = ((x - x0) / 15 + (y - y0) / 15).is_multiple_of(2);
            img.put_pixel(x, y, image::Luma([if dark { 10 } else { 245 }]));
        }
    }
    img
}

/// The camera positions of a run of `frames` through a VO with the left half masked.
fn masked_run(
    seq: &SimSequence,
    frames: impl Fn(usize) -> GrayImage,
) -> Vec<monocle_pipeline::WorldFromCamera> {
    let (w, h) = (seq.camera().width(), seq.camera().height());
    let mask = GrayImage::from_fn(w, h, |x, _| image::Luma([if x < w / 2 { 0 } else { 255 }]));
    let mut vo =
        VisualOdometry::with_mask(seq.camera().clone(), PipelineConfig::default(), Some(&mask))
            .unwrap();
    for i in 0..seq.len() {
        vo.process(&frames(i)).unwrap();
        for t in vo.tracks() {
            assert!(
                t.pixel.x >= (w / 2) as f64 + 3.5,
                "frame {i}: a track at {:?}",
                t.pixel
            );
        }
    }
    vo.trajectory().to_vec()
}

#[test]
fn a_moving_object_under_the_mask_starts_no_track_and_leaves_the_trajectory_alone() {
    use monocle_eval::{absolute_trajectory_error, Alignment};
    let seq = sequence();
    let clean = masked_run(&seq, |i| seq.frame(i).unwrap().image);
    let busy = masked_run(&seq, |i| with_moving_object(&seq, i));
    let gt = seq.poses();
    let ate = |t: &[monocle_pipeline::WorldFromCamera]| {
        absolute_trajectory_error(t, gt, Alignment::Sim3)
            .unwrap()
            .translation
            .rmse
    };
    let (a, b) = (ate(&clean), ate(&busy));
    // The object changes only what the coarse pyramid levels see near the mask's edge, and
    // a run answers any change of its windows by a few per cent (0.01730 against 0.01728 m
    // when first measured, 0.01575 against 0.01619 m once the tracker took its templates'
    // gradients from the templates; 27 % apart while the detector's quality floor still
    // took the strongest response under the mask).
    assert!(
        (a - b).abs() <= 0.05 * a.max(1e-3),
        "ATE {a} without the object, {b} with it"
    );
    // Without the mask the object is tracked: it is the mask that keeps it out.
    let mut free = VisualOdometry::new(seq.camera().clone(), PipelineConfig::default()).unwrap();
    free.process(&with_moving_object(&seq, 0)).unwrap();
    let w = seq.camera().width() as f64;
    assert!(free.tracks().any(|t| t.pixel.x < w / 2.0 - 40.0));
}

#[test]
fn a_mask_that_does_not_fit_or_leaves_nothing_is_an_error() {
    let seq = sequence();
    let (w, h) = (seq.camera().width(), seq.camera().height());
    let new = |mask: &GrayImage| {
        VisualOdometry::with_mask(seq.camera().clone(), PipelineConfig::default(), Some(mask))
            .err()
            .map(|e| e.to_string())
    };
    let small = GrayImage::from_pixel(w / 2, h, image::Luma([255]));
    let e = new(&small).unwrap();
    assert!(
        e.contains(&format!("{}x{h}", w / 2)) && e.contains(&format!("{w}x{h}")),
        "{e}"
    );
    let black = GrayImage::new(w, h);
    assert!(new(&black).unwrap().contains("nothing to track"));
    // A white speck smaller than the margin leaves nothing once eroded.
    let mut speck = GrayImage::new(w, h);
    speck.put_pixel(w / 2, h / 2, image::Luma([255]));
    assert!(matches!(
        VisualOdometry::with_mask(
            seq.camera().clone(),
            PipelineConfig::default(),
            Some(&speck)
        ),
        Err(PipelineError::MaskEmpty { .. })
    ));
    // Grey levels: 128 and above are white.
    let grey = GrayImage::from_pixel(w, h, image::Luma([128]));
    assert!(new(&grey).is_none());
}
