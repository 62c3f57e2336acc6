//! Particle snapshots coloured by a value ([`Snapshot`]).

use std::io;
use std::path::Path;

use super::axes::{self, Axis, FRAME, INK, TICK_GAP, TICK_LEN, WHITE};
use super::colormap::{GREY_COLOUR, NAN_COLOUR, colormap};
use super::raster::{Canvas, Image, PixelRect, Rect};
use super::text::{self, Align};

/// Width of the colour bar in px.
const BAR_W: i64 = 18;
/// The colour bar is at least this tall, however flat the domain.
const MIN_BAR: i64 = 160;
/// Gap between the plot frame and the colour bar.
const BAR_GAP: i64 = 20;

/// A particle snapshot: each particle a filled disc coloured by `value`
/// through a viridis-like map, with a colour bar, at equal aspect ratio
/// (metres per pixel the same in x and y) within `bounds`.
///
/// Particles are drawn in three passes: `grey` ones (mid grey, for walls),
/// then those with finite values, then those with NaN or infinite values
/// (magenta, [`NAN_COLOUR`], so they stand out). Values outside the colour
/// range take the end colours. The particle count is
/// `min(x.len(), y.len())`; a missing `value` counts as NaN, a missing
/// `grey` entry as `false`. Invalid `bounds` (non-finite or empty) fall back
/// to the particles' extent.
#[derive(Clone, Copy, Debug)]
pub struct Snapshot<'a> {
    pub title: &'a str,
    pub x: &'a [f64],
    pub y: &'a [f64],
    pub value: &'a [f64],
    /// Colour bar label, with units, e.g. `"p (Pa)"`.
    pub value_label: &'a str,
    /// `[xmin, xmax, ymin, ymax]` in metres.
    pub bounds: [f64; 4],
    /// Particle radius in metres; drawn at least 1 px.
    pub radius_m: f64,
    /// Fixed colour range; `None` fits the finite values of the non-grey
    /// particles.
    pub value_range: Option<(f64, f64)>,
    /// Particles to draw in grey instead of by value.
    pub grey: Option<&'a [bool]>,
}

struct Layout {
    width: i64,
    height: i64,
    plot: Rect,
    /// Pixels per metre, in both directions.
    scale: f64,
    xmin: f64,
    ymin: f64,
    x: Axis,
    y: Axis,
    bar: Rect,
    v: Axis,
    ts: i64,
    ls: i64,
    title_scale: i64,
    v_label_scale: i64,
    v_label_w: i64,
}

/// Finite extent of `v`, widened if empty or a single value.
fn extent(v: &[f64]) -> (f64, f64) {
    let (lo, hi) = v
        .iter()
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
    if lo > hi {
        (0.0, 1.0)
    } else if hi > lo && (hi - lo).is_finite() {
        (lo, hi)
    } else {
        (lo - 0.5, hi + 0.5)
    }
}

fn widen(lo: f64, hi: f64) -> (f64, f64) {
    if hi > lo && (hi - lo).is_finite() {
        (lo, hi)
    } else {
        let d = if lo == 0.0 { 1.0 } else { lo.abs() * 0.1 };
        (lo - d, lo + d)
    }
}

impl Snapshot<'_> {
    fn count(&self) -> usize {
        self.x.len().min(self.y.len())
    }

    fn is_grey(&self, i: usize) -> bool {
        self.grey.and_then(|g| g.get(i).copied()).unwrap_or(false)
    }

    fn value_at(&self, i: usize) -> f64 {
        self.value.get(i).copied().unwrap_or(f64::NAN)
    }

    /// `(xmin, xmax, ymin, ymax)`, sanitised.
    fn bounds(&self) -> (f64, f64, f64, f64) {
        let [a, b, c, d] = self.bounds;
        let ok = |lo: f64, hi: f64| {
            lo.is_finite() && hi.is_finite() && lo != hi && (hi - lo).abs().is_finite()
        };
        let n = self.count();
        let (x0, x1) = if ok(a, b) {
            (a.min(b), a.max(b))
        } else {
            extent(&self.x[..n])
        };
        let (y0, y1) = if ok(c, d) {
            (c.min(d), c.max(d))
        } else {
            extent(&self.y[..n])
        };
        (x0, x1, y0, y1)
    }

    /// The colour range actually used.
    pub fn colour_range(&self) -> (f64, f64) {
        if let Some((a, b)) = self.value_range
            && a.is_finite()
            && b.is_finite()
        {
            return widen(a.min(b), a.max(b));
        }
        let n = self.count();
        let finite = |grey_ok: bool| -> Vec<f64> {
            (0..n)
                .filter(|&i| grey_ok || !self.is_grey(i))
                .map(|i| self.value_at(i))
                .filter(|v| v.is_finite())
                .collect()
        };
        let mut vals = finite(false);
        if vals.is_empty() {
            vals = finite(true);
        }
        if vals.is_empty() {
            return (0.0, 1.0);
        }
        let lo = vals.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = vals.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        widen(lo, hi)
    }

    fn layout(&self, width: u32) -> Layout {
        let w = i64::from(width.max(1));
        let (xmin, xmax, ymin, ymax) = self.bounds();
        let (bx, by) = (xmax - xmin, ymax - ymin);
        let (vlo, vhi) = self.colour_range();
        let ts = if w >= 640 { 2 } else { 1 };
        let ls = if w >= 480 { 2 } else { 1 };
        let title_scale = text::fit_scale(self.title, w - 16);
        let top = if self.title.is_empty() {
            16
        } else {
            14 + text::text_height(title_scale) + 14
        };
        let bottom = TICK_LEN + TICK_GAP + text::text_height(ts) + 12 + text::text_height(ls) + 12;

        // Margins depend on tick labels, which depend on the plot size: grow
        // them until they settle.
        let (mut y_lw, mut v_lw) = (0, 0);
        let mut v_label_scale = ls;
        let mut result = None;
        for _ in 0..6 {
            let left = 12 + text::text_height(ls) + 12 + y_lw + TICK_GAP + TICK_LEN;
            let right = BAR_GAP
                + BAR_W
                + TICK_LEN
                + TICK_GAP
                + v_lw
                + 12
                + text::text_height(v_label_scale)
                + 12;
            let mut pw = (w - left - right).max(2);
            let mut scale = (pw - 1) as f64 / bx;
            let mut ph = (by * scale - 1e-6).ceil().max(1.0) as i64 + 1;
            if ph > 4 * w {
                ph = 4 * w;
                scale = (ph - 1) as f64 / by;
                pw = (bx * scale).round() as i64 + 1;
            }
            let band = ph.max(MIN_BAR);
            let plot_top = top + (band - ph) / 2;
            let plot = Rect::new(left, plot_top, left + pw, plot_top + ph);
            let bar = Rect::new(
                plot.x1 + BAR_GAP,
                top,
                plot.x1 + BAR_GAP + BAR_W,
                top + band,
            );
            v_label_scale = text::fit_scale(self.value_label, band).min(ls);

            let y_hi = ymin + (ph - 1) as f64 / scale;
            let x_hi = xmin + (pw - 1) as f64 / scale;
            let y = Axis {
                lo: ymin,
                hi: y_hi,
                ticks: axes::fit_ticks(ymin, y_hi, false, ph, true, ts),
            };
            let x = Axis {
                lo: xmin,
                hi: x_hi,
                ticks: axes::fit_ticks(xmin, x_hi, false, pw, false, ts),
            };
            let v = Axis {
                lo: vlo,
                hi: vhi,
                ticks: axes::fit_ticks(vlo, vhi, false, band, true, ts),
            };
            let (ny, nv) = (y.label_width(ts), v.label_width(ts));
            let settled = ny <= y_lw && nv <= v_lw;
            y_lw = y_lw.max(ny);
            v_lw = v_lw.max(nv);
            result = Some(Layout {
                width: w,
                height: top + band + bottom,
                plot,
                scale,
                xmin,
                ymin,
                x,
                y,
                bar,
                v,
                ts,
                ls,
                title_scale,
                v_label_scale,
                v_label_w: v_lw,
            });
            if settled {
                break;
            }
        }
        result.expect("layout loop runs at least once")
    }

    /// Height in px of a rendering `width` px wide.
    pub fn height(&self, width: u32) -> u32 {
        self.layout(width).height.clamp(1, i64::from(u32::MAX)) as u32
    }

    /// The pixels inside the plot frame of a rendering `width` px wide.
    pub fn plot_area(&self, width: u32) -> PixelRect {
        self.layout(width).plot.to_pixel_rect()
    }

    /// Where the point `(x, y)` in metres lands (column, row) in a rendering
    /// `width` px wide.
    pub fn to_pixel(&self, width: u32, x: f64, y: f64) -> (f64, f64) {
        let l = self.layout(width);
        l.to_pixel(x, y)
    }

    /// Renders and writes a PNG `width` px wide (height from the aspect).
    pub fn save_png(&self, path: &Path, width: u32) -> io::Result<()> {
        self.render(width).save_png(path)
    }

    /// Renders into an image `width` px wide; see [`height`](Self::height).
    pub fn render(&self, width: u32) -> Image {
        let l = self.layout(width);
        let height = l.height.clamp(1, i64::from(u32::MAX)) as u32;
        let mut canvas = Canvas::new(l.width as u32, height, WHITE);
        axes::draw_grid(&mut canvas, l.plot, &l.x, &l.y);

        canvas.set_clip(l.plot);
        let r = if self.radius_m.is_finite() && self.radius_m > 0.0 {
            (self.radius_m * l.scale).max(1.0)
        } else {
            1.0
        };
        let (vlo, vhi) = (l.v.lo, l.v.hi);
        for pass in 0..3 {
            for i in 0..self.count() {
                let v = self.value_at(i);
                let (class, colour) = if self.is_grey(i) {
                    (0, GREY_COLOUR)
                } else if v.is_finite() {
                    (1, colormap((v - vlo) / (vhi - vlo)))
                } else {
                    (2, NAN_COLOUR)
                };
                if class == pass {
                    let (px, py) = l.to_pixel(self.x[i], self.y[i]);
                    canvas.disc(px, py, r, colour);
                }
            }
        }
        canvas.reset_clip();
        axes::draw_frame(&mut canvas, l.plot, &l.x, &l.y, l.ts);
        self.draw_colour_bar(&mut canvas, &l);

        let x_label_y = l.plot.y1 + TICK_LEN + TICK_GAP + text::text_height(l.ts) + 12;
        let cx = (l.plot.x0 + l.plot.x1) / 2;
        axes::draw_centred_in(&mut canvas, cx, x_label_y, "x (m)", l.ls, l.width);
        let cy = (l.plot.y0 + l.plot.y1) / 2;
        text::draw_up_centred(
            &mut canvas,
            12 + text::text_height(l.ls) / 2,
            cy,
            "y (m)",
            l.ls,
            INK,
        );
        if !self.title.is_empty() {
            let cx = (l.plot.x0 + l.bar.x1) / 2;
            axes::draw_centred_in(&mut canvas, cx, 14, self.title, l.title_scale, l.width);
        }
        canvas.img
    }

    fn draw_colour_bar(&self, canvas: &mut Canvas, l: &Layout) {
        let bar = l.bar;
        let n = (bar.height() - 1).max(1) as f64;
        for row in bar.y0..bar.y1 {
            let t = (bar.y1 - 1 - row) as f64 / n;
            canvas.fill_rect(Rect::new(bar.x0, row, bar.x1, row + 1), colormap(t));
        }
        canvas.outline(
            Rect::new(bar.x0 - 1, bar.y0 - 1, bar.x1 + 1, bar.y1 + 1),
            FRAME,
        );
        for t in &l.v.ticks {
            let py = l.v.to_y(bar, t.pos).round() as i64;
            canvas.fill_rect(
                Rect::new(bar.x1 + 1, py, bar.x1 + 1 + TICK_LEN, py + 1),
                FRAME,
            );
            if let Some(s) = &t.label {
                let at = (bar.x1 + 1 + TICK_LEN + TICK_GAP, py);
                text::draw_aligned(canvas, at, s, (l.ts, INK), Align::Start, Align::Centre);
            }
        }
        if !self.value_label.is_empty() {
            let cx = bar.x1
                + TICK_LEN
                + TICK_GAP
                + l.v_label_w
                + 12
                + text::text_height(l.v_label_scale) / 2;
            let cy = (bar.y0 + bar.y1) / 2;
            text::draw_up_centred(canvas, cx, cy, self.value_label, l.v_label_scale, INK);
        }
    }
}

impl Layout {
    fn to_pixel(&self, x: f64, y: f64) -> (f64, f64) {
        (
            self.plot.x0 as f64 + (x - self.xmin) * self.scale,
            (self.plot.y1 - 1) as f64 - (y - self.ymin) * self.scale,
        )
    }
}
