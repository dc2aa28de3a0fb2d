//! End-to-end tests of the `monocle` command line.

mod common;

use common::text as text_of;
use common::{data_dir, monocle, text};

fn line<'a>(stdout: &'a str, key: &str) -> &'a str {
    stdout
        .lines()
        .find(|l| l.starts_with(key))
        .unwrap_or_else(|| panic!("no '{key}' line in:\n{stdout}"))
}

#[test]
fn info_describes_parking() {
    let Some(data) = data_dir() else { return };
    let out = monocle(&["info", data.join("parking").to_str().unwrap()]);
    let (stdout, stderr) = text(&out);
    assert!(out.status.success(), "{stderr}");
    assert!(line(&stdout, "frames:").ends_with(" 599"), "{stdout}");
    assert!(
        line(&stdout, "resolution:").ends_with(" 640x480"),
        "{stdout}"
    );
    assert!(
        line(&stdout, "intrinsics:").ends_with("fx 331.37 fy 369.568 cx 320 cy 240"),
        "{stdout}"
    );
    assert!(
        line(&stdout, "ground truth:").contains("yes (599 poses"),
        "{stdout}"
    );
    assert!(line(&stdout, "decoded:").contains("599 frames"), "{stdout}");
}

#[test]
fn info_describes_kitti() {
    let Some(data) = data_dir() else { return };
    let out = monocle(&["info", data.join("kitti06_first51").to_str().unwrap()]);
    let (stdout, stderr) = text(&out);
    assert!(out.status.success(), "{stderr}");
    assert!(line(&stdout, "frames:").ends_with(" 51"), "{stdout}");
    assert!(
        line(&stdout, "resolution:").ends_with(" 1226x370"),
        "{stdout}"
    );
    assert!(
        line(&stdout, "intrinsics:").ends_with("fx 707.0912 fy 707.0912 cx 601.8873 cy 183.1104"),
        "{stdout}"
    );
    assert!(
        line(&stdout, "timestamps:").starts_with("timestamps:   yes"),
        "{stdout}"
    );
    assert!(
        line(&stdout, "ground truth:").contains("yes (51 poses"),
        "{stdout}"
    );
}

#[test]
fn rendered_sequences_read_back() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("seq");
    let out = monocle(&[
        "render",
        "--motion",
        "stop-and-go",
        "--frames",
        "12",
        "--width",
        "160",
        "--height",
        "120",
        "--camera",
        "fisheye",
        out_dir.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text(&out).1);
    let out = monocle(&["info", out_dir.to_str().unwrap()]);
    let (stdout, stderr) = text(&out);
    assert!(out.status.success(), "{stderr}");
    assert!(line(&stdout, "frames:").ends_with(" 12"), "{stdout}");
    assert!(
        line(&stdout, "resolution:").ends_with(" 160x120"),
        "{stdout}"
    );
    assert!(
        line(&stdout, "intrinsics:").ends_with("fx 50 fy 50 cx 79.5 cy 59.5"),
        "{stdout}"
    );
    assert!(
        line(&stdout, "camera:").starts_with("camera:       kannala-brandt"),
        "{stdout}"
    );
    assert!(
        line(&stdout, "ground truth:").contains("yes (12 poses"),
        "{stdout}"
    );
}

/// A small valid dataset to corrupt.
fn small_dataset() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let out = monocle(&[
        "render",
        "--motion",
        "sideways",
        "--frames",
        "4",
        "--width",
        "64",
        "--height",
        "48",
        dir.path().to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text(&out).1);
    dir
}

fn assert_fails_naming(dir: &std::path::Path, file: &str) {
    let out = monocle(&["info", dir.to_str().unwrap()]);
    let (stdout, stderr) = text(&out);
    assert!(
        !out.status.success(),
        "info succeeded on a corrupt dataset:\n{stdout}"
    );
    assert!(
        stderr.contains(file),
        "the message does not name {file}: {stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[test]
fn corrupt_datasets_fail_with_the_file_named() {
    let d = small_dataset();
    let png = d.path().join("images/000002.png");
    let bytes = std::fs::read(&png).unwrap();
    std::fs::write(&png, &bytes[..bytes.len() * 2 / 3]).unwrap();
    assert_fails_naming(d.path(), "000002.png");

    let d = small_dataset();
    let poses = std::fs::read_to_string(d.path().join("poses.txt")).unwrap();
    let mut lines: Vec<String> = poses.lines().map(str::to_string).collect();
    let last = lines[2].rsplit_once(' ').unwrap().0.to_string();
    lines[2] = last;
    std::fs::write(d.path().join("poses.txt"), lines.join("\n")).unwrap();
    assert_fails_naming(d.path(), "poses.txt:3");

    let d = small_dataset();
    std::fs::remove_file(d.path().join("K.txt")).unwrap();
    assert_fails_naming(d.path(), "K.txt");

    let out = monocle(&["info", "/nonexistent/monocle/dataset"]);
    assert!(!out.status.success());
    assert!(text(&out).1.contains("/nonexistent/monocle/dataset"));
}

#[test]
fn help_documents_every_subcommand() {
    let out = monocle(&["--help"]);
    let (stdout, _) = text(&out);
    assert!(out.status.success());
    for cmd in ["render", "info"] {
        assert!(stdout.contains(cmd), "{stdout}");
    }
    let out = monocle(&["render", "--help"]);
    assert!(text(&out).0.contains("--motion"));
    let out = monocle(&["render", "--motion", "teleport", "x"]);
    assert!(!out.status.success());
    assert!(text(&out).1.contains("unknown motion"));
}

#[test]
fn ba_solves_a_rendered_bal_problem_and_rejects_a_broken_one() {
    use monocle_optim::bal::{bal_string, parse_bal};
    use monocle_optim::synthetic::perturb;
    let seq = monocle_sim::SimSequence::new(&monocle_sim::SimConfig {
        motion: monocle_sim::Motion::Sideways,
        frames: 8,
        ..Default::default()
    })
    .unwrap();
    let text = seq.bal_text(400, 0.3, 1).unwrap();
    // Perturb every pose but the first two (which `--fix 2` holds) and the points.
    let mut bal = parse_bal("rendered", &text).unwrap();
    bal.problem.fixed_cameras = (0..bal.problem.cameras.len()).map(|i| i < 2).collect();
    perturb(&mut bal.problem, 4);
    bal.problem.fixed_cameras.clear();
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("window.bal");
    std::fs::write(&file, bal_string(&bal)).unwrap();
    let out = monocle(&["ba", file.to_str().unwrap(), "--fix", "2"]);
    let (stdout, stderr) = text_of(&out);
    assert!(out.status.success(), "{stderr}");
    let rms = |key: &str| -> f64 {
        let l = line(&stdout, key);
        l.split("RMS ")
            .nth(1)
            .unwrap()
            .split(' ')
            .next()
            .unwrap()
            .parse()
            .unwrap()
    };
    // 0.3 px noise per coordinate: the error norm's RMS is about 0.42 px at the optimum.
    assert!(rms("initial") > 3.0 && rms("final") < 0.45, "{stdout}");
    std::fs::write(&file, "2 1 1\n0 0 1.0\n").unwrap();
    let out = monocle(&["ba", file.to_str().unwrap()]);
    assert!(!out.status.success());
    assert!(text_of(&out).1.contains("window.bal"));
}

/// `monocle run` on a rendered sequence writes the four outputs with one line per frame,
/// byte-identical on a second run, and prints the summary with the error.
#[test]
fn run_writes_trajectory_map_and_stats_deterministically() {
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("seq");
    let out = monocle(&[
        "render",
        "--motion",
        "sideways",
        "--frames",
        "40",
        seq.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text_of(&out).1);
    let run = |name: &str| {
        let o = dir.path().join(name);
        let out = monocle(&["run", seq.to_str().unwrap(), "--out", o.to_str().unwrap()]);
        let (stdout, stderr) = text(&out);
        assert!(out.status.success(), "{stderr}");
        assert!(
            stdout.contains("40 frames") && stdout.contains("ATE"),
            "{stdout}"
        );
        o
    };
    let (a, b) = (run("a"), run("b"));
    let tum = std::fs::read_to_string(a.join("trajectory.tum")).unwrap();
    assert_eq!(tum.lines().count(), 40);
    // Timestamps of the rendered sequence: frame i at i / fps.
    assert!(
        tum.starts_with("0 ") || tum.starts_with("0.0"),
        "{}",
        &tum[..40.min(tum.len())]
    );
    let kitti = std::fs::read_to_string(a.join("trajectory.kitti")).unwrap();
    assert_eq!(kitti.lines().count(), 40);
    assert!(kitti.lines().all(|l| l.split_whitespace().count() == 12));
    let stats: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(a.join("stats.json")).unwrap()).unwrap();
    assert_eq!(stats["frames"], 40);
    assert!(stats["ms_per_frame"]["median_ms"].as_f64().unwrap() > 0.0);
    assert!(
        stats["ate_sim3"]["rmse"].as_f64().unwrap() < 0.02,
        "{stats}"
    );
    let ply = std::fs::read(a.join("map.ply")).unwrap();
    assert!(ply.starts_with(b"ply\n"));
    // With ground truth: eval.json, the plots (PNG) and the self-contained report.
    let eval: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(a.join("eval.json")).unwrap()).unwrap();
    assert_eq!(eval["ate"]["rmse"], stats["ate_sim3"]["rmse"]);
    for png in ["trajectory.png", "error.png", "counts.png"] {
        let bytes = std::fs::read(a.join(png)).unwrap();
        assert!(bytes.starts_with(b"\x89PNG"), "{png}");
    }
    let html = std::fs::read_to_string(a.join("report.html")).unwrap();
    assert_eq!(html.matches("data:image/png;base64,").count(), 3);
    assert!(html.contains("Accuracy") && html.contains("[mapping]"));
    for f in ["trajectory.tum", "trajectory.kitti", "map.ply"] {
        assert_eq!(
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
            "{f} differs"
        );
    }
    // A frame range keeps the dataset's frame numbering in the outputs.
    let o = dir.path().join("range");
    let out = monocle(&[
        "run",
        seq.to_str().unwrap(),
        "--frames",
        "10..30",
        "--out",
        o.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text_of(&out).1);
    assert_eq!(
        std::fs::read_to_string(o.join("trajectory.tum"))
            .unwrap()
            .lines()
            .count(),
        20
    );
}

/// `--viz DIR --viz-every N` writes one screencast PNG per N frames.
#[test]
fn run_writes_the_screencast_view() {
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("seq");
    assert!(monocle(&[
        "render",
        "--motion",
        "forward",
        "--frames",
        "12",
        seq.to_str().unwrap()
    ])
    .status
    .success());
    let viz = dir.path().join("viz");
    let out = monocle(&[
        "run",
        seq.to_str().unwrap(),
        "--out",
        dir.path().join("out").to_str().unwrap(),
        "--viz",
        viz.to_str().unwrap(),
        "--viz-every",
        "5",
        "--quiet",
    ]);
    let (stdout, stderr) = text(&out);
    assert!(out.status.success(), "{stderr}");
    assert!(stdout.contains("viz: 3 frames"), "{stdout}");
    let frame = image::open(viz.join("frame_000002.png")).unwrap();
    assert_eq!((frame.width(), frame.height()), (1280, 800));
}

/// Bad input exits non-zero with a message naming the problem, and never panics.
#[test]
fn run_rejects_bad_input_clearly() {
    let dir = tempfile::tempdir().unwrap();
    let fails = |args: &[&str], needle: &str| {
        let out = monocle(args);
        let (_, stderr) = text(&out);
        assert!(!out.status.success(), "{args:?} succeeded");
        assert!(stderr.contains(needle), "{args:?}: {stderr}");
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
    };
    let missing = dir.path().join("nope");
    fails(&["run", missing.to_str().unwrap()], "nope");
    let empty = dir.path().join("empty");
    std::fs::create_dir_all(empty.join("images")).unwrap();
    std::fs::write(empty.join("K.txt"), "500 0 320\n0 500 240\n0 0 1\n").unwrap();
    fails(&["run", empty.to_str().unwrap()], "image");
    let seq = dir.path().join("seq");
    assert!(monocle(&["render", "--frames", "3", seq.to_str().unwrap()])
        .status
        .success());
    let cfg = dir.path().join("bad.toml");
    std::fs::write(&cfg, "[mapping]\nmax_reprojection = -1.0\n").unwrap();
    fails(
        &[
            "run",
            seq.to_str().unwrap(),
            "--config",
            cfg.to_str().unwrap(),
        ],
        "mapping.max_reprojection",
    );
    // A grid finer than the image allows: an error naming the key, not 240 GB.
    std::fs::write(&cfg, "[features]\nrows = 100000\ncols = 100000\n").unwrap();
    fails(
        &[
            "run",
            seq.to_str().unwrap(),
            "--config",
            cfg.to_str().unwrap(),
        ],
        "features.rows",
    );
    std::fs::write(&cfg, "[mapping]\nalpha = 2.0\n").unwrap();
    fails(
        &[
            "run",
            seq.to_str().unwrap(),
            "--config",
            cfg.to_str().unwrap(),
        ],
        "alpha",
    );
    fails(
        &["run", seq.to_str().unwrap(), "--frames", "5..2"],
        "frame range",
    );
    fails(
        &[
            "run",
            seq.to_str().unwrap(),
            "--viz",
            "v",
            "--viz-every",
            "0",
        ],
        "viz-every",
    );
    // An --out that cannot hold the outputs fails before the first frame, naming the path.
    let file = dir.path().join("a-file");
    std::fs::write(&file, "x").unwrap();
    fails(
        &[
            "run",
            seq.to_str().unwrap(),
            "--out",
            file.to_str().unwrap(),
        ],
        "is not a folder",
    );
    let below_file = file.join("out");
    fails(
        &[
            "run",
            seq.to_str().unwrap(),
            "--out",
            below_file.to_str().unwrap(),
        ],
        "cannot create the folder",
    );
    fails(
        &["run", seq.to_str().unwrap(), "--frames", "10..20"],
        "selects no frame",
    );
}

/// A config that passes validation runs, whatever the image size: pyramid levels too small
/// for the KLT window are dropped instead of crashing the tracker.
#[test]
fn large_windows_and_deep_pyramids_run_on_small_and_real_images() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("deep.toml");
    let seq = dir.path().join("seq");
    let rendered = monocle(&[
        "render",
        "--frames",
        "6",
        "--width",
        "64",
        "--height",
        "64",
        seq.to_str().unwrap(),
    ]);
    assert!(rendered.status.success(), "{}", text(&rendered).1);
    let run = |dataset: &str, levels: u32, frames: &str| {
        std::fs::write(
            &cfg,
            format!("[tracking]\nlevels = {levels}\nwindow = 51\n"),
        )
        .unwrap();
        let out_dir = dir.path().join(format!("out{levels}"));
        let out = monocle(&[
            "run",
            dataset,
            "--quiet",
            "--frames",
            frames,
            "--config",
            cfg.to_str().unwrap(),
            "--out",
            out_dir.to_str().unwrap(),
        ]);
        let (_, stderr) = text(&out);
        assert!(out.status.success(), "{dataset} levels {levels}: {stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
    };
    run(seq.to_str().unwrap(), 3, "0..6");
    if let Some(data) = data_dir() {
        run(data.join("kitti06_first51").to_str().unwrap(), 5, "0..10");
    }
}

/// A sequence that never initialises (blank frames) reports no ATE rather than "ATE 0".
#[test]
fn a_run_that_never_initialises_reports_no_error_figure() {
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("seq");
    assert!(monocle(&["render", "--frames", "5", seq.to_str().unwrap()])
        .status
        .success());
    for f in std::fs::read_dir(seq.join("images")).unwrap() {
        let path = f.unwrap().path();
        let (w, h) = image::image_dimensions(&path).unwrap();
        image::GrayImage::new(w, h).save(&path).unwrap();
    }
    let out_dir = dir.path().join("out");
    let out = monocle(&[
        "run",
        seq.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    let (stdout, stderr) = text(&out);
    assert!(out.status.success(), "{stderr}");
    assert!(!stdout.contains("ATE"), "{stdout}");
    assert!(stderr.contains("no trajectory error"), "{stderr}");
    assert!(!out_dir.join("eval.json").exists());
}

/// `monocle demo` renders, runs and reports the error against the exact ground truth.
#[test]
fn demo_runs_on_a_rendered_sequence() {
    let dir = tempfile::tempdir().unwrap();
    let out = monocle(&[
        "demo",
        "--frames",
        "40",
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    let (stdout, stderr) = text(&out);
    assert!(out.status.success(), "{stderr}");
    assert!(stdout.contains("ATE"), "{stdout}");
    assert!(dir.path().join("trajectory.tum").is_file());
}

/// `monocle eval`: a copy of the ground truth moved by a similarity evaluates to ATE 0 under
/// Sim(3) alignment; a known offset gives that offset without alignment; and where evo is
/// installed, the ATE and RPE agree with `evo_ape` / `evo_rpe` to 1e-6.
#[test]
fn eval_measures_known_errors_and_agrees_with_evo() {
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("seq");
    assert!(monocle(&[
        "render",
        "--motion",
        "handheld",
        "--frames",
        "40",
        seq.to_str().unwrap()
    ])
    .status
    .success());
    let gt = std::fs::read_to_string(seq.join("poses.txt")).unwrap();
    // Scale by 2, shift, and offset by (0.1, 0, 0): the Sim(3) copy and the offset copy.
    let transform = |scale: f64, offset: f64| -> String {
        gt.lines()
            .map(|l| {
                let v: Vec<f64> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
                let mut w = v.clone();
                for (k, t) in [(3, 1.0 + offset), (7, -2.0), (11, 0.5)] {
                    w[k] = scale * v[k] + t;
                }
                w.iter()
                    .map(|x| format!("{x}"))
                    .collect::<Vec<_>>()
                    .join(" ")
            })
            .collect::<Vec<_>>()
            .join("\n")
    };
    let sim = dir.path().join("sim.txt");
    std::fs::write(&sim, transform(2.0, 0.0)).unwrap();
    let out = monocle(&[
        "eval",
        sim.to_str().unwrap(),
        seq.join("poses.txt").to_str().unwrap(),
    ]);
    let (stdout, stderr) = text(&out);
    assert!(out.status.success(), "{stderr}");
    let rmse = |s: &str| -> f64 {
        let l = line(s, "ATE   rmse");
        l.split_whitespace().nth(2).unwrap().parse().unwrap()
    };
    assert!(rmse(&stdout) < 1e-9, "{stdout}");
    assert!(
        line(&stdout, "poses").contains("scale 0.500000"),
        "{stdout}"
    );
    // Unaligned, a copy shifted by (1.1, -2, 0.5) is off by that vector at every pose.
    let shifted = dir.path().join("shifted.txt");
    std::fs::write(&shifted, transform(1.0, 0.1)).unwrap();
    let out = monocle(&[
        "eval",
        shifted.to_str().unwrap(),
        seq.join("poses.txt").to_str().unwrap(),
        "--align",
        "none",
    ]);
    let expected = (1.1f64 * 1.1 + 4.0 + 0.25).sqrt();
    assert!(
        (rmse(&text(&out).0) - expected).abs() < 1e-6,
        "{}",
        text(&out).0
    );

    // evo, where installed, on a run of the pipeline (TUM both sides).
    let evo = std::process::Command::new("evo_ape").arg("--help").output();
    if !evo.is_ok_and(|o| o.status.success()) {
        eprintln!("skipped the evo comparison: evo_ape is not installed (pip install evo)");
        return;
    }
    let run = dir.path().join("run");
    assert!(
        monocle(&["run", seq.to_str().unwrap(), "--out", run.to_str().unwrap()])
            .status
            .success()
    );
    let est = run.join("trajectory.tum");
    // The ground truth in TUM, with the same timestamps (frame i at i / fps).
    let stamps: Vec<String> = std::fs::read_to_string(&est)
        .unwrap()
        .lines()
        .map(|l| l.split_whitespace().next().unwrap().to_string())
        .collect();
    let gt_tum: String = gt
        .lines()
        .zip(&stamps)
        .map(|(l, t)| {
            let v: Vec<f64> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
            let r = nalgebra::Matrix3::new(v[0], v[1], v[2], v[4], v[5], v[6], v[8], v[9], v[10]);
            let q = nalgebra::UnitQuaternion::from_matrix(&r);
            format!(
                "{t} {} {} {} {} {} {} {}\n",
                v[3], v[7], v[11], q.i, q.j, q.k, q.w
            )
        })
        .collect();
    let gt_path = dir.path().join("gt.tum");
    std::fs::write(&gt_path, gt_tum).unwrap();
    let ours = text(&monocle(&[
        "eval",
        est.to_str().unwrap(),
        gt_path.to_str().unwrap(),
    ]))
    .0;
    let evo_rmse = |tool: &str| -> f64 {
        let out = std::process::Command::new(tool)
            .args([
                "tum",
                gt_path.to_str().unwrap(),
                est.to_str().unwrap(),
                "-as",
            ])
            .output()
            .unwrap();
        let s = String::from_utf8_lossy(&out.stdout).to_string();
        let l = s
            .lines()
            .find(|l| l.trim_start().starts_with("rmse"))
            .unwrap_or_else(|| panic!("{tool}: {s}"));
        l.split_whitespace().nth(1).unwrap().parse().unwrap()
    };
    let ape = evo_rmse("evo_ape");
    assert!(
        (rmse(&ours) - ape).abs() < 1e-6,
        "ours {} evo {ape}\n{ours}",
        rmse(&ours)
    );
    let rpe: f64 = line(&ours, "RPE 1 frame")
        .split_whitespace()
        .nth(5)
        .unwrap()
        .parse()
        .unwrap();
    let evo_rpe = evo_rmse("evo_rpe");
    assert!((rpe - evo_rpe).abs() < 1e-6, "ours {rpe} evo {evo_rpe}");
}

/// `monocle eval` on evo's own test trajectories gives evo's figures (evo 1.38, recorded in
/// `evo_test/SOURCE.txt`), matching poses by evo's rule; swapped lines do not change the
/// result, and a bad `--max-dt` is refused.
#[test]
fn eval_matches_evo_on_its_own_test_data() {
    let Some(data) = data_dir() else { return };
    let dir = data.join("evo_test");
    let eval = |est: &str, gt: &str, align: &str| -> (String, String) {
        let (e, g) = (dir.join(est), dir.join(gt));
        let out = monocle(&[
            "eval",
            e.to_str().unwrap(),
            g.to_str().unwrap(),
            "--align",
            align,
        ]);
        let (stdout, stderr) = text(&out);
        assert!(out.status.success(), "{est}: {stderr}");
        let ate = line(&stdout, "ATE   rmse")
            .split_whitespace()
            .nth(2)
            .unwrap()
            .to_string();
        (ate, line(&stdout, "matched").to_string())
    };
    for (est, gt, align, ate) in [
        ("KITTI_00_ORB.txt", "KITTI_00_gt.txt", "se3", "1.303450"),
        ("KITTI_00_ORB.txt", "KITTI_00_gt.txt", "sim3", "0.937709"),
        ("KITTI_00_SPTAM.txt", "KITTI_00_gt.txt", "se3", "3.738488"),
        (
            "fr2_desk_ORB.txt",
            "fr2_desk_groundtruth.txt",
            "se3",
            "0.008119",
        ),
        (
            "fr2_desk_ORB_kf_mono.txt",
            "fr2_desk_groundtruth.txt",
            "sim3",
            "0.007729",
        ),
        (
            "freiburg1_xyz-ORB_kf_mono.txt",
            "freiburg1_xyz-groundtruth.txt",
            "sim3",
            "0.009755",
        ),
        (
            "freiburg1_xyz-rgbdslam.txt",
            "freiburg1_xyz-groundtruth.txt",
            "se3",
            "0.013470",
        ),
    ] {
        assert_eq!(eval(est, gt, align).0, ate, "{est} --align {align}");
    }
    let (ate, matched) = eval("V102.txt", "V102_groundtruth.csv", "se3");
    assert_eq!(ate, "0.091727");
    assert!(matched.starts_with("matched 798 "), "{matched}");

    // Two lines swapped: the same figures as the file in order.
    let tmp = tempfile::tempdir().unwrap();
    let text_of_file = std::fs::read_to_string(dir.join("fr2_desk_ORB.txt")).unwrap();
    let mut lines: Vec<&str> = text_of_file.lines().collect();
    let first_pose = lines.iter().position(|l| !l.starts_with('#')).unwrap();
    lines.swap(first_pose + 10, first_pose + 11);
    let swapped = tmp.path().join("swapped.txt");
    std::fs::write(&swapped, lines.join("\n") + "\n").unwrap();
    let gt = dir.join("fr2_desk_groundtruth.txt");
    let out = monocle(&[
        "eval",
        swapped.to_str().unwrap(),
        gt.to_str().unwrap(),
        "--align",
        "se3",
    ]);
    assert!(line(&text(&out).0, "ATE   rmse").contains("0.008119"));
    for bad in ["--max-dt=-1", "--max-dt=NaN"] {
        let out = monocle(&["eval", swapped.to_str().unwrap(), gt.to_str().unwrap(), bad]);
        assert!(!out.status.success());
        assert!(text(&out).1.contains("--max-dt"), "{}", text(&out).1);
    }
}
