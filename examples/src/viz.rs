//! The VAMR screencast view (the figure of the VAMR mini-project statement), one PNG
//! per frame: the image with keypoints (green), candidates (red) and their motion since the
//! previous frame; the last 20 camera positions with the current landmarks (top-down); the
//! keypoint count over the last 20 frames; the full trajectory, with the loops closed so far
//! as segments between the places they joined. Assembled into an MP4 when
//! ffmpeg is on PATH.

use std::collections::VecDeque;
use std::path::{Path, PathBuf};

use image::{GrayImage, Rgb, RgbImage};
use monocle_pipeline::{FrameResult, VisualOdometry};
use plotters::prelude::*;

type Res<T> = Result<T, Box<dyn std::error::Error>>;

const W: u32 = 1280;
const H: u32 = 800;
const TOP: u32 = 480;
const HISTORY: usize = 20;

/// Writes the frames of one run.
pub(crate) struct Viz {
    folder: crate::output::OutputDir,
    dir: PathBuf,
    every: usize,
    counts: VecDeque<(usize, usize)>,
    /// The loops closed so far within this run (the keyframe that found it, the frame it
    /// found), and how the last one reads.
    loops: Vec<(usize, usize)>,
    last_loop: Option<String>,
    written: usize,
}

impl Viz {
    /// Claims `dir` (see `crate::output`); `force` replaces files monocle did not write.
    pub fn new(dir: &Path, every: usize, force: bool) -> Res<Self> {
        let folder = crate::output::OutputDir::claim(
            dir,
            "--viz",
            "monocle run --viz",
            crate::output::Keep::Subfolders,
            force,
        )?;
        Ok(Self {
            dir: folder.path().to_path_buf(),
            folder,
            every: every.max(1),
            counts: VecDeque::new(),
            loops: Vec::new(),
            last_loop: None,
            written: 0,
        })
    }

    /// Records the frame, and draws it if it is one of every N.
    pub fn frame(&mut self, r: &FrameResult, vo: &VisualOdometry, image: &GrayImage) -> Res<()> {
        self.counts.push_back((r.index, r.keypoints));
        while self.counts.len() > HISTORY {
            self.counts.pop_front();
        }
        if let Some(event) = &r.loop_closure {
            let e = &event.edge;
            // A saved map's frame is a frame of the run that saved it: no place here.
            if !e.match_saved {
                self.loops.push((e.query_frame, e.match_frame));
            }
            self.last_loop = Some(format!(
                "last {}: frame {} to frame {}, {} inliers",
                crate::report::loop_kind(e.relocalises, e.match_saved),
                e.query_frame,
                e.match_frame,
                e.inliers
            ));
        }
        if !r.index.is_multiple_of(self.every) {
            return Ok(());
        }
        let mut canvas = RgbImage::from_pixel(W, H, Rgb([255, 255, 255]));
        draw_image_panel(&mut canvas, vo, image);
        let poses = vo.trajectory();
        let centres: Vec<(f64, f64)> = poses
            .iter()
            .map(|p| (p.translation().x, p.translation().z))
            .collect();
        let recent = &centres[centres.len().saturating_sub(HISTORY)..];
        let landmarks: Vec<(f64, f64)> = vo
            .tracks()
            .filter_map(|t| t.landmark)
            .map(|x| (x.x, x.z))
            .collect();
        {
            let buf: &mut [u8] = &mut canvas;
            let root = BitMapBackend::with_buffer(buf, (W, H)).into_drawing_area();
            let (top, bottom) = root.split_vertically(TOP);
            let (_, top_right) = top.split_horizontally(W / 2);
            let (bottom_left, bottom_right) = bottom.split_horizontally(W / 2);
            let text = monocle_plot::has_font();
            xz_panel(
                &top_right,
                "last 20 positions and current landmarks (x-z)",
                recent,
                &landmarks,
                &[],
                text,
            )?;
            count_panel(&bottom_left, &self.counts, text)?;
            let links: Vec<_> = self
                .loops
                .iter()
                .filter_map(|&(q, m)| Some((*centres.get(q)?, *centres.get(m)?)))
                .collect();
            let title = match &self.last_loop {
                Some(last) => format!("full trajectory (x-z); {last}"),
                None => "full trajectory (x-z)".to_string(),
            };
            xz_panel(&bottom_right, &title, &centres, &[], &links, text)?;
            root.present()?;
        }
        let path = self.dir.join(format!("frame_{:06}.png", self.written));
        monocle_io::image_io::write_rgb_png(&path, &canvas)?;
        self.written += 1;
        Ok(())
    }

    /// Assembles `run.mp4` with ffmpeg if it is installed; says what it did.
    pub fn finish(self) -> Res<String> {
        let mp4 = self.dir.join("run.mp4");
        // Encoded under a temporary name and renamed: no reader sees half a video.
        let temp = monocle_io::atomic::temp_path(&mp4);
        let status = std::process::Command::new("ffmpeg")
            .args(["-y", "-loglevel", "error", "-framerate", "10", "-i"])
            .arg(self.dir.join("frame_%06d.png"))
            .args([
                "-pix_fmt",
                "yuv420p",
                "-vf",
                "pad=ceil(iw/2)*2:ceil(ih/2)*2",
            ])
            .arg(&temp)
            .status();
        let status = status.map(|s| s.success() && std::fs::rename(&temp, &mp4).is_ok());
        let _ = std::fs::remove_file(&temp);
        let target = self.folder.target().to_path_buf();
        let written = self.written;
        self.folder.commit()?;
        Ok(match status {
            Ok(true) => format!(
                "{written} frames and {} in {}",
                target.join("run.mp4").display(),
                target.display()
            ),
            _ => format!(
                "{written} frames in {} (no MP4: ffmpeg is not on PATH or failed)",
                target.display()
            ),
        })
    }
}

/// The image, scaled to fit the top-left panel, with the tracks drawn on it.
fn draw_image_panel(canvas: &mut RgbImage, vo: &VisualOdometry, image: &GrayImage) {
    let (pw, ph) = (W / 2, TOP);
    let s = (pw as f64 / image.width() as f64).min(ph as f64 / image.height() as f64);
    let (w, h) = (
        (image.width() as f64 * s) as u32,
        (image.height() as f64 * s) as u32,
    );
    let (ox, oy) = ((pw - w) / 2, (ph - h) / 2);
    for y in 0..h {
        for x in 0..w {
            let sx = ((x as f64 + 0.5) / s) as u32;
            let sy = ((y as f64 + 0.5) / s) as u32;
            let v = image.get_pixel(sx.min(image.width() - 1), sy.min(image.height() - 1))[0];
            canvas.put_pixel(ox + x, oy + y, Rgb([v, v, v]));
        }
    }
    let to = |p: nalgebra::Point2<f64>| (ox as f64 + (p.x + 0.5) * s, oy as f64 + (p.y + 0.5) * s);
    for t in vo.tracks() {
        let colour = if t.landmark.is_some() {
            Rgb([0, 200, 0])
        } else {
            Rgb([230, 0, 0])
        };
        let (a, b) = (to(t.previous), to(t.pixel));
        line(canvas, a, b, Rgb([255, 220, 0]));
        for dy in -1i32..=1 {
            for dx in -1i32..=1 {
                put(
                    canvas,
                    b.0 as i64 + dx as i64,
                    b.1 as i64 + dy as i64,
                    colour,
                );
            }
        }
    }
}

fn put(canvas: &mut RgbImage, x: i64, y: i64, c: Rgb<u8>) {
    if x >= 0 && y >= 0 && (x as u32) < W / 2 && (y as u32) < TOP {
        canvas.put_pixel(x as u32, y as u32, c);
    }
}

/// A straight segment by uniform steps (enough for short track motions).
fn line(canvas: &mut RgbImage, a: (f64, f64), b: (f64, f64), c: Rgb<u8>) {
    let n = ((b.0 - a.0).abs().max((b.1 - a.1).abs()).ceil() as usize).clamp(1, 2000);
    for k in 0..=n {
        let t = k as f64 / n as f64;
        put(
            canvas,
            (a.0 + t * (b.0 - a.0)) as i64,
            (a.1 + t * (b.1 - a.1)) as i64,
            c,
        );
    }
}

/// A segment between two positions of the x-z plane.
type Link = ((f64, f64), (f64, f64));

type Area<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;

/// Positions (line), landmarks (dots) and links between positions (loops) in the x-z plane,
/// equal axes.
fn xz_panel(
    area: &Area,
    title: &str,
    path: &[(f64, f64)],
    points: &[(f64, f64)],
    links: &[Link],
    text: bool,
) -> Res<()> {
    let all = path.iter().chain(points);
    let (mut x0, mut x1, mut z0, mut z1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for &(x, z) in all.clone() {
        x0 = x0.min(x);
        x1 = x1.max(x);
        z0 = z0.min(z);
        z1 = z1.max(z);
    }
    if !x0.is_finite() {
        (x0, x1, z0, z1) = (-1.0, 1.0, -1.0, 1.0);
    }
    let (w, h) = area.dim_in_pixel();
    let aspect = (w as f64 - 60.0).max(1.0) / (h as f64 - 60.0).max(1.0);
    let (cx, cz) = (0.5 * (x0 + x1), 0.5 * (z0 + z1));
    let half_z = (0.5 * (z1 - z0)).max(0.5 * (x1 - x0) / aspect).max(0.5) * 1.1;
    let half_x = half_z * aspect;
    let mut b = ChartBuilder::on(area);
    b.margin(10);
    if text {
        b.caption(title, ("sans-serif", 16))
            .x_label_area_size(25)
            .y_label_area_size(40);
    }
    let mut chart = b.build_cartesian_2d(cx - half_x..cx + half_x, cz - half_z..cz + half_z)?;
    if text {
        chart
            .configure_mesh()
            .x_desc("x")
            .y_desc("z")
            .label_style(("sans-serif", 11))
            .draw()?;
    }
    chart.draw_series(points.iter().map(|&p| Circle::new(p, 1, BLACK.filled())))?;
    chart.draw_series(
        links
            .iter()
            .map(|&(a, b)| PathElement::new([a, b], MAGENTA.stroke_width(1))),
    )?;
    chart.draw_series(LineSeries::new(path.iter().copied(), BLUE.stroke_width(2)))?;
    if let Some(&last) = path.last() {
        chart.draw_series(std::iter::once(Circle::new(last, 4, RED.filled())))?;
    }
    Ok(())
}

/// Keypoints over the last frames.
fn count_panel(area: &Area, counts: &VecDeque<(usize, usize)>, text: bool) -> Res<()> {
    let first = counts.front().map_or(0, |c| c.0) as f64;
    let last = counts
        .back()
        .map_or(1, |c| c.0)
        .max(counts.front().map_or(0, |c| c.0) + 1) as f64;
    let top = counts.iter().map(|c| c.1).max().unwrap_or(1).max(1) as f64 * 1.1;
    let mut b = ChartBuilder::on(area);
    b.margin(10);
    if text {
        b.caption(
            "keypoints with landmarks, last 20 frames",
            ("sans-serif", 16),
        )
        .x_label_area_size(25)
        .y_label_area_size(40);
    }
    let mut chart = b.build_cartesian_2d(first..last, 0.0..top)?;
    if text {
        chart
            .configure_mesh()
            .x_desc("frame")
            .label_style(("sans-serif", 11))
            .draw()?;
    }
    chart.draw_series(LineSeries::new(
        counts.iter().map(|&(i, n)| (i as f64, n as f64)),
        GREEN.stroke_width(2),
    ))?;
    Ok(())
}
