//! The renderer, the motions and the camera models agree: a point on a surface seen in one
//! frame appears, at the pixel that the exact pose and camera model predict, with the same
//! brightness in another frame.

use image::GrayImage;
use monocle_camera::CameraModel;
use monocle_datasets::Dataset;
use monocle_sim::{CameraPreset, Motion, SimConfig, SimSequence};
use nalgebra::{Point2, Point3};

fn bilinear(img: &GrayImage, p: &Point2<f64>) -> Option<f64> {
    let (w, h) = (img.width() as f64, img.height() as f64);
    if p.x < 0.0 || p.y < 0.0 || p.x > w - 2.0 || p.y > h - 2.0 {
        return None;
    }
    let (x0, y0) = (p.x.floor() as u32, p.y.floor() as u32);
    let (ax, ay) = (p.x - x0 as f64, p.y - y0 as f64);
    let g = |x, y| img.get_pixel(x, y)[0] as f64;
    let top = g(x0, y0) * (1.0 - ax) + g(x0 + 1, y0) * ax;
    let bot = g(x0, y0 + 1) * (1.0 - ax) + g(x0 + 1, y0 + 1) * ax;
    Some(top * (1.0 - ay) + bot * ay)
}

/// Mean absolute brightness difference between frame 0 and frame `k` at corresponding pixels
/// (through the exact depth of the ground plane, which every motion sees), and the same for
/// shuffled pixels as a baseline.
fn photometric_error(seq: &SimSequence, k: usize) -> (f64, f64, usize) {
    let cam = seq.camera();
    let (a, b) = (seq.render(0).unwrap(), seq.render(k).unwrap());
    let (pa, pb) = (seq.poses()[0], seq.poses()[k]);
    let ground = seq.scene().ground_y;
    let (mut err, mut base, mut n) = (0.0, 0.0, 0usize);
    for v in (cam.height() * 3 / 4..cam.height() - 4).step_by(3) {
        for u in (8..cam.width() - 8).step_by(5) {
            let px = Point2::new(u as f64, v as f64);
            let Some(ray) = cam.unproject(&px) else {
                continue;
            };
            let d = pa.transform_vector(&ray.into_inner());
            if d.y <= 1e-3 {
                continue;
            }
            let o = pa.centre();
            let p_world = o + d * ((ground - o.y) / d.y);
            // Skip points hidden behind a box in frame 0: the ground must be the nearest hit.
            if seq.scene().boxes.iter().any(|bx| {
                p_world.x > bx.min.x - 0.1
                    && p_world.x < bx.max.x + 0.1
                    && p_world.z > bx.min.z - 0.1
                    && p_world.z < bx.max.z + 0.1
            }) {
                continue;
            }
            let p_cam = pb.inverse().transform_point(&p_world);
            let Some(q) = cam.project(&Point3::from(p_cam.coords)) else {
                continue;
            };
            let (Some(ia), Some(ib)) = (bilinear(&a, &px), bilinear(&b, &q)) else {
                continue;
            };
            let shuffled = bilinear(
                &b,
                &Point2::new(q.x, (q.y + 37.0) % (cam.height() as f64 - 3.0)),
            )
            .unwrap_or(ib);
            err += (ia - ib).abs();
            base += (ia - shuffled).abs();
            n += 1;
        }
    }
    (err / n as f64, base / n as f64, n)
}

#[test]
fn exact_poses_predict_where_surfaces_reappear() {
    for camera in CameraPreset::ALL {
        for motion in [Motion::Forward, Motion::Sideways, Motion::Handheld] {
            let seq = SimSequence::new(&SimConfig {
                motion,
                frames: 4,
                width: 320,
                height: 240,
                camera,
                noise_sigma: 0.0,
                seed: 7,
                ..SimConfig::default()
            })
            .unwrap();
            let (err, base, n) = photometric_error(&seq, 3);
            eprintln!(
                "{camera:?} {motion}: photometric error {err:.2}, shuffled {base:.2}, {n} samples"
            );
            assert!(n > 100, "{camera:?} {motion}: only {n} samples");
            // Forward motion brings the ground closer, changing its prefilter (mip) level: the
            // brightness differs somewhat even at the exact correspondence.
            assert!(
                err < 0.25 * base,
                "{camera:?} {motion}: error {err:.2} vs shuffled {base:.2}"
            );
        }
    }
}

#[test]
fn rendering_is_deterministic_and_seeded() {
    let cfg = SimConfig {
        motion: Motion::Handheld,
        frames: 3,
        width: 160,
        height: 120,
        seed: 11,
        ..SimConfig::default()
    };
    let a = SimSequence::new(&cfg).unwrap();
    let b = SimSequence::new(&cfg).unwrap();
    assert_eq!(a.poses(), b.poses());
    assert_eq!(a.render(2).unwrap(), b.render(2).unwrap());
    let c = SimSequence::new(&SimConfig {
        seed: 12,
        ..cfg.clone()
    })
    .unwrap();
    assert_ne!(a.render(2).unwrap(), c.render(2).unwrap());
    assert!(SimSequence::new(&SimConfig {
        frames: 0,
        ..cfg.clone()
    })
    .is_err());
    assert!(SimSequence::new(&SimConfig {
        noise_sigma: f64::NAN,
        ..cfg
    })
    .is_err());
}

/// A blackout renders its frames black and leaves the others and the ground truth as they
/// were; a range outside the frames is refused.
#[test]
fn a_blackout_blanks_its_frames_only() {
    let cfg = SimConfig {
        motion: Motion::Loop,
        frames: 12,
        width: 160,
        height: 120,
        ..SimConfig::default()
    };
    let plain = SimSequence::new(&cfg).unwrap();
    let dark = SimSequence::new(&SimConfig {
        blackout: Some(4..7),
        ..cfg.clone()
    })
    .unwrap();
    assert_eq!(plain.poses(), dark.poses());
    for i in 0..12 {
        let img = dark.render(i).unwrap();
        if (4..7).contains(&i) {
            assert!(img.as_raw().iter().all(|&v| v == 0), "frame {i}");
        } else {
            assert_eq!(img, plain.render(i).unwrap(), "frame {i}");
        }
    }
    for bad in [5..5, 10..13] {
        let err = SimSequence::new(&SimConfig {
            blackout: Some(bad.clone()),
            ..cfg.clone()
        })
        .unwrap_err();
        assert!(err.to_string().contains("blackout"), "{bad:?}: {err}");
    }
}

#[test]
fn written_sequences_read_back_identically() {
    let cfg = SimConfig {
        motion: Motion::Sideways,
        frames: 5,
        width: 96,
        height: 64,
        camera: CameraPreset::RadialTangential,
        ..SimConfig::default()
    };
    let seq = SimSequence::new(&cfg).unwrap();
    let dir = tempfile::tempdir().unwrap();
    seq.write_dataset(dir.path()).unwrap();
    let ds = monocle_datasets::open_dataset(dir.path()).unwrap();
    assert_eq!(ds.len(), 5);
    assert_eq!(ds.camera(), seq.camera());
    assert_eq!(ds.ground_truth().unwrap(), seq.poses());
    assert_eq!(ds.timestamps(), seq.timestamps());
    assert_eq!(ds.frame(4).unwrap().image, seq.render(4).unwrap());
}

#[test]
fn frames_are_textured_everywhere() {
    // Every 32x32 block of a rendered frame has contrast: detectors find corners anywhere.
    for motion in Motion::ALL {
        let seq = SimSequence::new(&SimConfig {
            motion,
            frames: 1,
            width: 320,
            height: 240,
            noise_sigma: 0.0,
            ..SimConfig::default()
        })
        .unwrap();
        let img = seq.render(0).unwrap();
        for by in 0..240 / 32 {
            for bx in 0..320 / 32 {
                let vals: Vec<u8> = (0..32)
                    .flat_map(|y| (0..32).map(move |x| (x, y)))
                    .map(|(x, y)| img.get_pixel(bx * 32 + x, by * 32 + y)[0])
                    .collect();
                let (lo, hi) = (vals.iter().min().unwrap(), vals.iter().max().unwrap());
                assert!(
                    hi - lo > 20,
                    "{motion}: flat block at ({bx}, {by}): {lo}..{hi}"
                );
            }
        }
    }
}

#[test]
fn bags_read_back_the_rendered_frames_and_camera() {
    use monocle_datasets::{BagFormat, BagImages};
    for (camera, format, images) in [
        (
            CameraPreset::RadialTangential,
            BagFormat::Ros1,
            BagImages::Mono8,
        ),
        (CameraPreset::Fisheye, BagFormat::Ros2, BagImages::Png),
        (CameraPreset::VamrRadial, BagFormat::Ros1, BagImages::Jpeg),
        (CameraPreset::Pinhole, BagFormat::Ros2, BagImages::Mono8),
    ] {
        let cfg = SimConfig {
            motion: Motion::Sideways,
            frames: 4,
            width: 96,
            height: 64,
            camera,
            ..SimConfig::default()
        };
        let seq = SimSequence::new(&cfg).unwrap();
        let dir = tempfile::tempdir().unwrap();
        monocle_datasets::write_bag(&seq, dir.path(), format, images).unwrap();
        let ds = monocle_datasets::open_dataset(dir.path()).unwrap();
        let what = format!("{camera:?} {format:?} {images:?}");
        assert_eq!(ds.len(), 4, "{what}");
        // The camera info (or, for the VAMR model ROS has no name for, K.txt + camera.toml).
        assert_eq!(ds.camera(), seq.camera(), "{what}");
        assert_eq!(ds.ground_truth().unwrap(), seq.poses(), "{what}");
        // Stamps: exact nanoseconds from a EuRoC-sized epoch, 0.1 s apart.
        assert_eq!(
            ds.timestamps()[1].as_str(),
            "1403636579.863555584",
            "{what}"
        );
        for i in 0..4 {
            let (a, b) = (ds.frame(i).unwrap().image, seq.render(i).unwrap());
            if images == BagImages::Jpeg {
                let err: f64 = a
                    .iter()
                    .zip(b.iter())
                    .map(|(p, q)| (f64::from(*p) - f64::from(*q)).abs())
                    .sum::<f64>()
                    / a.len() as f64;
                assert!(
                    err < 3.0,
                    "{what}: JPEG off by {err} grey levels on average"
                );
            } else {
                assert_eq!(a, b, "{what} frame {i}");
            }
        }
    }
}
