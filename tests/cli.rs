//! End-to-end tests of the `monocle` command line.

mod common;

use common::text as text_of;
use common::{data_dir, line, monocle, monocle_in, sideways_frames, text};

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

/// `--motion loop --blackout` renders the blackout's frames black, the others textured, and
/// a blackout beyond the frames is refused before anything is written.
#[test]
fn a_rendered_loop_with_a_blackout_reads_back() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("loop");
    let args = |blackout: &str| {
        monocle(&[
            "render",
            "--motion",
            "loop",
            "--frames",
            "8",
            "--width",
            "96",
            "--height",
            "64",
            "--blackout",
            blackout,
            out_dir.to_str().unwrap(),
        ])
    };
    let out = args("2..4");
    assert!(out.status.success(), "{}", text(&out).1);
    for i in 0..8 {
        let path = out_dir.join(format!("images/{i:06}.png"));
        let img = image::open(&path).unwrap().to_luma8();
        let black = img.as_raw().iter().all(|&v| v == 0);
        assert_eq!(black, (2..4).contains(&i), "frame {i}");
    }
    let other = dir.path().join("other");
    let out = monocle(&[
        "render",
        "--motion",
        "loop",
        "--frames",
        "8",
        "--blackout",
        "6..9",
        other.to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    assert!(text(&out).1.contains("blackout 6..9"), "{}", text(&out).1);
    assert!(!other.exists());
}

/// A small valid dataset to corrupt.
fn small_dataset() -> tempfile::TempDir {
    sideways_frames(64, 48)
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
    // frames.csv: a row per frame, its keyframe flag and stage times; the keyframes are the
    // ones stats.json counts and times.
    let csv = std::fs::read_to_string(a.join("frames.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let column = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let rows: Vec<Vec<&str>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert_eq!(rows.len(), 40);
    let keyframes = rows.iter().filter(|r| r[column("keyframe")] == "1").count();
    assert!((2..40).contains(&keyframes), "{keyframes} keyframes");
    assert_eq!(stats["keyframes"].as_u64().unwrap() as usize, keyframes);
    for r in &rows {
        let ms = |name: &str| r[column(name)].parse::<f64>().unwrap();
        let stages: f64 = [
            "pyramid_ms",
            "tracking_ms",
            "localisation_ms",
            "mapping_ms",
            "ba_ms",
        ]
        .iter()
        .map(|name| ms(name))
        .sum();
        assert!(stages <= ms("ms") + 0.01, "{r:?}");
        // Only tracked frames (and the one that initialises the map) can be keyframes.
        if r[column("keyframe")] == "1" {
            assert!(
                ["tracked", "initialised"].contains(&r[column("status")]),
                "{r:?}"
            );
        }
    }
    let between = &stats["ms_between_keyframes"];
    assert!(between["median_ms"].as_f64().unwrap() > 0.0, "{stats}");
    assert!(
        stats["ms_per_keyframe"]["median_ms"].as_f64().unwrap() > 0.0,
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
    assert!(
        html.contains(&format!("<td>keyframes ({keyframes})</td>"))
            && html.contains("<td>tracked frames between keyframes</td>"),
        "the report's time table lacks the keyframe rows"
    );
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
        // In the temporary folder: a run without --out claims out/run where it runs.
        let out = monocle_in(dir.path(), args);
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
