//! What `monocle run` leaves in its output folders: nothing stale from an earlier run, nothing
//! half-written, and on SIGINT everything for the frames processed so far, marked interrupted.

mod common;

use std::path::Path;

use common::{data_dir, monocle, spawn_run, text};

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

fn render(dir: &Path, frames: &str) {
    let out = monocle(&["render", "--frames", frames, dir.to_str().unwrap()]);
    assert!(out.status.success(), "{}", text(&out).1);
}

/// A run with ground truth, then one without into the same folder: the second leaves no
/// `eval.json` or `error.png` of the first. A longer `--viz` run's frames do not outlive a
/// shorter one. A folder holding someone else's files is refused before the first frame.
#[test]
fn a_run_owns_its_output_folder() {
    let dir = tempfile::tempdir().unwrap();
    let (with_gt, without_gt) = (dir.path().join("a"), dir.path().join("b"));
    render(&with_gt, "12");
    render(&without_gt, "8");
    std::fs::remove_file(without_gt.join("poses.txt")).unwrap();
    let (out, viz) = (dir.path().join("o"), dir.path().join("o/viz"));
    let run = |seq: &Path| {
        let o = monocle(&[
            "run",
            seq.to_str().unwrap(),
            "--quiet",
            "--out",
            out.to_str().unwrap(),
            "--viz",
            viz.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", text(&o).1);
    };
    run(&with_gt);
    assert!(out.join("eval.json").is_file() && out.join("error.png").is_file());
    assert!(viz.join("frame_000011.png").is_file());
    run(&without_gt);
    let left = names(&out);
    assert!(!left.contains(&"eval.json".to_string()), "{left:?}");
    assert!(!left.contains(&"error.png".to_string()), "{left:?}");
    assert!(left.contains(&"trajectory.tum".to_string()), "{left:?}");
    assert!(left.iter().all(|n| !n.starts_with(".tmp.")), "{left:?}");
    let frames = names(&viz)
        .into_iter()
        .filter(|n| n.starts_with("frame_"))
        .count();
    assert_eq!(frames, 8);

    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    let o = monocle(&[
        "run",
        with_gt.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let (_, stderr) = text(&o);
    assert!(!o.status.success());
    assert!(
        stderr.contains("notes.txt") && stderr.contains("did not write"),
        "{stderr}"
    );
    assert_eq!(
        std::fs::read_to_string(out.join("notes.txt")).unwrap(),
        "mine"
    );
    assert!(
        out.join("trajectory.tum").is_file(),
        "a refused run removes nothing"
    );

    // A folder of the user's where an output goes: named, and nothing replaced.
    std::fs::remove_file(out.join("notes.txt")).unwrap();
    let before = std::fs::read(out.join("trajectory.tum")).unwrap();
    std::fs::remove_file(out.join("map.ply")).unwrap();
    std::fs::create_dir(out.join("map.ply")).unwrap();
    std::fs::write(out.join("map.ply/mine.txt"), "mine").unwrap();
    let o = monocle(&[
        "run",
        with_gt.to_str().unwrap(),
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    let (_, stderr) = text(&o);
    assert!(!o.status.success());
    assert!(stderr.contains("map.ply/mine.txt"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(std::fs::read(out.join("trajectory.tum")).unwrap(), before);
    assert!(out.join("map.ply/mine.txt").is_file());
}

/// SIGINT (twice, within a second) a few seconds into a real run: exit 130, every output written and well-formed for
/// the frames processed so far, `stats.json` marked interrupted, and the frame named.
#[test]
fn sigint_writes_the_frames_processed_so_far() {
    let dir = tempfile::tempdir().unwrap();
    let seq = match data_dir() {
        Some(data) => data.join("parking"),
        None => {
            let seq = dir.path().join("seq");
            render(&seq, "300");
            seq
        }
    };
    let out = dir.path().join("o");
    let child = spawn_run(&seq, &out);
    std::thread::sleep(std::time::Duration::from_secs(3));
    // Twice in quick succession, as `timeout -s INT` (the process, then its group) and a
    // wrapper script's Ctrl-C send it: one request.
    for _ in 0..2 {
        let killed = std::process::Command::new("kill")
            .args(["-INT", &child.id().to_string()])
            .status()
            .unwrap();
        assert!(killed.success());
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let result = child.wait_with_output().unwrap();
    let (_, stderr) = text(&result);
    assert_eq!(result.status.code(), Some(130), "{stderr}");
    let stats: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("stats.json")).unwrap()).unwrap();
    assert_eq!(stats["interrupted"], true);
    let frames = stats["frames"].as_u64().unwrap() as usize;
    let end = stats["frame_range"][1].as_u64().unwrap() as usize;
    assert!(frames > 0 && frames == end, "{stats}");
    assert!(
        stderr.contains(&format!("interrupted at frame {end}")),
        "{stderr}"
    );
    let tum = std::fs::read_to_string(out.join("trajectory.tum")).unwrap();
    assert_eq!(tum.lines().count(), frames);
    assert!(tum.ends_with('\n'));
    for line in tum.lines() {
        assert_eq!(line.split_whitespace().count(), 8, "{line}");
    }
    let csv = std::fs::read_to_string(out.join("frames.csv")).unwrap();
    assert_eq!(csv.lines().count(), frames + 1);
    assert!(out.join("report.html").is_file() && out.join("map.ply").is_file());
    assert!(names(&out).iter().all(|n| !n.starts_with(".tmp.")));
}
