//! Line and marker plots ([`Figure`]).

use std::io;
use std::path::Path;

use super::axes::{self, Axis, GRID, GRID_MINOR, INK, TICK_GAP, TICK_LEN, WHITE};
use super::colormap::PALETTE;
use super::raster::{Canvas, Image, PixelRect, Rect, Rgb};
use super::text::{self, Align};

/// Brush radius of data lines in px (lines come out 2-3 px thick).
const LINE_RADIUS: f64 = 1.25;
/// Radius of open-circle markers in px.
const MARKER_RADIUS: f64 = 4.5;
/// Half-side of open-square markers in px.
const MARKER_HALF: f64 = 4.0;
const MARKER_STROKE: f64 = 2.0;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Style {
    Line,
    Circles,
    Squares,
}

#[derive(Clone, Debug)]
struct Series {
    label: String,
    points: Vec<(f64, f64)>,
    style: Style,
    colour: Rgb,
}

/// An x-y plot of lines and markers, written as PNG.
///
/// ```no_run
/// # use isph_r::plot::Figure;
/// Figure::new("Gauge 1", "t (s)", "eta (m)")
///     .line("ISPH", &[(0.0, 0.0), (1.0, 0.02)])
///     .markers("experiment", &[(0.5, 0.01)])
///     .save_png(std::path::Path::new("gauge1.png"), 1000, 600)
///     .unwrap();
/// ```
///
/// Series take palette colours in the order they are added (the first is
/// red). Non-finite points are skipped (a line breaks there). Ranges not
/// fixed with [`x_range`](Self::x_range) / [`y_range`](Self::y_range) fit
/// the data with 5% padding; when only one is fixed, the other fits the
/// points inside it. A legend lists the series with non-empty labels, in the
/// plot corner with the least data under it.
#[derive(Clone, Debug)]
pub struct Figure {
    title: String,
    x_label: String,
    y_label: String,
    series: Vec<Series>,
    log: bool,
    x_range: Option<(f64, f64)>,
    y_range: Option<(f64, f64)>,
}

struct Layout {
    plot: Rect,
    x: Axis,
    y: Axis,
    /// Scale of tick and legend text.
    ts: i64,
    title_scale: i64,
    xl_scale: i64,
    yl_scale: i64,
}

impl Figure {
    /// An empty figure. Put the units in the axis labels, e.g. `"t (s)"`.
    pub fn new(title: &str, x_label: &str, y_label: &str) -> Self {
        Self {
            title: title.to_string(),
            x_label: x_label.to_string(),
            y_label: y_label.to_string(),
            series: Vec::new(),
            log: false,
            x_range: None,
            y_range: None,
        }
    }

    fn push(mut self, label: &str, points: &[(f64, f64)], style: Style) -> Self {
        let colour = PALETTE[self.series.len() % PALETTE.len()];
        self.series.push(Series {
            label: label.to_string(),
            points: points.to_vec(),
            style,
            colour,
        });
        self
    }

    /// Adds a polyline in the next palette colour.
    pub fn line(self, label: &str, points: &[(f64, f64)]) -> Self {
        self.push(label, points, Style::Line)
    }

    /// Adds unconnected markers in the next palette colour: open circles for
    /// the first marker series, open squares for the second, and so on
    /// alternating.
    pub fn markers(self, label: &str, points: &[(f64, f64)]) -> Self {
        let n = self
            .series
            .iter()
            .filter(|s| s.style != Style::Line)
            .count();
        let style = if n % 2 == 0 {
            Style::Circles
        } else {
            Style::Squares
        };
        self.push(label, points, style)
    }

    /// Both axes log10: ticks at decades labelled like `1e-3`; points with a
    /// non-positive coordinate are dropped.
    pub fn log_log(mut self) -> Self {
        self.log = true;
        self
    }

    /// Fixes the x range (data units; ignored if not finite, or not positive
    /// on a log axis).
    pub fn x_range(mut self, lo: f64, hi: f64) -> Self {
        self.x_range = Some((lo, hi));
        self
    }

    /// Fixes the y range, as [`x_range`](Self::x_range).
    pub fn y_range(mut self, lo: f64, hi: f64) -> Self {
        self.y_range = Some((lo, hi));
        self
    }

    /// Renders and writes a `width` x `height` PNG.
    pub fn save_png(&self, path: &Path, width: u32, height: u32) -> io::Result<()> {
        self.render(width, height).save_png(path)
    }

    /// The pixels of the plot area (inside the frame) in a `width` x `height`
    /// rendering.
    pub fn plot_area(&self, width: u32, height: u32) -> PixelRect {
        self.layout(width, height).plot.to_pixel_rect()
    }

    /// Where data point `(x, y)` lands in a `width` x `height` rendering
    /// (column, row; may be outside the plot area), or `None` if it is not
    /// drawable (non-finite, or non-positive on a log axis).
    pub fn data_to_pixel(&self, width: u32, height: u32, x: f64, y: f64) -> Option<(f64, f64)> {
        let l = self.layout(width, height);
        Some((
            l.x.to_x(l.plot, self.to_axis(x)?),
            l.y.to_y(l.plot, self.to_axis(y)?),
        ))
    }

    /// Renders the figure into a `width` x `height` image (each at least 1).
    pub fn render(&self, width: u32, height: u32) -> Image {
        let (width, height) = (width.max(1), height.max(1));
        let l = self.layout(width, height);
        let (w, h) = (i64::from(width), i64::from(height));
        let mut canvas = Canvas::new(width, height, WHITE);
        axes::draw_grid(&mut canvas, l.plot, &l.x, &l.y);

        canvas.set_clip(l.plot);
        for s in &self.series {
            self.draw_series(&mut canvas, &l, s);
        }
        canvas.reset_clip();
        axes::draw_frame(&mut canvas, l.plot, &l.x, &l.y, l.ts);
        self.draw_legend(&mut canvas, l.plot, l.ts);

        if !self.x_label.is_empty() {
            let y = l.plot.y1 + TICK_LEN + TICK_GAP + text::text_height(l.ts) + 12;
            let cx = (l.plot.x0 + l.plot.x1) / 2;
            axes::draw_centred_in(&mut canvas, cx, y, &self.x_label, l.xl_scale, w);
        }
        if !self.y_label.is_empty() {
            let cx = 12 + text::text_height(l.yl_scale) / 2;
            let cy = ((l.plot.y0 + l.plot.y1) / 2)
                .max(text::text_width(&self.y_label, l.yl_scale) / 2)
                .min(h - text::text_width(&self.y_label, l.yl_scale) / 2);
            text::draw_up_centred(&mut canvas, cx, cy, &self.y_label, l.yl_scale, INK);
        }
        if !self.title.is_empty() {
            let cx = (l.plot.x0 + l.plot.x1) / 2;
            axes::draw_centred_in(&mut canvas, cx, 14, &self.title, l.title_scale, w);
        }
        canvas.img
    }

    fn to_axis(&self, v: f64) -> Option<f64> {
        if !v.is_finite() {
            None
        } else if self.log {
            (v > 0.0).then(|| v.log10())
        } else {
            Some(v)
        }
    }

    /// A range around the single value `v`.
    fn around(&self, v: f64) -> (f64, f64) {
        let d = if self.log {
            0.5
        } else if v == 0.0 {
            1.0
        } else {
            v.abs() * 0.1
        };
        (v - d, v + d)
    }

    fn fixed(&self, r: Option<(f64, f64)>) -> Option<(f64, f64)> {
        let (a, b) = r?;
        let (a, b) = (self.to_axis(a)?, self.to_axis(b)?);
        let (lo, hi) = (a.min(b), a.max(b));
        Some(if hi > lo { (lo, hi) } else { self.around(lo) })
    }

    fn auto(&self, values: &[f64]) -> (f64, f64) {
        let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if values.is_empty() {
            (0.0, 1.0)
        } else if hi > lo && (hi - lo).is_finite() {
            let d = (hi - lo) * 0.05;
            (lo - d, hi + d)
        } else if hi > lo {
            (lo, hi)
        } else {
            self.around(lo)
        }
    }

    /// The x and y ranges in axis space.
    fn ranges(&self) -> ((f64, f64), (f64, f64)) {
        let pts: Vec<(f64, f64)> = self
            .series
            .iter()
            .flat_map(|s| s.points.iter())
            .filter_map(|&(x, y)| Some((self.to_axis(x)?, self.to_axis(y)?)))
            .collect();
        let fx = self.fixed(self.x_range);
        let fy = self.fixed(self.y_range);
        let within = |v: f64, r: Option<(f64, f64)>| r.is_none_or(|(lo, hi)| v >= lo && v <= hi);
        let pick = |coord: fn(&(f64, f64)) -> f64,
                    other: fn(&(f64, f64)) -> f64,
                    r: Option<(f64, f64)>| {
            let inside: Vec<f64> = pts
                .iter()
                .filter(|p| within(other(p), r))
                .map(coord)
                .collect();
            if inside.is_empty() {
                pts.iter().map(coord).collect()
            } else {
                inside
            }
        };
        let xr = fx.unwrap_or_else(|| self.auto(&pick(|p| p.0, |p| p.1, fy)));
        let yr = fy.unwrap_or_else(|| self.auto(&pick(|p| p.1, |p| p.0, fx)));
        (xr, yr)
    }

    fn layout(&self, width: u32, height: u32) -> Layout {
        let (w, h) = (i64::from(width.max(1)), i64::from(height.max(1)));
        let ts = if w >= 560 && h >= 360 { 2 } else { 1 };
        let title_scale = text::fit_scale(&self.title, w - 16);
        let xl_scale = text::fit_scale(&self.x_label, w - 40).min(ts);
        let yl_scale = text::fit_scale(&self.y_label, h - 40).min(ts);
        let top = if self.title.is_empty() {
            16
        } else {
            14 + text::text_height(title_scale) + 14
        };
        let x_label_h = if self.x_label.is_empty() {
            0
        } else {
            12 + text::text_height(xl_scale)
        };
        let bottom = TICK_LEN + TICK_GAP + text::text_height(ts) + x_label_h + 12;
        let ((x0, x1), (y0, y1)) = self.ranges();

        let ph = h - top - bottom;
        let yticks = axes::fit_ticks(y0, y1, self.log, ph, true, ts);
        let y = Axis {
            lo: y0,
            hi: y1,
            ticks: yticks,
        };
        let y_label_w = if self.y_label.is_empty() {
            0
        } else {
            text::text_height(yl_scale) + 12
        };
        let left = 12 + y_label_w + y.label_width(ts) + TICK_GAP + TICK_LEN;

        let mut right = 20;
        let mut x = Axis {
            lo: x0,
            hi: x1,
            ticks: Vec::new(),
        };
        for _ in 0..2 {
            let plot = Rect::new(
                left,
                top,
                (w - right).max(left + 2),
                (h - bottom).max(top + 2),
            );
            x.ticks = axes::fit_ticks(x0, x1, self.log, plot.width(), false, ts);
            let overhang = x
                .ticks
                .iter()
                .filter_map(|t| {
                    let l = t.label.as_deref()?;
                    Some(x.to_x(plot, t.pos).round() as i64 + text::text_width(l, ts) / 2)
                })
                .max()
                .unwrap_or(0)
                - (w - 4);
            if overhang <= 0 {
                break;
            }
            right += overhang;
        }
        let plot = Rect::new(
            left,
            top,
            (w - right).max(left + 2),
            (h - bottom).max(top + 2),
        );
        Layout {
            plot,
            x,
            y,
            ts,
            title_scale,
            xl_scale,
            yl_scale,
        }
    }

    fn draw_series(&self, canvas: &mut Canvas, l: &Layout, s: &Series) {
        let pix: Vec<Option<(f64, f64)>> = s
            .points
            .iter()
            .map(|&(x, y)| {
                Some((
                    l.x.to_x(l.plot, self.to_axis(x)?),
                    l.y.to_y(l.plot, self.to_axis(y)?),
                ))
            })
            .collect();
        match s.style {
            Style::Line => {
                // Each run of drawable points is one polyline. Vertices within
                // half a pixel of the last one drawn are merged (long, dense
                // histories), except a run's last point.
                let mut last: Option<(f64, f64)> = None;
                for (i, p) in pix.iter().enumerate() {
                    let Some(p) = *p else {
                        last = None;
                        continue;
                    };
                    let run_ends = pix.get(i + 1).copied().flatten().is_none();
                    match last {
                        None => {
                            last = Some(p);
                            if run_ends {
                                // An isolated point would otherwise be invisible.
                                canvas.disc(p.0, p.1, 2.0 * LINE_RADIUS, s.colour);
                            }
                        }
                        Some(a) => {
                            let (dx, dy) = (p.0 - a.0, p.1 - a.1);
                            if dx * dx + dy * dy >= 0.25 || run_ends {
                                canvas.segment(a, p, LINE_RADIUS, s.colour);
                                last = Some(p);
                            }
                        }
                    }
                }
            }
            Style::Circles | Style::Squares => {
                for p in pix.into_iter().flatten() {
                    draw_marker(canvas, s.style, p, s.colour);
                }
            }
        }
    }

    fn draw_legend(&self, canvas: &mut Canvas, plot: Rect, ts: i64) {
        let entries: Vec<&Series> = self.series.iter().filter(|s| !s.label.is_empty()).collect();
        if entries.is_empty() {
            return;
        }
        let (pad, sample, inset) = (8, 36, 10);
        let th = text::text_height(ts).max(12);
        let row = th + 6;
        let tw = entries
            .iter()
            .map(|s| text::text_width(&s.label, ts))
            .max()
            .unwrap_or(0);
        let bw = pad + sample + 8 + tw + pad;
        let bh = 2 * pad + entries.len() as i64 * row - (row - th);
        let corners = [
            (plot.x1 - inset - bw, plot.y0 + inset),
            (plot.x0 + inset, plot.y0 + inset),
            (plot.x1 - inset - bw, plot.y1 - inset - bh),
            (plot.x0 + inset, plot.y1 - inset - bh),
        ];
        // Pick the corner hiding the fewest data pixels (first on ties).
        let covered = |(bx, by): (i64, i64)| {
            let mut n = 0usize;
            for y in by..by + bh {
                for x in bx..bx + bw {
                    if let Some(c) = canvas.img.get(x, y)
                        && c != WHITE
                        && c != GRID
                        && c != GRID_MINOR
                    {
                        n += 1;
                    }
                }
            }
            n
        };
        let (bx, by) = corners
            .into_iter()
            .min_by_key(|&c| covered(c))
            .unwrap_or(corners[0]);
        let frame = Rect::new(bx, by, bx + bw, by + bh);
        canvas.reset_clip();
        canvas.fill_rect(frame, WHITE);
        canvas.outline(frame, [170, 170, 170]);
        for (k, s) in entries.iter().enumerate() {
            let cy = by + pad + k as i64 * row + th / 2;
            let (x0, x1) = ((bx + pad) as f64, (bx + pad + sample) as f64);
            match s.style {
                Style::Line => {
                    canvas.segment((x0, cy as f64), (x1, cy as f64), LINE_RADIUS, s.colour)
                }
                _ => draw_marker(canvas, s.style, ((x0 + x1) / 2.0, cy as f64), s.colour),
            }
            let at = (bx + pad + sample + 8, cy);
            text::draw_aligned(canvas, at, &s.label, (ts, INK), Align::Start, Align::Centre);
        }
    }
}

fn draw_marker(canvas: &mut Canvas, style: Style, (x, y): (f64, f64), c: Rgb) {
    match style {
        Style::Squares => canvas.square(x, y, MARKER_HALF, MARKER_STROKE, c),
        _ => canvas.ring(x, y, MARKER_RADIUS, MARKER_STROKE, c),
    }
}
