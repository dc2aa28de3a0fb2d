use super::*;

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

fn write_run(out: &Path, text: &str) {
    let dir = OutputDir::claim(out, "--out", "monocle test", Keep::Subfolders, false).unwrap();
    std::fs::write(dir.path().join("stats.json"), text).unwrap();
    dir.commit().unwrap();
}

#[test]
fn a_commit_replaces_the_old_results_whole_and_keeps_the_users_entries() {
    let root = tempfile::tempdir().unwrap();
    let out = root.path().join("o");
    write_run(&out, "first");
    std::fs::create_dir(out.join("viz")).unwrap();
    std::fs::write(out.join("viz/mine.txt"), "mine").unwrap();
    std::fs::write(out.join(".DS_Store"), "").unwrap();
    let dir = OutputDir::claim(&out, "--out", "monocle test", Keep::Subfolders, false).unwrap();
    std::fs::write(dir.path().join("map.ply"), "new").unwrap();
    // Until the commit the old results are there, untouched.
    assert_eq!(
        std::fs::read_to_string(out.join("stats.json")).unwrap(),
        "first"
    );
    dir.commit().unwrap();
    assert_eq!(names(&out), [".DS_Store", MANIFEST, "map.ply", "viz"]);
    assert_eq!(
        std::fs::read_to_string(out.join("viz/mine.txt")).unwrap(),
        "mine"
    );
    // Nothing is left beside it but the lock.
    assert_eq!(names(root.path()), [".o.monocle-lock", "o"]);
}

#[test]
fn a_command_that_fails_or_dies_leaves_the_previous_results() {
    let root = tempfile::tempdir().unwrap();
    let out = root.path().join("o");
    write_run(&out, "first");
    let dir = OutputDir::claim(&out, "--out", "monocle test", Keep::Subfolders, false).unwrap();
    std::fs::write(dir.path().join("stats.json"), "half").unwrap();
    drop(dir); // an error
    assert_eq!(
        std::fs::read_to_string(out.join("stats.json")).unwrap(),
        "first"
    );
    assert_eq!(names(root.path()), [".o.monocle-lock", "o"]);
    // A killed command leaves its staging folder; the next claim clears it.
    let dir = OutputDir::claim(&out, "--out", "monocle test", Keep::Subfolders, false).unwrap();
    std::fs::write(dir.path().join("stats.json"), "half").unwrap();
    let staging = dir.abandon();
    assert!(staging.is_dir());
    write_run(&out, "second");
    assert!(!staging.exists());
    assert_eq!(
        std::fs::read_to_string(out.join("stats.json")).unwrap(),
        "second"
    );
}

#[test]
fn a_swap_cut_short_is_finished_by_the_next_claim() {
    let root = tempfile::tempdir().unwrap();
    let out = root.path().join("o");
    write_run(&out, "first");
    std::fs::create_dir(out.join("viz")).unwrap();
    // Killed between the exchange and the clearing of the old folder: the old one, with the
    // user's subfolder in it, sits beside the new results.
    let dir = OutputDir::claim(&out, "--out", "monocle test", Keep::Subfolders, false).unwrap();
    std::fs::write(dir.path().join("stats.json"), "second").unwrap();
    let mut m = Manifest::staging("monocle test");
    m.record(dir.path()).unwrap();
    m.write(dir.path()).unwrap();
    swap(dir.path(), &out).unwrap();
    let old = dir.abandon();
    assert!(old.join("o/viz").is_dir() && !out.join("viz").exists());
    drop(OutputDir::claim(&out, "--out", "monocle test", Keep::Subfolders, false).unwrap());
    assert_eq!(
        std::fs::read_to_string(out.join("stats.json")).unwrap(),
        "second"
    );
    assert!(out.join("viz").is_dir() && !old.exists());
    // Killed between the two renames of the fallback swap: no target, the new folder beside.
    let dir = OutputDir::claim(&out, "--out", "monocle test", Keep::Subfolders, false).unwrap();
    std::fs::write(dir.path().join("stats.json"), "third").unwrap();
    let mut m = Manifest::staging("monocle test");
    m.record(dir.path()).unwrap();
    m.write(dir.path()).unwrap();
    let aside = PathBuf::from(format!("{}-old", dir.path().display()));
    assert_eq!(dir.path().file_name().unwrap(), "o");
    std::fs::rename(&out, &aside).unwrap();
    dir.abandon();
    drop(OutputDir::claim(&out, "--out", "monocle test", Keep::Subfolders, false).unwrap());
    assert_eq!(
        std::fs::read_to_string(out.join("stats.json")).unwrap(),
        "third"
    );
    assert!(out.join("viz").is_dir());
    assert_eq!(names(root.path()), [".o.monocle-lock", "o"]);
}

#[test]
fn files_monocle_did_not_write_or_that_changed_are_refused_unless_forced() {
    let root = tempfile::tempdir().unwrap();
    let out = root.path().join("o");
    std::fs::create_dir(&out).unwrap();
    // The user's own files under monocle's names.
    std::fs::write(out.join("trajectory.tum"), "mine").unwrap();
    std::fs::write(out.join("report.html"), "mine").unwrap();
    let e = OutputDir::claim(&out, "--out", "monocle test", Keep::Subfolders, false)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("report.html, trajectory.tum") && e.contains("--force"),
        "{e}"
    );
    std::fs::remove_file(out.join("report.html")).unwrap();
    std::fs::remove_file(out.join("trajectory.tum")).unwrap();
    write_run(&out, "first");
    std::fs::write(out.join("stats.json"), "edited by hand").unwrap();
    let e = OutputDir::claim(&out, "--out", "monocle test", Keep::Subfolders, false)
        .unwrap_err()
        .to_string();
    assert!(e.contains("changed since (stats.json)"), "{e}");
    // Forced: the edited file is replaced, a file under another name is kept.
    std::fs::write(out.join("thesis.tex"), "mine").unwrap();
    let dir = OutputDir::claim(&out, "--out", "monocle test", Keep::Subfolders, true).unwrap();
    std::fs::write(dir.path().join("stats.json"), "second").unwrap();
    dir.commit().unwrap();
    assert_eq!(
        std::fs::read_to_string(out.join("stats.json")).unwrap(),
        "second"
    );
    assert_eq!(
        std::fs::read_to_string(out.join("thesis.tex")).unwrap(),
        "mine"
    );
    // A rendered dataset's folder takes no subfolder it did not write.
    let data = root.path().join("d");
    std::fs::create_dir_all(data.join("images")).unwrap();
    let e = OutputDir::claim(&data, "OUT_DIR", "monocle render", Keep::Nothing, false)
        .unwrap_err()
        .to_string();
    assert!(e.contains("(images)"), "{e}");
    let file = root.path().join("f");
    std::fs::write(&file, "").unwrap();
    let e = OutputDir::claim(&file, "--out", "monocle test", Keep::Subfolders, false)
        .unwrap_err()
        .to_string();
    assert!(e.contains("not a folder"), "{e}");
}

#[test]
fn a_second_writer_is_refused_while_the_first_holds_the_folder() {
    let root = tempfile::tempdir().unwrap();
    let out = root.path().join("o");
    let first = OutputDir::claim(&out, "--out", "monocle test", Keep::Subfolders, false).unwrap();
    let e = OutputDir::claim(&out, "--out", "monocle test", Keep::Subfolders, false)
        .unwrap_err()
        .to_string();
    assert!(e.contains("in use by monocle (pid"), "{e}");
    // The refused claim touched nothing of the first's.
    assert!(first.path().is_dir());
    first.commit().unwrap();
    write_run(&out, "next");
}
