//! End-to-end tests of `monocle run` and `demo`: runs that never initialise, the demo,
//! nanosecond timestamps, `--bench`.

mod common;

use common::{line, monocle, sideways_frames, text};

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
    assert!(stderr.contains("no map was ever initialised"), "{stderr}");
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

/// Timestamps come out of `trajectory.tum` exactly as `times.txt` gave them, even nanosecond
/// stamps one apart that an f64 cannot tell apart.
#[test]
fn run_keeps_nanosecond_timestamps_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("seq");
    assert!(monocle(&["render", "--frames", "6", seq.to_str().unwrap()])
        .status
        .success());
    let stamps: Vec<String> = (0..6u64)
        .map(|i| (1_403_636_579_763_555_584 + i).to_string())
        .collect();
    std::fs::write(seq.join("times.txt"), stamps.join("\n") + "\n").unwrap();
    let out_dir = dir.path().join("out");
    let out = monocle(&[
        "run",
        seq.to_str().unwrap(),
        "--quiet",
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text(&out).1);
    let written: Vec<String> = std::fs::read_to_string(out_dir.join("trajectory.tum"))
        .unwrap()
        .lines()
        .map(|l| l.split_whitespace().next().unwrap().to_string())
        .collect();
    assert_eq!(written, stamps);
}

/// `run --bench` times OpenCV's front end through Python before and after the run and prints
/// the pipeline's median over the fastest timing; without a Python that imports OpenCV it
/// says why, and the run still succeeds. A stand-in Python checks the frames it is handed.
#[cfg(unix)]
#[test]
fn bench_prints_the_ratio_to_opencv_or_why_it_cannot() {
    use std::os::unix::fs::PermissionsExt;
    // The smallest frames the pipeline tracks are 64x64.
    let seq = sideways_frames(96, 72);
    let dir = tempfile::tempdir().unwrap();
    let fake = dir.path().join("python");
    // `python - FRAMES W H N`: the median only if FRAMES holds N frames of W x H bytes.
    std::fs::write(
        &fake,
        "#!/bin/sh\n\
         if [ \"$1\" = \"-c\" ]; then echo 4.99-stand-in; exit 0; fi\n\
         cat > /dev/null\n\
         [ \"$(wc -c < \"$2\")\" -eq $(($3 * $4 * $5)) ] && [ \"$3x$4x$5\" = 96x72x4 ] && echo median_ms 0.5\n",
    )
    .unwrap();
    std::fs::set_permissions(&fake, std::fs::Permissions::from_mode(0o755)).unwrap();
    let run = |python: &std::path::Path, out: &str| {
        std::process::Command::new(env!("CARGO_BIN_EXE_monocle"))
            .env("MONOCLE_PYTHON", python)
            .args(["run", seq.path().to_str().unwrap(), "--bench", "--out"])
            .arg(dir.path().join(out))
            .output()
            .unwrap()
    };
    let out = run(&fake, "with");
    let (stdout, stderr) = text(&out);
    assert!(out.status.success(), "{stderr}");
    let median: f64 = line(&stdout, "bench: pipeline ")
        .strip_prefix("bench: pipeline ")
        .and_then(|l| l.split(' ').next())
        .and_then(|v| v.parse().ok())
        .unwrap();
    let pipeline = line(&stdout, "bench: pipeline ");
    for figure in [
        " p90, ",
        " p99, ",
        " max, ",
        " mean (",
        "p90/median ",
        "mean/median ",
    ] {
        assert!(pipeline.contains(figure), "{figure} not in {pipeline}");
    }
    let ratio = line(&stdout, "bench: over OpenCV");
    assert!(
        ratio.contains("OpenCV 4.99-stand-in front end: median "),
        "{ratio}"
    );
    for figure in [", p90 ", ", p99 ", ", max ", ", mean "] {
        assert!(ratio.contains(figure), "{figure} not in {ratio}");
    }
    assert!(
        ratio.contains(
            "summed: 0.50 ms/frame, the fastest of 4 timings around the run: 0.50, 0.50, 0.50, 0.50"
        ),
        "{ratio}"
    );
    let printed: f64 = ratio
        .split(": median ")
        .nth(1)
        .and_then(|r| r.split([' ', ',']).next())
        .and_then(|v| v.parse().ok())
        .unwrap();
    // Four frames track none between keyframes: the line says so.
    assert!(ratio.contains("frames between keyframes none ("), "{ratio}");
    assert!(
        stdout
            .lines()
            .any(|l| l.starts_with("bench: ") && l.contains(" keyframes of 4 frames, ")),
        "{stdout}"
    );
    // Both figures are printed to two decimals: the median's rounding moves the quotient by
    // up to 0.01, the ratio's own by 0.005.
    assert!(
        (printed - median / 0.5).abs() <= 0.016,
        "{printed} vs {median} / 0.5"
    );

    let out = run(std::path::Path::new("/nonexistent/python"), "without");
    let (stdout, stderr) = text(&out);
    assert!(out.status.success(), "{stderr}");
    line(&stdout, "bench: pipeline ");
    assert!(
        line(&stdout, "bench: OpenCV's front end not timed: ").contains("/nonexistent/python"),
        "{stdout}"
    );
}

/// Without the `rerun` feature, the Rerun flags say how to build it, and nothing is written.
#[cfg(not(feature = "rerun"))]
#[test]
fn the_rerun_flags_say_how_to_build_rerun_in() {
    let seq = sideways_frames(64, 48);
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    for flag in [
        vec!["--rerun", "run.rrd"],
        vec!["--rerun-spawn"],
        vec!["--rerun-connect"],
    ] {
        let mut args = vec![
            "run",
            seq.path().to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend(flag);
        let run = monocle(&args);
        let (_, stderr) = text(&run);
        assert!(!run.status.success());
        assert!(stderr.contains("--features rerun"), "{stderr}");
        assert!(!out.exists());
    }
}
