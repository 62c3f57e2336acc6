//! The pixel buffer ([`Image`]), PNG output, and the drawing primitives the
//! plots are made of.

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::Path;

/// An 8-bit RGB colour.
pub type Rgb = [u8; 3];

/// An RGB raster, row-major from the top-left corner, 3 bytes per pixel.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    /// `width * height * 3` bytes: R, G, B of each pixel, rows top to bottom.
    pub rgb: Vec<u8>,
}

impl Image {
    /// An image filled with `background`.
    pub fn new(width: u32, height: u32, background: Rgb) -> Self {
        let n = width as usize * height as usize;
        let mut rgb = Vec::with_capacity(n * 3);
        for _ in 0..n {
            rgb.extend_from_slice(&background);
        }
        Self { width, height, rgb }
    }

    /// The colour at column `x`, row `y` (row 0 at the top).
    ///
    /// # Panics
    /// If `(x, y)` is outside the image.
    pub fn pixel(&self, x: u32, y: u32) -> Rgb {
        assert!(
            x < self.width && y < self.height,
            "pixel ({x}, {y}) outside a {}x{} image",
            self.width,
            self.height
        );
        let i = (y as usize * self.width as usize + x as usize) * 3;
        [self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]]
    }

    /// The colour at `(x, y)`, or `None` outside the image.
    pub fn get(&self, x: i64, y: i64) -> Option<Rgb> {
        if x < 0 || y < 0 || x >= i64::from(self.width) || y >= i64::from(self.height) {
            return None;
        }
        Some(self.pixel(x as u32, y as u32))
    }

    /// Sets one pixel; coordinates outside the image are ignored.
    pub fn set(&mut self, x: i64, y: i64, colour: Rgb) {
        if x < 0 || y < 0 || x >= i64::from(self.width) || y >= i64::from(self.height) {
            return;
        }
        let i = (y as usize * self.width as usize + x as usize) * 3;
        self.rgb[i..i + 3].copy_from_slice(&colour);
    }

    /// Writes the image as an 8-bit RGB PNG to `w`.
    pub fn write_png<W: Write>(&self, w: W) -> io::Result<()> {
        let mut encoder = png::Encoder::new(w, self.width, self.height);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header().map_err(png_err)?;
        writer.write_image_data(&self.rgb).map_err(png_err)?;
        writer.finish().map_err(png_err)
    }

    /// The image encoded as an 8-bit RGB PNG.
    pub fn encode_png(&self) -> io::Result<Vec<u8>> {
        let mut out = Vec::new();
        self.write_png(&mut out)?;
        Ok(out)
    }

    /// Writes the image as an 8-bit RGB PNG file at `path`.
    pub fn save_png(&self, path: &Path) -> io::Result<()> {
        let mut w = BufWriter::new(File::create(path)?);
        self.write_png(&mut w)?;
        w.flush()
    }
}

fn png_err(e: png::EncodingError) -> io::Error {
    match e {
        png::EncodingError::IoError(e) => e,
        other => io::Error::other(other),
    }
}

/// A rectangle of pixels: columns `left..right`, rows `top..bottom`
/// (right and bottom exclusive).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PixelRect {
    pub left: u32,
    pub top: u32,
    pub right: u32,
    pub bottom: u32,
}

impl PixelRect {
    /// Number of columns.
    pub fn width(&self) -> u32 {
        self.right.saturating_sub(self.left)
    }

    /// Number of rows.
    pub fn height(&self) -> u32 {
        self.bottom.saturating_sub(self.top)
    }

    /// Whether pixel `(x, y)` lies inside.
    pub fn contains(&self, x: u32, y: u32) -> bool {
        x >= self.left && x < self.right && y >= self.top && y < self.bottom
    }
}

/// Internal rectangle in signed pixel coordinates, right/bottom exclusive.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Rect {
    pub x0: i64,
    pub y0: i64,
    pub x1: i64,
    pub y1: i64,
}

impl Rect {
    pub fn new(x0: i64, y0: i64, x1: i64, y1: i64) -> Self {
        Self {
            x0,
            y0,
            x1: x1.max(x0),
            y1: y1.max(y0),
        }
    }

    pub fn width(&self) -> i64 {
        self.x1 - self.x0
    }

    pub fn height(&self) -> i64 {
        self.y1 - self.y0
    }

    pub fn intersect(&self, o: &Rect) -> Rect {
        Rect::new(
            self.x0.max(o.x0),
            self.y0.max(o.y0),
            self.x1.min(o.x1),
            self.y1.min(o.y1),
        )
    }

    pub fn to_pixel_rect(self) -> PixelRect {
        let c = |v: i64| v.clamp(0, i64::from(u32::MAX)) as u32;
        PixelRect {
            left: c(self.x0),
            top: c(self.y0),
            right: c(self.x1),
            bottom: c(self.y1),
        }
    }
}

/// An [`Image`] with a clip rectangle that every drawing call respects.
/// Pixel centres sit at integer coordinates.
pub(crate) struct Canvas {
    pub img: Image,
    clip: Rect,
}

impl Canvas {
    pub fn new(width: u32, height: u32, background: Rgb) -> Self {
        let img = Image::new(width, height, background);
        let clip = Rect::new(0, 0, i64::from(width), i64::from(height));
        Self { img, clip }
    }

    fn full(&self) -> Rect {
        Rect::new(0, 0, i64::from(self.img.width), i64::from(self.img.height))
    }

    /// Restricts drawing to `r` (intersected with the image).
    pub fn set_clip(&mut self, r: Rect) {
        self.clip = r.intersect(&self.full());
    }

    /// Drawing allowed anywhere in the image again.
    pub fn reset_clip(&mut self) {
        self.clip = self.full();
    }

    #[inline]
    pub fn put(&mut self, x: i64, y: i64, c: Rgb) {
        if x >= self.clip.x0 && x < self.clip.x1 && y >= self.clip.y0 && y < self.clip.y1 {
            self.img.set(x, y, c);
        }
    }

    /// Fills columns `x0..x1`, rows `y0..y1`.
    pub fn fill_rect(&mut self, r: Rect, c: Rgb) {
        let r = r.intersect(&self.clip);
        for y in r.y0..r.y1 {
            for x in r.x0..r.x1 {
                self.img.set(x, y, c);
            }
        }
    }

    /// A 1 px outline just inside `r`.
    pub fn outline(&mut self, r: Rect, c: Rgb) {
        if r.width() <= 0 || r.height() <= 0 {
            return;
        }
        self.fill_rect(Rect::new(r.x0, r.y0, r.x1, r.y0 + 1), c);
        self.fill_rect(Rect::new(r.x0, r.y1 - 1, r.x1, r.y1), c);
        self.fill_rect(Rect::new(r.x0, r.y0, r.x0 + 1, r.y1), c);
        self.fill_rect(Rect::new(r.x1 - 1, r.y0, r.x1, r.y1), c);
    }

    /// Integer bounding box of a disc, clipped; `None` when nothing is visible.
    fn disc_box(&self, cx: f64, cy: f64, r: f64) -> Option<Rect> {
        if !(cx.is_finite() && cy.is_finite() && r.is_finite()) {
            return None;
        }
        let b = Rect::new(
            (cx - r).floor() as i64,
            (cy - r).floor() as i64,
            (cx + r).ceil() as i64 + 1,
            (cy + r).ceil() as i64 + 1,
        )
        .intersect(&self.clip);
        (b.width() > 0 && b.height() > 0).then_some(b)
    }

    /// Fills every pixel whose centre is within `r` of `(cx, cy)`.
    pub fn disc(&mut self, cx: f64, cy: f64, r: f64, c: Rgb) {
        let Some(b) = self.disc_box(cx, cy, r) else {
            return;
        };
        let r2 = r * r;
        for y in b.y0..b.y1 {
            let dy = y as f64 - cy;
            for x in b.x0..b.x1 {
                let dx = x as f64 - cx;
                if dx * dx + dy * dy <= r2 {
                    self.img.set(x, y, c);
                }
            }
        }
    }

    /// An open circle of radius `r` with a ring `thickness` px wide.
    pub fn ring(&mut self, cx: f64, cy: f64, r: f64, thickness: f64, c: Rgb) {
        let outer = r + thickness / 2.0;
        let inner = (r - thickness / 2.0).max(0.0);
        let Some(b) = self.disc_box(cx, cy, outer) else {
            return;
        };
        let (o2, i2) = (outer * outer, inner * inner);
        for y in b.y0..b.y1 {
            let dy = y as f64 - cy;
            for x in b.x0..b.x1 {
                let dx = x as f64 - cx;
                let d2 = dx * dx + dy * dy;
                if d2 <= o2 && d2 >= i2 {
                    self.img.set(x, y, c);
                }
            }
        }
    }

    /// An open square of half-side `h` whose border is `thickness` px wide.
    pub fn square(&mut self, cx: f64, cy: f64, h: f64, thickness: f64, c: Rgb) {
        if !(cx.is_finite() && cy.is_finite()) {
            return;
        }
        let x0 = (cx - h).round() as i64;
        let y0 = (cy - h).round() as i64;
        let x1 = (cx + h).round() as i64 + 1;
        let y1 = (cy + h).round() as i64 + 1;
        let t = thickness.round().max(1.0) as i64;
        self.fill_rect(Rect::new(x0, y0, x1, y0 + t), c);
        self.fill_rect(Rect::new(x0, y1 - t, x1, y1), c);
        self.fill_rect(Rect::new(x0, y0, x0 + t, y1), c);
        self.fill_rect(Rect::new(x1 - t, y0, x1, y1), c);
    }

    /// A segment drawn with a round brush of radius `r` px.
    pub fn segment(&mut self, a: (f64, f64), b: (f64, f64), r: f64, c: Rgb) {
        let m = r + 2.0;
        let clip = self.clip;
        let Some((a, b)) = clip_segment(
            a,
            b,
            clip.x0 as f64 - m,
            clip.y0 as f64 - m,
            clip.x1 as f64 + m,
            clip.y1 as f64 + m,
        ) else {
            return;
        };
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let len = (dx * dx + dy * dy).sqrt();
        let n = (len / 0.5).ceil().max(1.0) as usize;
        for k in 0..=n {
            let t = k as f64 / n as f64;
            self.disc(a.0 + t * dx, a.1 + t * dy, r, c);
        }
    }
}

/// Liang-Barsky clipping of segment `a`-`b` to the box; `None` if it misses.
fn clip_segment(
    a: (f64, f64),
    b: (f64, f64),
    xmin: f64,
    ymin: f64,
    xmax: f64,
    ymax: f64,
) -> Option<((f64, f64), (f64, f64))> {
    if ![a.0, a.1, b.0, b.1].iter().all(|v| v.is_finite()) {
        return None;
    }
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let mut t0 = 0.0_f64;
    let mut t1 = 1.0_f64;
    for (p, q) in [
        (-dx, a.0 - xmin),
        (dx, xmax - a.0),
        (-dy, a.1 - ymin),
        (dy, ymax - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let t = q / p;
            if p < 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
        }
    }
    (t0 <= t1).then_some((
        (a.0 + t0 * dx, a.1 + t0 * dy),
        (a.0 + t1 * dx, a.1 + t1 * dy),
    ))
}
