//! `monocle run --live`: a rendered video served by ffmpeg through a named pipe at 10 fps
//! (every frame processed, the same trajectory as the file's run) and at 500 fps (frames
//! dropped and counted, the poses still finite), and the errors of a live run.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use common::{have_ffmpeg, monocle, text};

/// A rendered drive of `frames` frames as a video (clip.mkv, K.txt), and the same frames as
/// raw video in NUT at `fps` (clip.nut), which ffmpeg serves at that rate with `-re`.
fn rendered_video(dir: &Path, frames: usize, fps: u32) -> (PathBuf, PathBuf) {
    let seq = dir.join("seq");
    let frames = frames.to_string();
    let out = monocle(&[
        "render",
        "--frames",
        &frames,
        "--width",
        "320",
        "--height",
        "240",
        "--layout",
        "video",
        seq.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text(&out).1);
    let nut = dir.join("clip.nut");
    let rate = format!("setpts=N/({fps}*TB)");
    let status = Command::new("ffmpeg")
        .args(["-v", "error", "-i"])
        .arg(seq.join("clip.mkv"))
        .args(["-vf", &rate, "-r", &fps.to_string()])
        .args(["-c:v", "rawvideo", "-f", "nut", "-y"])
        .arg(&nut)
        .status()
        .unwrap();
    assert!(status.success());
    (seq, nut)
}

/// Starts `monocle run --live SOURCE --camera SEQ/K.txt --out OUT --poses-to -`, its output
/// piped.
fn spawn_live(source: &std::ffi::OsStr, seq: &Path, out: &Path) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_monocle"))
        .args(["run", "--quiet", "--live"])
        .arg(source)
        .arg("--camera")
        .arg(seq.join("K.txt"))
        .arg("--out")
        .arg(out)
        .args(["--poses-to", "-"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// What a live run through a named pipe gave: its stdout, stderr and stats.json's `live`.
struct LiveRun {
    stdout: String,
    stderr: String,
    live: serde_json::Value,
    out: PathBuf,
}

/// `monocle run --live PIPE --poses-to -`, with ffmpeg serving `nut` into the pipe in real
/// time.
#[cfg(unix)]
fn run_through_a_pipe(dir: &Path, seq: &Path, nut: &Path) -> LiveRun {
    let pipe = dir.join("live.pipe");
    let made = Command::new("mkfifo").arg(&pipe).status().unwrap();
    assert!(made.success());
    let out = dir.join("out");
    let run = spawn_live(pipe.as_os_str(), seq, &out);
    // The reader opens the pipe; the writer blocks until then.
    let served = Command::new("ffmpeg")
        .args(["-v", "error", "-re", "-i"])
        .arg(nut)
        .args(["-c:v", "rawvideo", "-f", "nut", "-y"])
        .arg(&pipe)
        .status()
        .unwrap();
    assert!(served.success());
    let output = run.wait_with_output().unwrap();
    let (stdout, stderr) = text(&output);
    assert!(output.status.success(), "{stderr}");
    let stats: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("stats.json")).unwrap()).unwrap();
    LiveRun {
        stdout,
        stderr,
        live: stats["live"].clone(),
        out,
    }
}

/// Every pose line of `text` (TUM: a time and seven finite numbers), in order.
fn tum_lines(text: &str) -> Vec<Vec<f64>> {
    text.lines()
        .map(|l| {
            let v: Vec<f64> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
            assert_eq!(v.len(), 8, "{l}");
            assert!(v.iter().all(|x| x.is_finite()), "{l}");
            v
        })
        .collect()
}

#[cfg(unix)]
#[test]
fn at_10_fps_every_frame_is_processed_as_the_files_run_processes_it() {
    if !have_ffmpeg() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let (seq, nut) = rendered_video(dir.path(), 40, 10);
    let live = run_through_a_pipe(dir.path(), &seq, &nut);
    assert_eq!(live.live["received"], 40, "{}", live.live);
    assert_eq!(live.live["processed"], 40, "{}", live.live);
    assert_eq!(live.live["dropped"], 0, "{}", live.live);
    assert!(live.stderr.contains("0 dropped"), "{}", live.stderr);
    // One pose per frame on stdout, the moment it was computed, at increasing times.
    let poses = tum_lines(&live.stdout);
    assert_eq!(poses.len(), 40);
    assert!(poses.windows(2).all(|w| w[1][0] > w[0][0]));
    // The same frames give the same trajectory as a run of the file.
    let file_out = dir.path().join("file_out");
    let file = monocle(&[
        "run",
        seq.to_str().unwrap(),
        "--quiet",
        "--out",
        file_out.to_str().unwrap(),
    ]);
    assert!(file.status.success(), "{}", text(&file).1);
    assert_eq!(
        std::fs::read_to_string(live.out.join("trajectory.kitti")).unwrap(),
        std::fs::read_to_string(file_out.join("trajectory.kitti")).unwrap()
    );
    assert_eq!(
        tum_lines(&std::fs::read_to_string(live.out.join("trajectory.tum")).unwrap()).len(),
        40
    );
}

#[cfg(unix)]
#[test]
fn at_500_fps_frames_are_dropped_and_counted() {
    if !have_ffmpeg() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let (seq, nut) = rendered_video(dir.path(), 120, 500);
    let live = run_through_a_pipe(dir.path(), &seq, &nut);
    let count = |key: &str| live.live[key].as_u64().unwrap();
    let (received, processed, dropped) = (count("received"), count("processed"), count("dropped"));
    assert_eq!(received, 120, "{}", live.live);
    assert!(dropped > 0, "{}", live.live);
    assert_eq!(processed + dropped, received, "{}", live.live);
    assert!(
        live.stderr.contains(&format!(
            "{received} frames received, {processed} processed, {dropped} dropped"
        )),
        "{}",
        live.stderr
    );
    // The processed frames' places in the stream, with the dropped ones as gaps.
    let index: Vec<u64> = live.live["stream_index"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .collect();
    assert_eq!(index.len() as u64, processed);
    assert!(index.windows(2).all(|w| w[1] > w[0]), "{index:?}");
    let poses = tum_lines(&live.stdout);
    assert_eq!(poses.len() as u64, processed);
    let written = tum_lines(&std::fs::read_to_string(live.out.join("trajectory.tum")).unwrap());
    assert_eq!(written.len() as u64, processed);
}

/// A loopback UDP stream (MPEG-TS, MPEG-2 video) at 10 fps: every frame arrives and is
/// processed, and the run ends when the stream falls silent.
#[test]
fn a_udp_stream_at_10_fps_is_processed_whole() {
    if !have_ffmpeg() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let (seq, nut) = rendered_video(dir.path(), 30, 10);
    let port = std::net::UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let out = dir.path().join("out");
    let source = format!("udp://127.0.0.1:{port}?timeout=2000000");
    let run = spawn_live(source.as_ref(), &seq, &out);
    // ffmpeg listens before the stream starts.
    std::thread::sleep(std::time::Duration::from_secs(1));
    let served = Command::new("ffmpeg")
        .args(["-v", "error", "-re", "-i"])
        .arg(&nut)
        .args(["-c:v", "mpeg2video", "-q:v", "2", "-f", "mpegts"])
        .arg(format!("udp://127.0.0.1:{port}?pkt_size=1316"))
        .status()
        .unwrap();
    assert!(served.success());
    let output = run.wait_with_output().unwrap();
    let (stdout, stderr) = text(&output);
    assert!(output.status.success(), "{stderr}");
    assert!(
        stderr.contains("30 frames received, 30 processed, 0 dropped"),
        "{stderr}"
    );
    assert_eq!(tum_lines(&stdout).len(), 30);
}

#[test]
fn a_live_run_needs_a_calibration_and_a_source_it_can_read() {
    let dir = tempfile::tempdir().unwrap();
    let clip = dir.path().join("clip.mkv");
    std::fs::write(&clip, b"not a video").unwrap();
    let out = dir.path().join("out");
    let run = monocle(&[
        "run",
        "--live",
        clip.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let (_, stderr) = text(&run);
    assert!(!run.status.success());
    assert!(stderr.contains("--camera FILE"), "{stderr}");
    let k = dir.path().join("K.txt");
    std::fs::write(&k, "300 0 160\n0 300 120\n0 0 1\n").unwrap();
    for (source, says) in [
        ("ftp://host/clip", "ftp://"),
        (clip.to_str().unwrap(), "cannot read it live"),
        (dir.path().to_str().unwrap(), "named pipe"),
    ] {
        let run = monocle(&[
            "run",
            "--live",
            source,
            "--camera",
            k.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        let (_, stderr) = text(&run);
        assert!(!run.status.success());
        assert!(stderr.contains(says), "{stderr}");
    }
    // Options that need a dataset are refused with --live.
    let run = monocle(&["run", "--live", clip.to_str().unwrap(), "--bench"]);
    assert!(!run.status.success());
    assert!(text(&run).1.contains("--bench"), "{}", text(&run).1);
    assert!(!out.join("trajectory.tum").exists());
}
