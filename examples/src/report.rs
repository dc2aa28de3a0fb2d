//! What `monocle run` writes beside the trajectory: `eval.json` (when there is ground truth),
//! the plots, and `report.html`, one self-contained page with the images embedded.

use std::fmt::Write as _;
use std::path::Path;

use base64::Engine as _;
use monocle_datasets::Dataset;
use monocle_pipeline::PipelineConfig;
use monocle_run::{RunOutput, RunStats, TimeStats};
use nalgebra::Point3;
use plotters::style::RGBColor;

use crate::eval::Evaluation;
use crate::fusion::FusionRun;
use monocle_pipeline::WorldFromCamera;
use monocle_plot as plots;

type Res<T> = Result<T, Box<dyn std::error::Error>>;

fn write(path: &Path, bytes: impl AsRef<[u8]>) -> Res<()> {
    Ok(monocle_io::atomic::write_atomic(path, bytes.as_ref())?)
}

/// What a report is about.
pub struct Run<'a> {
    /// The output folder.
    pub out: &'a Path,
    /// How to name the dataset.
    pub dataset_path: &'a str,
    pub ds: &'a dyn Dataset,
    pub output: &'a RunOutput,
    pub config: &'a PipelineConfig,
    /// The run's `stats.json`.
    pub stats: &'a RunStats,
    /// The evaluation against the ground truth, if there is one.
    pub evaluation: Option<&'a Evaluation>,
    /// The poses written to `trajectory.tum` (fused with odometry when there is some).
    pub poses: &'a [WorldFromCamera],
    /// The fusion with odometry, if any.
    pub fusion: Option<&'a FusionRun>,
}

/// Writes `eval.json` (with ground truth), `trajectory.png`, `error.png` (with ground truth),
/// `counts.png` and `report.html` into `run.out`.
pub fn write_all(run: &Run) -> Res<()> {
    let Run {
        out,
        ds,
        output,
        evaluation,
        poses,
        fusion,
        ..
    } = *run;
    let mut images: Vec<(&str, &str)> = Vec::new();
    let estimate: Vec<Point3<f64>> = poses
        .iter()
        .map(|p| Point3::from(*p.translation()))
        .collect();
    if let (Some(gt), Some(ev)) = (ds.ground_truth(), evaluation) {
        let gt = &gt[output.range.clone()];
        write(
            &out.join("eval.json"),
            serde_json::to_string_pretty(&ev.json)? + "\n",
        )?;
        let ate = &ev.ate;
        let aligned: Vec<Point3<f64>> = estimate.iter().map(|p| ate.alignment.apply(p)).collect();
        let reference: Vec<Point3<f64>> =
            gt.iter().map(|p| Point3::from(*p.translation())).collect();
        match fusion {
            // Metric poses: each trajectory as it is, with the VO Sim(3)-aligned.
            Some(f) => fusion_plot(&out.join("trajectory.png"), f, output, &reference)?,
            None => plots::trajectory(
                &out.join("trajectory.png"),
                &aligned,
                &reference,
                &loop_links(run, &aligned),
            )?,
        }
        plots::series(
            &out.join("error.png"),
            "position error after Sim(3) alignment",
            "error",
            &[("error", RGBColor(200, 30, 30), ate.per_pose.clone())],
        )?;
        images.push(("trajectory.png", "Top-down trajectory: estimate (red, Sim(3)-aligned) and ground truth (black), equal axes; each loop closed joins its two places (blue)"));
        images.push(("error.png", "Position error per frame after alignment"));
    } else if let Some(f) = fusion {
        fusion_plot(&out.join("trajectory.png"), f, output, &[])?;
        images.push(("trajectory.png", "Top-down trajectory: fused (red), dead reckoning (blue), VO Sim(3)-aligned to the fused (green)"));
    } else {
        plots::trajectory(
            &out.join("trajectory.png"),
            &estimate,
            &[],
            &loop_links(run, &estimate),
        )?;
        images.push((
            "trajectory.png",
            "Top-down trajectory (no ground truth); each loop closed joins its two places (blue)",
        ));
    }
    let keypoints: Vec<f64> = output.frames.iter().map(|f| f.keypoints as f64).collect();
    let candidates: Vec<f64> = output.frames.iter().map(|f| f.candidates as f64).collect();
    plots::series(
        &out.join("counts.png"),
        "keypoints with landmarks and candidates",
        "count",
        &[
            ("keypoints", RGBColor(20, 150, 40), keypoints),
            ("candidates", RGBColor(200, 30, 30), candidates),
        ],
    )?;
    images.push((
        "counts.png",
        "Keypoints (green) and candidates (red) per frame",
    ));
    if fusion.is_some() {
        images.push((
            "scale.png",
            "Visual scale estimated from the wheel odometry, with its one-sigma band",
        ));
    }
    write(&out.join("report.html"), html(run, &images)?)?;
    Ok(())
}

/// The two places each loop joined, for the loops within the run (not those into a saved
/// map, whose matched frame is another run's): `centres` holds one point per frame of the run.
fn loop_links(run: &Run, centres: &[Point3<f64>]) -> Vec<(Point3<f64>, Point3<f64>)> {
    let at = |frame: usize| {
        let i = run.output.frames.iter().position(|f| f.index == frame)?;
        centres.get(i).copied()
    };
    run.stats
        .loops
        .iter()
        .filter(|l| !l.match_saved)
        .filter_map(|l| Some((at(l.frame)?, at(l.match_frame)?)))
        .collect()
}

/// How a loop reads: a loop or a relocalisation, within the run or into the saved map.
pub(crate) fn loop_kind(relocalises: bool, match_saved: bool) -> &'static str {
    match (relocalises, match_saved) {
        (true, true) => "relocalisation into the saved map",
        (true, false) => "relocalisation",
        (false, true) => "loop into the saved map",
        (false, false) => "loop",
    }
}

/// The loops section: each loop's frames, the similarity it measured and what it did.
fn loops_section(h: &mut String, stats: &RunStats) -> std::fmt::Result {
    writeln!(h, "<h2>Loops and relocalisations</h2>")?;
    let relocalisations = stats.loops.iter().filter(|l| l.relocalises).count();
    writeln!(
        h,
        "<p>{} loops closed, {relocalisations} of them relocalisations (a map begun after a loss of tracking joined to an earlier one); the trajectory is made of {} map{}. The last pose-graph optimisation, after the last frame, took {:.1} ms.</p>",
        stats.loops.len(),
        stats.maps,
        if stats.maps == 1 { "" } else { "s" },
        stats.loop_closure_final_ms
    )?;
    if stats.loops.is_empty() {
        return Ok(());
    }
    writeln!(h, "<table><tr><th>frame</th><th>matched frame</th><th>matches</th><th>inliers</th><th>scale</th><th>rotation (°)</th><th>translation</th><th>kind</th><th>optimised keyframes</th><th>shift</th><th>ms</th></tr>")?;
    for l in &stats.loops {
        let kind = loop_kind(l.relocalises, l.match_saved);
        let (keyframes, shift) = l
            .optimisation
            .map_or(("—".to_string(), "—".to_string()), |o| {
                (o.keyframes.to_string(), format!("{:.3}", o.shift))
            });
        writeln!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{:.4}</td><td>{:.2}</td><td>{:.3}</td><td>{kind}</td><td>{keyframes}</td><td>{shift}</td><td>{:.1}</td></tr>",
            l.frame, l.match_frame, l.matches, l.inliers, l.scale, l.rotation_deg, l.translation, l.ms
        )?;
    }
    writeln!(h, "</table><p>The scale, rotation and translation are the similarity from the query keyframe's camera into the matched one's (the drift between the visits); shift is how far the optimisation moved the newest keyframe, in the map's units.</p>")
}

/// The top-down plot of a fused run: ground truth, fused, dead reckoning, and the VO
/// Sim(3)-aligned to the ground truth (or to the fused poses without one).
fn fusion_plot(
    path: &Path,
    f: &FusionRun,
    output: &RunOutput,
    reference: &[Point3<f64>],
) -> Res<()> {
    let centres = |p: &[WorldFromCamera]| -> Vec<Point3<f64>> {
        p.iter().map(|p| Point3::from(*p.translation())).collect()
    };
    let fused = centres(&f.fused.poses);
    let dead: Vec<Point3<f64>> = f
        .dead_reckoning
        .iter()
        .flatten()
        .flatten()
        .map(|p| Point3::from(*p.translation()))
        .collect();
    let vision = centres(&output.poses());
    let target = if reference.is_empty() {
        &fused[..]
    } else {
        reference
    };
    let vision = match monocle_eval::align(&vision, target, monocle_eval::Alignment::Sim3) {
        Ok(s) => vision.iter().map(|p| s.apply(p)).collect(),
        Err(_) => Vec::new(),
    };
    plots::trajectories(
        path,
        "trajectory (top-down, metric: fused with odometry)",
        &[
            ("ground truth", RGBColor(0, 0, 0), reference),
            ("fused", RGBColor(200, 30, 30), &fused),
            ("dead reckoning", RGBColor(30, 60, 200), &dead),
            ("VO, Sim(3)-aligned", RGBColor(30, 150, 40), &vision),
        ],
    )
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

fn html(run: &Run, images: &[(&str, &str)]) -> Res<String> {
    let Run {
        out,
        dataset_path,
        ds,
        output,
        config,
        stats,
        evaluation,
        ..
    } = *run;
    let mut h = String::from(
        "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>monocle report</title>\n<style>body{font-family:sans-serif;max-width:960px;margin:2em auto;color:#222}table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:4px 10px;text-align:right}th:first-child,td:first-child{text-align:left}pre{background:#f4f4f4;padding:1em;overflow-x:auto}img{max-width:100%;border:1px solid #ddd}</style></head><body>\n",
    );
    writeln!(h, "<h1>monocle run report</h1>")?;
    writeln!(
        h,
        "<h2>Dataset</h2><p><code>{}</code> — {} layout, frames {}..{} of {}, {}x{}, {}</p>",
        escape(dataset_path),
        ds.layout(),
        output.range.start,
        output.range.end,
        ds.len(),
        ds.camera().width(),
        ds.camera().height(),
        escape(&ds.camera().describe())
    )?;
    writeln!(
        h,
        "<p>{} frames, {} localised, {} re-initialisations, {} landmarks.</p>",
        output.frames.len(),
        output.frames_tracked(),
        output.reinitialisations,
        output.landmarks.len()
    )?;
    // The ground truth is drawn only where the estimate could be aligned to it.
    let ground_truth = ds
        .ground_truth()
        .filter(|_| evaluation.is_some())
        .map(|g| &g[output.range.clone()]);
    h += &crate::report_view::section(&crate::report_view::View {
        poses: run.poses,
        landmarks: &output.landmarks,
        ground_truth,
        alignment: evaluation.map(|e| e.ate.alignment),
    });
    loops_section(&mut h, stats)?;
    writeln!(h, "<h2>Time per frame (ms)</h2><table><tr><th>stage</th><th>median</th><th>p90</th><th>total</th></tr>")?;
    let row = |h: &mut String, name: &str, t: &TimeStats| {
        let _ = writeln!(
            h,
            "<tr><td>{name}</td><td>{:.2}</td><td>{:.2}</td><td>{:.0}</td></tr>",
            t.median_ms, t.p90_ms, t.total_ms
        );
    };
    let s = &stats.stages;
    for (stage, t) in [
        ("pyramid", &s.pyramid),
        ("tracking", &s.tracking),
        ("localisation", &s.localisation),
        ("mapping", &s.mapping),
        ("ba", &s.ba),
        ("loop_closure", &s.loop_closure),
    ] {
        row(&mut h, stage, t);
    }
    row(&mut h, "whole frame", &stats.ms_per_frame);
    row(
        &mut h,
        &format!("keyframes ({})", stats.keyframes),
        &stats.ms_per_keyframe,
    );
    row(
        &mut h,
        "tracked frames between keyframes",
        &stats.ms_between_keyframes,
    );
    writeln!(h, "</table>")?;
    if let Some(ev) = evaluation {
        writeln!(h, "<h2>Accuracy</h2><pre>{}</pre>", escape(&ev.text))?;
    }
    writeln!(h, "<h2>Plots</h2>")?;
    for (file, caption) in images {
        let bytes = std::fs::read(out.join(file)).map_err(|e| format!("{file}: {e}"))?;
        let b64 = base64::engine::general_purpose::STANDARD.encode(bytes);
        writeln!(h, "<figure><img alt=\"{file}\" src=\"data:image/png;base64,{b64}\"><figcaption>{}</figcaption></figure>", escape(caption))?;
    }
    writeln!(
        h,
        "<h2>Configuration</h2><pre>{}</pre>",
        escape(&config.to_toml_string())
    )?;
    writeln!(h, "</body></html>")?;
    Ok(h)
}
