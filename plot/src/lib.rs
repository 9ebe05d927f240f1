//! PNG plots of hemopinn (plotters, bitmap backend, with an embedded DejaVu Sans font so that
//! no system font library is needed): stacked waveform panels, scatter panels and scatter
//! matrices. Every file is written atomically.

use std::path::{Path, PathBuf};

use plotters::element::DashedPathElement;
use plotters::prelude::*;

/// A plot that could not be drawn or written.
#[derive(Debug, thiserror::Error)]
#[error("plot {path}: {reason}")]
pub struct PlotError {
    /// The PNG being written.
    pub path: PathBuf,
    /// What failed (drawing, or the file system).
    pub reason: String,
}

/// What the drawing closures return: plotters' errors are generic over the backend, so they are
/// boxed and become a [`PlotError`] naming the file.
type Drawn = std::result::Result<(), Box<dyn std::error::Error>>;

/// This crate's result.
pub type Result<T> = std::result::Result<T, PlotError>;

static FONT: &[u8] = include_bytes!("../assets/fonts/DejaVuSans.ttf");

fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // The bytes are a valid TTF shipped with the crate; failure would be a build defect.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// A drawing area of a bitmap.
type Area<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;

/// Draws a `w x h` PNG into a temporary file beside `path` and renames it into place (atomic).
fn png_atomic(path: &Path, (w, h): (u32, u32), draw: impl FnOnce(&Area) -> Drawn) -> Result<()> {
    register_font();
    let failed = |reason: String| PlotError {
        path: path.into(),
        reason,
    };
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(|e| failed(format!("creating {}: {e}", dir.display())))?;
    let tmp = dir.join(format!(
        ".{}.{}.tmp.png",
        path.file_stem().unwrap_or_default().to_string_lossy(),
        std::process::id()
    ));
    let drawn = (|| -> Drawn {
        let root = BitMapBackend::new(&tmp, (w, h)).into_drawing_area();
        draw(&root)?;
        root.present()?;
        Ok(())
    })();
    if let Err(e) = drawn {
        let _ = std::fs::remove_file(&tmp);
        return Err(failed(e.to_string()));
    }
    std::fs::rename(&tmp, path).map_err(|e| failed(format!("renaming {} into place: {e}", tmp.display())))
}

/// One curve of a panel.
pub struct Series<'a> {
    /// Legend label.
    pub label: String,
    /// x values.
    pub x: &'a [f64],
    /// y values.
    pub y: Vec<f64>,
    /// Drawn dashed in the colour of the panel's series at this index (None: solid, in its
    /// own colour).
    pub dashed_as: Option<usize>,
}

/// Points drawn as filled circles in the colour of the panel's series at an index.
pub struct Marker {
    /// Legend label.
    pub label: String,
    /// The points.
    pub points: Vec<(f64, f64)>,
    /// The series whose colour they take.
    pub colour_of: usize,
}

/// A horizontal band between two y values across the panel, translucent, in the colour of the
/// panel's series at an index.
pub struct Band {
    /// Legend label.
    pub label: String,
    /// Its lower edge.
    pub low: f64,
    /// Its upper edge.
    pub high: f64,
    /// The series whose colour it takes.
    pub colour_of: usize,
}

/// A panel: title, axis labels, curves, and any markers and bands.
#[derive(Default)]
pub struct Panel<'a> {
    /// Caption.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// Curves.
    pub series: Vec<Series<'a>>,
    /// Points marked on them.
    pub markers: Vec<Marker>,
    /// Horizontal bands behind them.
    pub bands: Vec<Band>,
}

/// Draws panels stacked vertically into a PNG written atomically to `path`.
pub fn panels_png(path: &Path, panels: &[Panel]) -> Result<()> {
    let (w, h) = (1000u32, 380 * panels.len() as u32);
    png_atomic(path, (w, h), |root| {
        root.fill(&WHITE)?;
        let areas = root.split_evenly((panels.len(), 1));
        let colors = [BLUE, RED, GREEN, MAGENTA, CYAN, BLACK];
        for (area, panel) in areas.iter().zip(panels) {
            let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
            for s in &panel.series {
                for (&x, &y) in s.x.iter().zip(&s.y) {
                    x0 = x0.min(x);
                    x1 = x1.max(x);
                    y0 = y0.min(y);
                    y1 = y1.max(y);
                }
            }
            for &(_, y) in panel.markers.iter().flat_map(|m| &m.points) {
                (y0, y1) = (y0.min(y), y1.max(y));
            }
            for b in &panel.bands {
                (y0, y1) = (y0.min(b.low), y1.max(b.high));
            }
            let pad = 0.05 * (y1 - y0).max(1e-12);
            let mut chart = ChartBuilder::on(area)
                .caption(&panel.title, ("sans-serif", 20))
                .margin(10)
                .x_label_area_size(40)
                .y_label_area_size(60)
                .build_cartesian_2d(x0..x1, (y0 - pad)..(y1 + pad))?;
            chart
                .configure_mesh()
                .x_desc(&panel.x_label)
                .y_desc(&panel.y_label)
                .label_style(("sans-serif", 14))
                .draw()?;
            for b in &panel.bands {
                let color = colors[b.colour_of % colors.len()];
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [(x0, b.low), (x1, b.high)],
                        color.mix(0.15).filled(),
                    )))?
                    .label(b.label.clone())
                    .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 20, y + 5)], color.mix(0.15).filled()));
            }
            for (i, s) in panel.series.iter().enumerate() {
                let points = s.x.iter().copied().zip(s.y.iter().copied());
                match s.dashed_as {
                    None => {
                        let color = colors[i % colors.len()];
                        chart
                            .draw_series(LineSeries::new(points, color.stroke_width(2)))?
                            .label(s.label.clone())
                            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
                    }
                    Some(k) => {
                        let color = colors[k % colors.len()];
                        chart
                            .draw_series(DashedLineSeries::new(points, 6, 4, color.stroke_width(2)))?
                            .label(s.label.clone())
                            .legend(move |(x, y)| {
                                DashedPathElement::new(vec![(x, y), (x + 20, y)], 6, 4, color.stroke_width(2))
                            });
                    }
                }
            }
            for m in &panel.markers {
                let color = colors[m.colour_of % colors.len()];
                chart
                    .draw_series(m.points.iter().map(|&p| Circle::new(p, 6, color.filled())))?
                    .label(m.label.clone())
                    .legend(move |(x, y)| Circle::new((x + 10, y), 6, color.filled()));
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .label_font(("sans-serif", 14))
                .draw()?;
        }
        Ok(())
    })
}

/// A scatter-plot matrix of named variables (one point per subject): off-diagonal panels are
/// pairwise scatters, diagonal panels carry the variable name and range.
pub fn scatter_matrix_png(path: &Path, title: &str, vars: &[(&str, &[f64])]) -> Result<()> {
    let n = vars.len();
    let size = 260 * n as u32;
    png_atomic(path, (size, size + 40), |root| {
        root.fill(&WHITE)?;
        let (top, body) = root.split_vertically(40);
        top.titled(title, ("sans-serif", 22))?;
        let cells = body.split_evenly((n, n));
        let range = |v: &[f64]| {
            let (lo, hi) = v
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
            let pad = 0.05 * (hi - lo).max(1e-9);
            (lo - pad)..(hi + pad)
        };
        for (k, cell) in cells.iter().enumerate() {
            let (i, j) = (k / n, k % n);
            let (xn, xv) = vars[j];
            let (yn, yv) = vars[i];
            if i == j {
                let (lo, hi) = xv
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
                cell.draw(&Text::new(xn.to_string(), (20, 100), ("sans-serif", 20)))?;
                cell.draw(&Text::new(
                    format!("range {lo:.2} .. {hi:.2}"),
                    (20, 130),
                    ("sans-serif", 14),
                ))?;
                continue;
            }
            let mut chart = ChartBuilder::on(cell)
                .margin(6)
                .x_label_area_size(28)
                .y_label_area_size(40)
                .build_cartesian_2d(range(xv), range(yv))?;
            chart
                .configure_mesh()
                .x_desc(xn)
                .y_desc(yn)
                .x_labels(4)
                .y_labels(4)
                .label_style(("sans-serif", 11))
                .draw()?;
            chart.draw_series(xv.iter().zip(yv).map(|(&x, &y)| Circle::new((x, y), 3, BLUE.filled())))?;
        }
        Ok(())
    })
}

/// A scatter panel: named point series, optionally the identity line and horizontal lines.
pub struct ScatterPanel {
    /// Title.
    pub title: String,
    /// X axis label.
    pub x_label: String,
    /// Y axis label.
    pub y_label: String,
    /// (label, points).
    pub series: Vec<(String, Vec<(f64, f64)>)>,
    /// Draw y = x.
    pub identity: bool,
    /// Horizontal reference lines (dashed).
    pub hlines: Vec<f64>,
}

/// Scatter panels side by side in a PNG written atomically to `path`.
pub fn scatter_png(path: &Path, panels: &[ScatterPanel]) -> Result<()> {
    let (w, h) = (560 * panels.len() as u32, 520u32);
    png_atomic(path, (w, h), |root| {
        root.fill(&WHITE)?;
        let areas = root.split_evenly((1, panels.len()));
        let colors = [BLUE, RED, GREEN, MAGENTA];
        for (area, panel) in areas.iter().zip(panels) {
            let pts = panel.series.iter().flat_map(|s| s.1.iter());
            let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
            for &(x, y) in pts {
                x0 = x0.min(x);
                x1 = x1.max(x);
                y0 = y0.min(y);
                y1 = y1.max(y);
            }
            for &v in &panel.hlines {
                y0 = y0.min(v);
                y1 = y1.max(v);
            }
            if panel.identity {
                (x0, x1) = (x0.min(y0), x1.max(y1));
                (y0, y1) = (x0, x1);
            }
            let (px, py) = (0.05 * (x1 - x0).max(1e-9), 0.05 * (y1 - y0).max(1e-9));
            let mut chart = ChartBuilder::on(area)
                .caption(&panel.title, ("sans-serif", 16))
                .margin(10)
                .x_label_area_size(40)
                .y_label_area_size(60)
                .build_cartesian_2d((x0 - px)..(x1 + px), (y0 - py)..(y1 + py))?;
            chart
                .configure_mesh()
                .x_desc(&panel.x_label)
                .y_desc(&panel.y_label)
                .label_style(("sans-serif", 13))
                .draw()?;
            if panel.identity {
                chart.draw_series(LineSeries::new(
                    [(x0 - px, x0 - px), (x1 + px, x1 + px)],
                    BLACK.stroke_width(1),
                ))?;
            }
            for &v in &panel.hlines {
                chart.draw_series(LineSeries::new(
                    [(x0 - px, v), (x1 + px, v)],
                    BLACK.mix(0.6).stroke_width(1),
                ))?;
            }
            for (i, (label, points)) in panel.series.iter().enumerate() {
                let color = colors[i % colors.len()];
                chart
                    .draw_series(points.iter().map(|&p| Circle::new(p, 4, color.filled())))?
                    .label(label.clone())
                    .legend(move |(x, y)| Circle::new((x + 10, y), 4, color.filled()));
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .label_font(("sans-serif", 13))
                .draw()?;
        }
        Ok(())
    })
}
