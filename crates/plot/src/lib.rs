//! PNG plots of a run (plotters' bitmap backend), each written atomically: the top-down
//! trajectory against the aligned ground truth with equal axes and the loops closed, the
//! trajectory error over time, and the keypoint and candidate counts over time. Text needs a
//! TrueType font: the first of a few common system fonts found is used, and without one the
//! plots are drawn without labels.

use std::path::Path;
use std::sync::OnceLock;

use nalgebra::Point3;
use plotters::prelude::*;

/// A plot written, or why not (naming the file).
pub type PlotResult = Result<(), Box<dyn std::error::Error>>;

/// Writes an RGB canvas as PNG, with `image`'s encoder (plotters' own encoder would build a
/// second, older version of `image`).
/// The file is written atomically, and every error names it.
pub fn save_png(path: &Path, w: u32, h: u32, canvas: Vec<u8>) -> PlotResult {
    let img = image::RgbImage::from_raw(w, h, canvas)
        .ok_or_else(|| format!("{}: plot canvas of the wrong size", path.display()))?;
    Ok(monocle_io::image_io::write_rgb_png(path, &img)?)
}

/// Names `path` in the error of drawing it (plotters' errors name nothing).
fn naming(path: &Path, drawn: PlotResult) -> PlotResult {
    drawn.map_err(|e| {
        let message = e.to_string();
        if message.contains(&path.display().to_string()) {
            e
        } else {
            format!("{}: {message}", path.display()).into()
        }
    })
}

const FONTS: [&str; 4] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
    "/System/Library/Fonts/Supplemental/Arial.ttf",
];

/// Registers a system font once; whether text can be drawn.
pub fn has_font() -> bool {
    static FONT: OnceLock<bool> = OnceLock::new();
    *FONT.get_or_init(|| {
        FONTS.iter().any(|p| {
            std::fs::read(p).ok().is_some_and(|bytes| {
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_ok()
            })
        })
    })
}

/// The two axes (of x, y, z) along which the reference moves most: the top-down view. The
/// camera's y points down, so y needs twice the spread of another axis to be shown (a
/// vehicle's path is then seen from above, in x and z).
fn plane_axes(points: &[Point3<f64>]) -> (usize, usize) {
    let spread = |k: usize| extent(points, k).map_or(0.0, |(lo, hi)| hi - lo);
    let weight = |k: usize| if k == 1 { 0.5 } else { 1.0 };
    let mut axes = [0usize, 2, 1];
    axes.sort_by(|&a, &b| (weight(b) * spread(b)).total_cmp(&(weight(a) * spread(a))));
    let (a, b) = (axes[0].min(axes[1]), axes[0].max(axes[1]));
    (a, b)
}

/// Whether every coordinate is finite: a diverged run's poses are drawn without the
/// non-finite ones (which would break the axes' ranges and the line rasteriser).
fn is_finite(p: &Point3<f64>) -> bool {
    p.iter().all(|v| v.is_finite())
}

/// The smallest and largest finite coordinate `k` of `points`; `None` without a finite point.
fn extent(points: &[Point3<f64>], k: usize) -> Option<(f64, f64)> {
    let (lo, hi) = points
        .iter()
        .filter(|p| is_finite(p))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p[k]), hi.max(p[k]))
        });
    (hi >= lo).then_some((lo, hi))
}

/// The top-down trajectory (estimate aligned to the reference), equal axes, with the loops
/// closed drawn as segments between the two places each one joined.
pub fn trajectory(
    path: &Path,
    estimate: &[Point3<f64>],
    reference: &[Point3<f64>],
    loops: &[(Point3<f64>, Point3<f64>)],
) -> PlotResult {
    let lines: &[(&str, RGBColor, &[Point3<f64>])] = &[
        ("ground truth", BLACK, reference),
        ("monocle", RED, estimate),
    ];
    naming(
        path,
        draw_trajectories(
            path,
            "trajectory (top-down, estimate Sim(3)-aligned)",
            lines,
            loops,
        ),
    )
}

/// Several top-down trajectories in one plot, equal axes; the plane is chosen from the first
/// non-empty one.
pub fn trajectories(
    path: &Path,
    caption: &str,
    lines: &[(&str, RGBColor, &[Point3<f64>])],
) -> PlotResult {
    naming(path, draw_trajectories(path, caption, lines, &[]))
}

fn draw_trajectories(
    path: &Path,
    caption: &str,
    lines: &[(&str, RGBColor, &[Point3<f64>])],
    links: &[(Point3<f64>, Point3<f64>)],
) -> PlotResult {
    let (w, h) = (900u32, 700u32);
    let mut canvas = vec![0u8; 3 * w as usize * h as usize];
    {
        let root = BitMapBackend::with_buffer(&mut canvas, (w, h)).into_drawing_area();
        root.fill(&WHITE)?;
        let all: Vec<Point3<f64>> = lines.iter().flat_map(|l| l.2.iter().copied()).collect();
        let first = lines
            .iter()
            .map(|l| l.2)
            .find(|p| !p.is_empty())
            .unwrap_or(&[]);
        let (a, b) = plane_axes(first);
        // Nothing finite to draw: any range will do.
        let range = |k: usize| extent(&all, k).unwrap_or((0.0, 1.0));
        let ((x0, x1), (y0, y1)) = (range(a), range(b));
        // Equal axes: widen the narrower range to the plot's aspect ratio.
        let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        let aspect = (w as f64 - 80.0) / (h as f64 - 80.0);
        let half_y = (0.5 * (y1 - y0)).max(0.5 * (x1 - x0) / aspect).max(1e-3) * 1.05;
        let half_x = half_y * aspect;
        let names = ["x", "y", "z"];
        let mut builder = ChartBuilder::on(&root);
        builder.margin(15);
        if has_font() {
            builder
                .caption(caption, ("sans-serif", 22))
                .x_label_area_size(35)
                .y_label_area_size(50);
        }
        let mut chart =
            builder.build_cartesian_2d(cx - half_x..cx + half_x, cy - half_y..cy + half_y)?;
        if has_font() {
            chart
                .configure_mesh()
                .x_desc(names[a])
                .y_desc(names[b])
                .draw()?;
        }
        let line = |pts: &[Point3<f64>]| {
            pts.iter()
                .filter(|p| is_finite(p))
                .map(|p| (p[a], p[b]))
                .collect::<Vec<_>>()
        };
        // Under the trajectories: after a loop its two places coincide.
        let links: Vec<_> = links
            .iter()
            .filter(|(p, q)| is_finite(p) && is_finite(q))
            .map(|(p, q)| PathElement::new([(p[a], p[b]), (q[a], q[b])], LINK.stroke_width(2)))
            .collect();
        if !links.is_empty() {
            let n = links.len();
            let s = chart.draw_series(links)?;
            if has_font() {
                s.label(format!("loops closed ({n})"))
                    .legend(move |(x, y)| {
                        PathElement::new([(x, y), (x + 20, y)], LINK.stroke_width(2))
                    });
            }
        }
        for &(name, color, pts) in lines {
            if pts.is_empty() {
                continue;
            }
            let s = chart.draw_series(LineSeries::new(line(pts), color.stroke_width(2)))?;
            if has_font() {
                s.label(name)
                    .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], color));
            }
        }
        if has_font() {
            draw_legend(&mut chart)?;
        }
        root.present()?;
    }
    save_png(path, w, h, canvas)
}

/// The colour of a loop's link between its two places.
const LINK: RGBColor = RGBColor(30, 90, 220);

type Chart<'a, 'b> = ChartContext<
    'a,
    BitMapBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// The series labels in a framed box.
fn draw_legend<'a, 'b: 'a>(chart: &mut Chart<'a, 'b>) -> PlotResult {
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;
    Ok(())
}

/// One or more series over the frame index.
pub fn series(
    path: &Path,
    title: &str,
    y_label: &str,
    lines: &[(&str, RGBColor, Vec<f64>)],
) -> PlotResult {
    naming(path, draw_series(path, title, y_label, lines))
}

fn draw_series(
    path: &Path,
    title: &str,
    y_label: &str,
    lines: &[(&str, RGBColor, Vec<f64>)],
) -> PlotResult {
    let (w, h) = (900u32, 400u32);
    let mut canvas = vec![0u8; 3 * w as usize * h as usize];
    {
        let root = BitMapBackend::with_buffer(&mut canvas, (w, h)).into_drawing_area();
        root.fill(&WHITE)?;
        let n = lines.iter().map(|l| l.2.len()).max().unwrap_or(0).max(2);
        let top = lines
            .iter()
            .flat_map(|l| l.2.iter().copied())
            .filter(|v| v.is_finite())
            .fold(0.0f64, f64::max)
            .max(1e-9)
            * 1.05;
        let mut builder = ChartBuilder::on(&root);
        builder.margin(15);
        if has_font() {
            builder
                .caption(title, ("sans-serif", 22))
                .x_label_area_size(35)
                .y_label_area_size(60);
        }
        let mut chart = builder.build_cartesian_2d(0.0..(n - 1) as f64, 0.0..top)?;
        if has_font() {
            chart
                .configure_mesh()
                .x_desc("frame")
                .y_desc(y_label)
                .draw()?;
        }
        for (name, color, values) in lines {
            let s = chart.draw_series(LineSeries::new(
                values
                    .iter()
                    .enumerate()
                    .filter(|(_, v)| v.is_finite())
                    .map(|(i, v)| (i as f64, *v)),
                color.stroke_width(2),
            ))?;
            if has_font() {
                let c = *color;
                s.label(*name)
                    .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], c));
            }
        }
        if has_font() && lines.len() > 1 {
            draw_legend(&mut chart)?;
        }
        root.present()?;
    }
    save_png(path, w, h, canvas)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A diverged run's infinite and NaN poses are left out: the plot is drawn (they made
    /// plotters panic on a NaN range, or rasterise without end).
    #[test]
    fn non_finite_poses_are_left_out_of_the_plot() {
        let dir = tempfile::tempdir().unwrap();
        let p = |x: f64, z: f64| Point3::new(x, 0.0, z);
        let estimate = [
            p(0.0, 0.0),
            p(f64::INFINITY, 1.0),
            p(f64::NAN, 2.0),
            p(1.0, 3.0),
        ];
        let reference = [p(0.0, 0.0), p(0.5, 1.5), p(1.0, 3.0), p(1.0, 3.0)];
        // A loop to a non-finite place is left out too.
        let loops = [(estimate[0], estimate[3]), (estimate[1], estimate[3])];
        trajectory(&dir.path().join("some.png"), &estimate, &reference, &loops).unwrap();
        let none = [p(f64::NAN, 0.0), p(f64::NEG_INFINITY, 1.0)];
        trajectory(&dir.path().join("none.png"), &none, &none, &[]).unwrap();
        assert!(dir.path().join("some.png").exists() && dir.path().join("none.png").exists());
    }
}
