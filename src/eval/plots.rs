//! The evaluation's figures (plotters), each written as SVG and PNG: a reconstruction
//! example with a zoom and the jitter around the smoothed path, and box plots of the metrics.
//!
//! Text uses DejaVu Sans, embedded (assets/fonts), so no system font library is needed.

use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::coord::ranged1d::{Ranged, ValueFormatter};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;

use super::metrics::smoothed_path;
use super::suite::{Evaluation, Metric, Series, Summary};
use crate::fsutil::{write_bytes_atomic, WriteError};
use crate::kbm::DT;
use crate::model::Variant;

#[cfg(not(target_arch = "wasm32"))]
static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
const FAMILY: &str = "sans-serif";

/// A figure that could not be drawn or written.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    #[error("drawing {figure}: {message}")]
    Draw { figure: String, message: String },
    #[error(transparent)]
    Write(#[from] WriteError),
}

/// Registers the embedded font once. In the browser plotters draws text with the canvas's
/// own fonts instead.
fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The font is compiled in; it parses.
        #[cfg(not(target_arch = "wasm32"))]
        let _ = plotters::style::register_font(FAMILY, FontStyle::Normal, FONT);
    });
}

/// The colour of a series: black for the ground truth, one fixed colour per variant.
pub fn color(s: &Series) -> RGBColor {
    match s.variant {
        None => RGBColor(30, 30, 30),
        Some(Variant::Ae) => RGBColor(214, 39, 40),
        Some(Variant::Action) => RGBColor(31, 119, 180),
        Some(Variant::PitaRec) => RGBColor(255, 127, 14),
        Some(Variant::PitaPhy) => RGBColor(44, 160, 44),
    }
}

type DrawResult<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// Something drawable on any plotters backend (so that SVG and PNG share one drawing).
trait Figure {
    fn size(&self) -> (u32, u32);
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB>;
}

/// Draws `fig` as `stem.svg` and `stem.png` in `dir`; returns the two paths.
fn save(fig: &impl Figure, dir: &Path, stem: &str) -> Result<Vec<PathBuf>, PlotError> {
    register_font();
    let err = |message: String| PlotError::Draw {
        figure: stem.to_string(),
        message,
    };
    let (w, h) = fig.size();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
        fig.draw(&root).map_err(|e| err(e.to_string()))?;
        root.present().map_err(|e| err(e.to_string()))?;
    }
    let mut rgb = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        fig.draw(&root).map_err(|e| err(e.to_string()))?;
        root.present().map_err(|e| err(e.to_string()))?;
    }
    let rgba: Vec<u8> = rgb
        .chunks_exact(3)
        .flat_map(|p| [p[0], p[1], p[2], 255])
        .collect();
    let size = tiny_skia::IntSize::from_wh(w, h).ok_or_else(|| err("empty figure".into()))?;
    let png = tiny_skia::Pixmap::from_vec(rgba, size)
        .ok_or_else(|| err("pixel buffer".into()))?
        .encode_png()
        .map_err(|e| err(e.to_string()))?;
    let svg_path = dir.join(format!("{stem}.svg"));
    let png_path = dir.join(format!("{stem}.png"));
    write_bytes_atomic(&svg_path, svg.as_bytes())?;
    write_bytes_atomic(&png_path, &png)?;
    Ok(vec![svg_path, png_path])
}

/// Writes all figures of `ev` into `dir`; returns the files written.
pub fn write_figures(ev: &Evaluation, dir: &Path) -> Result<Vec<PathBuf>, PlotError> {
    let mut files = save(&ExampleFigure { ev }, dir, "reconstruction_example")?;
    for metric in Metric::ALL {
        let series: Vec<&Series> = ev
            .series
            .iter()
            .filter(|s| metric != Metric::Rmse || !s.is_truth())
            .collect();
        let fig = BoxFigure {
            title: match metric {
                Metric::Rmse => "Reconstruction RMSE on the validation windows",
                Metric::AbsAccel => "Absolute acceleration a KBM needs to follow the positions",
                Metric::AbsKappa => "Absolute curvature a KBM needs to follow the positions",
                Metric::AbsAccel3pt => {
                    "Absolute acceleration of the positions, three-point stencil"
                }
                Metric::UkfDistance => "Distance of the positions to their UKF-smoothed path",
            },
            y_label: metric.label(),
            log: metric != Metric::Rmse,
            boxes: series
                .iter()
                .map(|s| (s.name.clone(), s.summary(metric), color(s)))
                .collect(),
        };
        files.extend(save(&fig, dir, metric.key())?);
    }
    Ok(files)
}

/// A box plot: boxes from q1 to q3, a median line, whiskers from the 5th to the 95th
/// percentile, a cross at the mean. Outliers are not drawn (hundreds of thousands of
/// steps); the table gives the maximum.
struct BoxFigure {
    title: &'static str,
    y_label: &'static str,
    log: bool,
    boxes: Vec<(String, Summary, RGBColor)>,
}

impl Figure for BoxFigure {
    fn size(&self) -> (u32, u32) {
        (900, 520)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        root.fill(&WHITE)?;
        let n = self.boxes.len().max(1);
        let lo = self
            .boxes
            .iter()
            .map(|b| b.1.p5.min(b.1.mean))
            .fold(f64::INFINITY, f64::min);
        let hi = self
            .boxes
            .iter()
            .map(|b| b.1.p95.max(b.1.mean))
            .fold(f64::NEG_INFINITY, f64::max);
        let hi = if hi.is_finite() && hi > 0.0 { hi } else { 1.0 };
        let mut builder = ChartBuilder::on(root);
        builder
            .caption(
                format!("{} (box: quartiles, whiskers: 5–95 %, ×: mean)", self.title),
                (FAMILY, 18),
            )
            .margin(14)
            .x_label_area_size(34)
            .y_label_area_size(74);
        let x = -0.5..n as f64 - 0.5;
        if self.log {
            let floor = hi * 1e-7;
            let lo = if lo.is_finite() && lo > floor {
                lo
            } else {
                floor
            };
            let mut chart = builder.build_cartesian_2d(x, (lo / 1.5..hi * 1.5).log_scale())?;
            self.draw_boxes(&mut chart, lo / 1.5)
        } else {
            let lo = if lo.is_finite() { lo.min(0.0) } else { 0.0 };
            let mut chart = builder.build_cartesian_2d(x, lo..hi * 1.08)?;
            self.draw_boxes(&mut chart, lo)
        }
    }
}

impl BoxFigure {
    fn draw_boxes<DB: DrawingBackend, Y>(
        &self,
        chart: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, Y>>,
        floor: f64,
    ) -> DrawResult<DB>
    where
        Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
    {
        let names: Vec<&str> = self.boxes.iter().map(|b| b.0.as_str()).collect();
        let fmt = |x: &f64| {
            let i = x.round();
            if (x - i).abs() < 1e-6 && i >= 0.0 {
                names
                    .get(i as usize)
                    .map_or(String::new(), |s| s.to_string())
            } else {
                String::new()
            }
        };
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(names.len() + 1)
            .x_label_formatter(&fmt)
            .y_desc(self.y_label)
            .label_style((FAMILY, 14))
            .draw()?;
        let c = |v: f64| v.max(floor);
        for (i, (_, s, col)) in self.boxes.iter().enumerate() {
            let x = i as f64;
            let (hw, cw) = (0.28, 0.12);
            chart.draw_series([
                Rectangle::new(
                    [(x - hw, c(s.q1)), (x + hw, c(s.q3))],
                    col.mix(0.3).filled(),
                ),
                Rectangle::new([(x - hw, c(s.q1)), (x + hw, c(s.q3))], col.stroke_width(2)),
            ])?;
            let line = |a: (f64, f64), b: (f64, f64), w: u32| {
                PathElement::new(vec![(a.0, c(a.1)), (b.0, c(b.1))], col.stroke_width(w))
            };
            chart.draw_series([
                line((x - hw, s.median), (x + hw, s.median), 3),
                line((x, s.q3), (x, s.p95), 1),
                line((x, s.q1), (x, s.p5), 1),
                line((x - cw, s.p95), (x + cw, s.p95), 1),
                line((x - cw, s.p5), (x + cw, s.p5), 1),
            ])?;
            chart.draw_series([Cross::new((x, c(s.mean)), 5, BLACK.stroke_width(1))])?;
        }
        Ok(())
    }
}

/// The example trajectory: all series overlaid (left), a zoom around the slowest stretch
/// (top right), and each series' signed distance to its own smoothed path (bottom right).
struct ExampleFigure<'a> {
    ev: &'a Evaluation,
}

/// Steps either side of the zoom centre.
const ZOOM_STEPS: usize = 25;

impl ExampleFigure<'_> {
    /// The step the zoom centres on: where the ground truth moves least over ±ZOOM_STEPS
    /// (slow stretches put the most steps, and so the most jitter, into a small box).
    fn zoom_step(&self) -> usize {
        let t = &self.ev.series[0].example;
        let n = t.len();
        if n <= 2 * ZOOM_STEPS + 1 {
            return n / 2;
        }
        (ZOOM_STEPS..n - ZOOM_STEPS)
            .min_by(|&a, &b| {
                let d = |k: usize| crate::geometry::dist(t[k - ZOOM_STEPS], t[k + ZOOM_STEPS]);
                d(a).total_cmp(&d(b))
            })
            .unwrap_or(n / 2)
    }
}

/// Bounds of points, padded to the aspect ratio `w / h` so that metres are square.
fn square_bounds(pts: impl Iterator<Item = [f64; 2]>, w: f64, h: f64, pad: f64) -> [f64; 4] {
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for p in pts {
        x0 = x0.min(p[0]);
        x1 = x1.max(p[0]);
        y0 = y0.min(p[1]);
        y1 = y1.max(p[1]);
    }
    if !x0.is_finite() {
        return [-1.0, 1.0, -1.0, 1.0];
    }
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    let (mut sx, mut sy) = (
        (x1 - x0) * (1.0 + pad) + 1e-3,
        (y1 - y0) * (1.0 + pad) + 1e-3,
    );
    if sx / sy > w / h {
        sy = sx * h / w;
    } else {
        sx = sy * w / h;
    }
    [cx - sx / 2.0, cx + sx / 2.0, cy - sy / 2.0, cy + sy / 2.0]
}

/// Signed lateral distance (m, left positive) of each position to `path` at the same step.
fn lateral_offsets(xy: &[[f64; 2]], path: &[[f64; 2]]) -> Vec<f64> {
    let n = xy.len().min(path.len());
    (0..n)
        .map(|k| {
            let (a, b) = (path[k.saturating_sub(1)], path[(k + 1).min(n - 1)]);
            let (tx, ty) = (b[0] - a[0], b[1] - a[1]);
            let l = tx.hypot(ty);
            if l < 1e-9 {
                return 0.0;
            }
            let (dx, dy) = (xy[k][0] - path[k][0], xy[k][1] - path[k][1]);
            (tx * dy - ty * dx) / l
        })
        .collect()
}

impl Figure for ExampleFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (1400, 760)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        root.fill(&WHITE)?;
        let w = &self.ev.windows[self.ev.example];
        let title = format!(
            "Reconstruction of recording {} track {} from frame {} (window frame: start at 0, heading +x)",
            w.recording_id, w.track_id, w.start_frame
        );
        let root = root.titled(&title, (FAMILY, 20))?;
        let (left, right) = root.split_horizontally(700);
        let (top, bottom) = right.split_vertically(380);
        let series = &self.ev.series;
        let k = self.zoom_step();

        // Left: the whole window.
        let (lw, lh) = left.dim_in_pixel();
        let b = square_bounds(
            series.iter().flat_map(|s| s.example.iter().copied()),
            lw as f64 - 70.0,
            lh as f64 - 60.0,
            0.08,
        );
        let mut chart = ChartBuilder::on(&left)
            .margin(10)
            .x_label_area_size(30)
            .y_label_area_size(40)
            .build_cartesian_2d(b[0]..b[1], b[2]..b[3])?;
        chart
            .configure_mesh()
            .x_desc("x (m)")
            .y_desc("y (m)")
            .label_style((FAMILY, 13))
            .draw()?;
        for s in series {
            let col = color(s);
            chart
                .draw_series(LineSeries::new(
                    s.example.iter().map(|p| (p[0], p[1])),
                    col.stroke_width(if s.is_truth() { 3 } else { 2 }),
                ))?
                .label(s.name.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], col.stroke_width(3))
                });
        }

        // Top right: the zoom, all series, every step marked.
        let (tw, th) = top.dim_in_pixel();
        let zoom_pts = |s: &Series| {
            let lo = k.saturating_sub(ZOOM_STEPS);
            let hi = (k + ZOOM_STEPS + 1).min(s.example.len());
            s.example[lo..hi].to_vec()
        };
        let z = square_bounds(
            series.iter().flat_map(|s| zoom_pts(s).into_iter()),
            tw as f64 - 70.0,
            th as f64 - 60.0,
            0.1,
        );
        chart.draw_series([Rectangle::new(
            [(z[0], z[2]), (z[1], z[3])],
            BLACK.stroke_width(1),
        )])?;
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.4))
            .label_font((FAMILY, 14))
            .draw()?;
        let mut zc = ChartBuilder::on(&top)
            .caption(
                format!(
                    "zoom: {:.1} s around t = {:.1} s (the box on the left), one dot per step",
                    2.0 * ZOOM_STEPS as f64 * DT,
                    k as f64 * DT
                ),
                (FAMILY, 14),
            )
            .margin(8)
            .x_label_area_size(28)
            .y_label_area_size(50)
            .build_cartesian_2d(z[0]..z[1], z[2]..z[3])?;
        zc.configure_mesh().label_style((FAMILY, 12)).draw()?;
        for s in series {
            let col = color(s);
            let pts = zoom_pts(s);
            zc.draw_series(LineSeries::new(
                pts.iter().map(|p| (p[0], p[1])),
                col.mix(0.6).stroke_width(1),
            ))?;
            zc.draw_series(
                pts.iter()
                    .map(|p| Circle::new((p[0], p[1]), 2, col.filled())),
            )?;
        }

        // Bottom right: jitter, as the signed distance to each series' own smoothed path.
        let offsets: Vec<Vec<f64>> = series
            .iter()
            .map(|s| {
                smoothed_path(&s.example, DT, &self.ev.settings)
                    .map(|p| lateral_offsets(&s.example, &p))
                    .unwrap_or_default()
            })
            .collect();
        let m = offsets
            .iter()
            .flatten()
            .fold(0.0f64, |a, &b| a.max(b.abs()))
            .max(1e-3)
            * 100.0
            * 1.1;
        let t_end = series[0].example.len() as f64 * DT;
        let mut jc = ChartBuilder::on(&bottom)
            .caption(
                "signed distance to the series' own UKF-smoothed path (the smoothness metric)",
                (FAMILY, 14),
            )
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(50)
            .build_cartesian_2d(0.0..t_end, -m..m)?;
        jc.configure_mesh()
            .x_desc("t (s)")
            .y_desc("cm")
            .label_style((FAMILY, 12))
            .draw()?;
        for (s, off) in series.iter().zip(&offsets) {
            jc.draw_series(LineSeries::new(
                off.iter()
                    .enumerate()
                    .map(|(i, &d)| (i as f64 * DT, d * 100.0)),
                color(s).stroke_width(1),
            ))?;
        }
        Ok(())
    }
}
