//! What no command does to a user's files: lose earlier results when it fails or dies, let two
//! writers share a folder, take a user's files for its own, or write over its inputs.

mod common;

use std::path::{Path, PathBuf};

use common::{monocle, spawn_run, text};

fn render(dir: &Path, frames: &str) {
    let out = monocle(&["render", "--frames", frames, dir.to_str().unwrap()]);
    assert!(out.status.success(), "{}", text(&out).1);
}

fn run(seq: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec![
        "run",
        seq.to_str().unwrap(),
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    monocle(&args)
}

/// A copy of a rendered dataset with one frame cut in half.
fn with_truncated_frame(seq: &Path, dir: &Path) -> PathBuf {
    let broken = dir.join("broken");
    std::fs::create_dir_all(broken.join("images")).unwrap();
    for name in ["K.txt", "poses.txt", "times.txt"] {
        std::fs::copy(seq.join(name), broken.join(name)).unwrap();
    }
    for entry in std::fs::read_dir(seq.join("images")).unwrap() {
        let path = entry.unwrap().path();
        std::fs::copy(&path, broken.join("images").join(path.file_name().unwrap())).unwrap();
    }
    let frame = broken.join("images/000006.png");
    let bytes = std::fs::read(&frame).unwrap();
    std::fs::write(&frame, &bytes[..bytes.len() / 2]).unwrap();
    broken
}

/// A run that fails on a truncated frame, or on a config it cannot use, leaves the previous
/// results whole; so does one killed with SIGKILL.
#[test]
fn a_failed_or_killed_run_leaves_the_previous_results() {
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("seq");
    render(&seq, "12");
    let out = dir.path().join("o");
    let o = run(&seq, &out, &[]);
    assert!(o.status.success(), "{}", text(&o).1);
    let before = std::fs::read(out.join("trajectory.tum")).unwrap();
    let report = std::fs::read(out.join("report.html")).unwrap();

    let broken = with_truncated_frame(&seq, dir.path());
    let o = run(&broken, &out, &[]);
    let (_, stderr) = text(&o);
    assert!(!o.status.success());
    assert!(stderr.contains("000006.png"), "{stderr}");
    assert_eq!(std::fs::read(out.join("trajectory.tum")).unwrap(), before);
    assert_eq!(std::fs::read(out.join("report.html")).unwrap(), report);

    // A config only the frames' size can refuse: grid cells smaller than 6 pixels.
    let config = dir.path().join("big.toml");
    std::fs::write(&config, "[features]\nrows = 1000\n").unwrap();
    let o = run(&seq, &out, &["--config", config.to_str().unwrap()]);
    assert!(!o.status.success(), "{}", text(&o).1);
    assert_eq!(std::fs::read(out.join("trajectory.tum")).unwrap(), before);

    // SIGKILL in the middle of a longer run.
    let long = dir.path().join("long");
    render(&long, "150");
    let mut child = spawn_run(&long, &out);
    std::thread::sleep(std::time::Duration::from_millis(1500));
    child.kill().unwrap();
    child.wait().unwrap();
    assert_eq!(std::fs::read(out.join("trajectory.tum")).unwrap(), before);
    // The next run clears what the killed one left beside the folder.
    let o = run(&seq, &out, &[]);
    assert!(o.status.success(), "{}", text(&o).1);
    let beside: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains("monocle-staging"))
        .collect();
    assert!(beside.is_empty(), "{beside:?}");
}

/// A second run into a folder another run is writing is refused at once, saying who holds it;
/// the first completes untouched.
#[test]
fn a_second_run_into_a_busy_folder_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("seq");
    render(&seq, "60");
    let out = dir.path().join("o");
    let first = spawn_run(&seq, &out);
    let lock = dir.path().join(".o.monocle-lock");
    let start = std::time::Instant::now();
    while !std::fs::read_to_string(&lock).is_ok_and(|t| t.contains("pid")) {
        assert!(
            start.elapsed().as_secs() < 60,
            "the first run never took the folder"
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let second = run(&seq, &out, &["--frames", "0..19"]);
    let first = first.wait_with_output().unwrap();
    let (_, stderr) = text(&second);
    assert!(!second.status.success());
    assert!(stderr.contains("in use by monocle (pid"), "{stderr}");
    assert!(first.status.success(), "{}", text(&first).1);
    let tum = std::fs::read_to_string(out.join("trajectory.tum")).unwrap();
    assert_eq!(tum.lines().count(), 60);
}

/// Files of the user's under monocle's names are not taken for monocle's: a folder holding
/// only a `trajectory.tum` and a `report.html` of the user's is refused, and `--force` is the
/// way to replace them.
#[test]
fn a_users_files_under_monocles_names_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("seq");
    render(&seq, "8");
    let out = dir.path().join("o");
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("trajectory.tum"), "my own\n").unwrap();
    std::fs::write(out.join("report.html"), "<p>my own</p>").unwrap();
    let o = run(&seq, &out, &[]);
    let (_, stderr) = text(&o);
    assert!(!o.status.success());
    assert!(stderr.contains("report.html, trajectory.tum"), "{stderr}");
    assert_eq!(
        std::fs::read_to_string(out.join("trajectory.tum")).unwrap(),
        "my own\n"
    );
    // An output edited after the run is the user's too.
    std::fs::remove_file(out.join("trajectory.tum")).unwrap();
    std::fs::remove_file(out.join("report.html")).unwrap();
    assert!(run(&seq, &out, &[]).status.success());
    std::fs::write(out.join("trajectory.tum"), "edited\n").unwrap();
    let o = run(&seq, &out, &[]);
    assert!(!o.status.success());
    assert!(text(&o).1.contains("trajectory.tum"), "{}", text(&o).1);
    let o = run(&seq, &out, &["--force"]);
    assert!(o.status.success(), "{}", text(&o).1);
    assert_ne!(
        std::fs::read_to_string(out.join("trajectory.tum")).unwrap(),
        "edited\n"
    );
}

/// No command writes over its input: `eval --json` over an estimate, `simulate-odometry` over a
/// dataset's ground truth or frames, `render` over a dataset it did not render.
#[test]
fn commands_refuse_to_overwrite_their_inputs() {
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("seq");
    render(&seq, "10");
    let out = dir.path().join("o");
    assert!(run(&seq, &out, &[]).status.success());
    let est = out.join("trajectory.tum");
    let est_text = std::fs::read(&est).unwrap();
    let gt = seq.join("poses.txt");
    let gt_text = std::fs::read(&gt).unwrap();
    let (est_s, gt_s) = (est.to_str().unwrap(), gt.to_str().unwrap());

    for json in [est_s, gt_s] {
        let o = monocle(&["eval", est_s, gt_s, "--json", json, "--force"]);
        assert!(!o.status.success());
        assert!(text(&o).1.contains("is an input"), "{}", text(&o).1);
    }
    assert_eq!(std::fs::read(&est).unwrap(), est_text);
    // A JSON of its own it replaces; a file of the user's only with --force.
    let json = dir.path().join("e.json");
    assert!(
        monocle(&["eval", est_s, gt_s, "--json", json.to_str().unwrap()])
            .status
            .success()
    );
    assert!(
        monocle(&["eval", est_s, gt_s, "--json", json.to_str().unwrap()])
            .status
            .success()
    );
    let notes = dir.path().join("notes.json");
    std::fs::write(&notes, "{}").unwrap();
    let o = monocle(&["eval", est_s, gt_s, "--json", notes.to_str().unwrap()]);
    assert!(!o.status.success() && text(&o).1.contains("not written by monocle"));
    assert_eq!(std::fs::read_to_string(&notes).unwrap(), "{}");

    let seq_s = seq.to_str().unwrap();
    for target in ["poses.txt", "images/000003.png", "K.txt"] {
        let path = seq.join(target);
        let before = std::fs::read(&path).unwrap();
        let o = monocle(&[
            "simulate-odometry",
            seq_s,
            "--out",
            path.to_str().unwrap(),
            "--force",
        ]);
        assert!(!o.status.success(), "{target}");
        assert!(text(&o).1.contains("file of the dataset"), "{}", text(&o).1);
        assert_eq!(std::fs::read(&path).unwrap(), before, "{target}");
    }
    let odometry = seq.join("odometry.csv");
    let o = monocle(&[
        "simulate-odometry",
        seq_s,
        "--out",
        odometry.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o).1);
    std::fs::remove_file(&odometry).unwrap();

    // render over a dataset it did not write (this one is monocle's, but K.txt was edited),
    // then over its own: the whole folder is replaced, no frame of the longer one is left.
    std::fs::write(seq.join("K.txt"), "500 0 320\n0 500 240\n0 0 1\n").unwrap();
    let o = monocle(&["render", "--frames", "4", seq_s]);
    assert!(!o.status.success());
    assert!(text(&o).1.contains("K.txt"), "{}", text(&o).1);
    assert_eq!(std::fs::read(&gt).unwrap(), gt_text);
    assert_eq!(std::fs::read_dir(seq.join("images")).unwrap().count(), 10);
    let o = monocle(&["render", "--frames", "4", seq_s, "--force"]);
    assert!(o.status.success(), "{}", text(&o).1);
    assert_eq!(std::fs::read_dir(seq.join("images")).unwrap().count(), 4);
    let o = monocle(&["render", "--frames", "3", seq_s]);
    assert!(o.status.success(), "{}", text(&o).1);
    assert_eq!(std::fs::read_dir(seq.join("images")).unwrap().count(), 3);
}

/// `calibrate --out` naming a file is refused before a view is processed.
#[test]
fn calibrate_checks_its_output_folder_first() {
    let dir = tempfile::tempdir().unwrap();
    let views = dir.path().join("views");
    let o = monocle(&[
        "render",
        "--board",
        "9x6",
        "--frames",
        "4",
        views.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o).1);
    let file = dir.path().join("calib.txt");
    std::fs::write(&file, "mine").unwrap();
    let o = monocle(&[
        "calibrate",
        views.join("images").to_str().unwrap(),
        "--board",
        "9x6",
        "--square",
        "0.04",
        "--out",
        file.to_str().unwrap(),
    ]);
    let (stdout, stderr) = text(&o);
    assert!(!o.status.success());
    assert!(
        stderr.contains("calib.txt: exists and is not a folder"),
        "{stderr}"
    );
    assert!(!stdout.contains("views"), "{stdout}");
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "mine");
}

/// `--save-map` then `--map`: the map written reads back and the second run starts from it.
/// A random file, a truncated map and a map of another camera are refused before the run,
/// naming the file and the reason; so is `--save-map` over the `--map` input, and a map
/// file is not replaced by a failed run.
#[test]
fn a_saved_map_reloads_and_a_wrong_one_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("seq");
    render(&seq, "30");
    let map = dir.path().join("m.bin");
    let m = map.to_str().unwrap();
    let o = run(&seq, &dir.path().join("o1"), &["--save-map", m]);
    assert!(o.status.success(), "{}", text(&o).1);
    let saved = std::fs::read(&map).unwrap();
    assert!(saved.starts_with(b"MONOCLEM"));
    let o = run(&seq, &dir.path().join("o2"), &["--map", m]);
    assert!(o.status.success(), "{}", text(&o).1);
    // The first loop relocalises the run into the saved map; stats.json and the report say so.
    let stats: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("o2").join("stats.json")).unwrap())
            .unwrap();
    let first = &stats["loops"][0];
    assert_eq!(first["relocalises"], true, "{stats}");
    assert_eq!(first["match_saved"], true, "{stats}");
    assert_eq!(stats["maps"], 1);
    let report = std::fs::read_to_string(dir.path().join("o2").join("report.html")).unwrap();
    assert!(report.contains("<h2>Loops and relocalisations</h2>"));
    assert!(report.contains("relocalisation into the saved map"));
    // --extend-map saves the map started from with this run's keyframes where it had none
    // (the same frames: next to nothing), into another file; it needs --map and --save-map.
    let extended = dir.path().join("extended.bin");
    let e = extended.to_str().unwrap();
    let o = run(
        &seq,
        &dir.path().join("o4"),
        &["--map", m, "--extend-map", "--save-map", e],
    );
    assert!(o.status.success(), "{}", text(&o).1);
    let bigger =
        monocle_pipeline::SavedMap::from_bytes(&std::fs::read(&extended).unwrap()).unwrap();
    let first = monocle_pipeline::SavedMap::from_bytes(&saved).unwrap();
    assert_eq!(
        bigger.keyframes[..first.keyframes.len()],
        first.keyframes[..]
    );
    assert!(bigger.keyframes.len() <= first.keyframes.len() + 3);
    let o = run(&seq, &dir.path().join("o5"), &["--map", m, "--extend-map"]);
    assert!(!o.status.success() && text(&o).1.contains("--save-map"));

    let refused = |file: &Path, extra: &[&str], reason: &str| {
        let f = file.to_str().unwrap();
        let mut args = vec!["--map", f];
        args.extend_from_slice(extra);
        let o = run(&seq, &dir.path().join("o3"), &args);
        let (_, stderr) = text(&o);
        assert!(!o.status.success());
        assert!(stderr.contains(f) && stderr.contains(reason), "{stderr}");
    };
    let random = dir.path().join("random.bin");
    std::fs::write(
        &random,
        (0..997u32)
            .map(|i| (i * 7919 % 251) as u8)
            .collect::<Vec<_>>(),
    )
    .unwrap();
    refused(&random, &[], "not a monocle map");
    let truncated = dir.path().join("truncated.bin");
    std::fs::write(&truncated, &saved[..saved.len() - 10]).unwrap();
    refused(&truncated, &[], "truncated");
    let camera = dir.path().join("other.txt");
    std::fs::write(&camera, "400 0 320\n0 400 240\n0 0 1\n").unwrap();
    refused(
        &map,
        &["--camera", camera.to_str().unwrap()],
        "built with the camera",
    );
    refused(&map, &["--save-map", m], "is an input");
    assert_eq!(std::fs::read(&map).unwrap(), saved);
}
