//! Shared pieces of a plot frame: axis mapping, grid, frame, ticks and labels.

use super::raster::{Canvas, Rect, Rgb};
use super::text::{self, Align};
use super::ticks::{self, Tick};

pub(crate) const WHITE: Rgb = [255, 255, 255];
/// Text.
pub(crate) const INK: Rgb = [25, 25, 25];
/// Plot frame and tick marks.
pub(crate) const FRAME: Rgb = [40, 40, 40];
pub(crate) const GRID: Rgb = [222, 222, 222];
pub(crate) const GRID_MINOR: Rgb = [240, 240, 240];
/// Length of a major tick mark in pixels (minor ticks are half).
pub(crate) const TICK_LEN: i64 = 6;
/// Gap between a tick mark and its label.
pub(crate) const TICK_GAP: i64 = 5;

/// One axis: its range in axis space (log10 of values on a log axis) and ticks.
#[derive(Clone, Debug)]
pub(crate) struct Axis {
    pub lo: f64,
    pub hi: f64,
    pub ticks: Vec<Tick>,
}

impl Axis {
    fn frac(&self, v: f64) -> f64 {
        (v - self.lo) / (self.hi - self.lo)
    }

    /// Pixel column of axis value `v` in `plot` (lo at the left edge).
    pub fn to_x(&self, plot: Rect, v: f64) -> f64 {
        plot.x0 as f64 + self.frac(v) * (plot.width() - 1) as f64
    }

    /// Pixel row of axis value `v` in `plot` (lo at the bottom edge).
    pub fn to_y(&self, plot: Rect, v: f64) -> f64 {
        (plot.y1 - 1) as f64 - self.frac(v) * (plot.height() - 1) as f64
    }

    /// Widest tick label at `scale`.
    pub fn label_width(&self, scale: i64) -> i64 {
        self.ticks
            .iter()
            .filter_map(|t| t.label.as_deref())
            .map(|l| text::text_width(l, scale))
            .max()
            .unwrap_or(0)
    }
}

/// Ticks for an axis `len` pixels long over `lo..hi`: as many as fit without
/// labels crowding, at most one per ~70 px (horizontal) or ~40 px (vertical).
pub(crate) fn fit_ticks(
    lo: f64,
    hi: f64,
    log: bool,
    len: i64,
    vertical: bool,
    ts: i64,
) -> Vec<Tick> {
    let len = len.max(2) as f64;
    let th = text::text_height(ts) as f64;
    let extent = |l: &str| {
        if vertical {
            th
        } else {
            text::text_width(l, ts) as f64
        }
    };
    let gap = if vertical { th } else { 10.0 * ts as f64 };
    let max_target = ((len / if vertical { 40.0 } else { 70.0 }) as usize).clamp(3, 10);
    if log {
        ticks::fit(
            |n| ticks::log(lo, hi, n),
            len,
            hi - lo,
            extent,
            gap,
            max_target,
        )
    } else {
        ticks::fit(
            |n| ticks::linear(lo, hi, n),
            len,
            hi - lo,
            extent,
            gap,
            max_target,
        )
    }
}

/// Light grid lines at the ticks, inside `plot`.
pub(crate) fn draw_grid(canvas: &mut Canvas, plot: Rect, x: &Axis, y: &Axis) {
    canvas.set_clip(plot);
    for minor_pass in [true, false] {
        let c = if minor_pass { GRID_MINOR } else { GRID };
        for t in x.ticks.iter().filter(|t| t.label.is_none() == minor_pass) {
            let px = x.to_x(plot, t.pos).round() as i64;
            canvas.fill_rect(Rect::new(px, plot.y0, px + 1, plot.y1), c);
        }
        for t in y.ticks.iter().filter(|t| t.label.is_none() == minor_pass) {
            let py = y.to_y(plot, t.pos).round() as i64;
            canvas.fill_rect(Rect::new(plot.x0, py, plot.x1, py + 1), c);
        }
    }
    canvas.reset_clip();
}

/// The frame around `plot`, outward tick marks, and tick labels below the
/// x axis and left of the y axis.
pub(crate) fn draw_frame(canvas: &mut Canvas, plot: Rect, x: &Axis, y: &Axis, ts: i64) {
    canvas.reset_clip();
    canvas.outline(plot, FRAME);
    for t in &x.ticks {
        let px = x.to_x(plot, t.pos).round() as i64;
        let len = if t.label.is_some() {
            TICK_LEN
        } else {
            TICK_LEN / 2
        };
        canvas.fill_rect(Rect::new(px, plot.y1, px + 1, plot.y1 + len), FRAME);
        if let Some(l) = &t.label {
            let at = (px, plot.y1 + TICK_LEN + TICK_GAP);
            text::draw_aligned(canvas, at, l, (ts, INK), Align::Centre, Align::Start);
        }
    }
    for t in &y.ticks {
        let py = y.to_y(plot, t.pos).round() as i64;
        let len = if t.label.is_some() {
            TICK_LEN
        } else {
            TICK_LEN / 2
        };
        canvas.fill_rect(Rect::new(plot.x0 - len, py, plot.x0, py + 1), FRAME);
        if let Some(l) = &t.label {
            let at = (plot.x0 - TICK_LEN - TICK_GAP, py);
            text::draw_aligned(canvas, at, l, (ts, INK), Align::End, Align::Centre);
        }
    }
}

/// `s` centred on column `cx` with its top at row `y`, moved sideways as
/// needed to stay inside an image `width` wide.
pub(crate) fn draw_centred_in(
    canvas: &mut Canvas,
    cx: i64,
    y: i64,
    s: &str,
    scale: i64,
    width: i64,
) {
    let tw = text::text_width(s, scale);
    let x0 = (cx - tw / 2).min(width - tw - 4).max(0);
    text::draw(canvas, x0, y, s, scale, INK);
}
