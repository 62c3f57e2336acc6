//! Bitmap text from `font8x8`, scaled by an integer factor. Everything is
//! drawn through [`Canvas`], so text is clipped to the image.

use font8x8::UnicodeFonts;

use super::raster::{Canvas, Rgb};

/// Side of one glyph cell before scaling.
pub(crate) const GLYPH: i64 = 8;

/// The 8x8 bitmap of `c`: row bytes top to bottom, bit 0 the leftmost column.
/// Characters the font lacks come out as `?`.
pub(crate) fn glyph(c: char) -> [u8; 8] {
    let code = c as u32;
    if (0xA0..=0xFF).contains(&code) {
        // Index the Latin-1 table directly: the crate's lookup table lists
        // U+00B3 under U+00B2, so `LATIN_FONTS.get('³')` misses.
        return font8x8::legacy::LATIN_LEGACY[(code - 0xA0) as usize];
    }
    font8x8::BASIC_FONTS
        .get(c)
        .or_else(|| font8x8::GREEK_FONTS.get(c))
        .or_else(|| match c {
            // Common look-alikes the font lacks.
            '\u{2212}' | '\u{2013}' | '\u{2014}' => font8x8::BASIC_FONTS.get('-'),
            '\u{00D7}' => font8x8::BASIC_FONTS.get('x'),
            _ => None,
        })
        .or_else(|| font8x8::BASIC_FONTS.get('?'))
        .unwrap_or([0; 8])
}

/// Width in pixels of `s` at `scale`.
pub(crate) fn text_width(s: &str, scale: i64) -> i64 {
    s.chars().count() as i64 * GLYPH * scale
}

/// Height in pixels of one line at `scale`.
pub(crate) fn text_height(scale: i64) -> i64 {
    GLYPH * scale
}

/// Draws `s` with its top-left corner at `(x, y)`.
pub(crate) fn draw(canvas: &mut Canvas, x: i64, y: i64, s: &str, scale: i64, c: Rgb) {
    for (i, ch) in s.chars().enumerate() {
        let g = glyph(ch);
        let gx = x + i as i64 * GLYPH * scale;
        for (row, bits) in g.iter().enumerate() {
            for col in 0..8 {
                if bits >> col & 1 == 1 {
                    let px = gx + col * scale;
                    let py = y + row as i64 * scale;
                    for dy in 0..scale {
                        for dx in 0..scale {
                            canvas.put(px + dx, py + dy, c);
                        }
                    }
                }
            }
        }
    }
}

/// Horizontal anchor of a text line.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Align {
    Start,
    Centre,
    End,
}

fn anchor(pos: i64, extent: i64, a: Align) -> i64 {
    match a {
        Align::Start => pos,
        Align::Centre => pos - extent / 2,
        Align::End => pos - extent,
    }
}

/// Draws `s` anchored horizontally at `x` by `h` and vertically at `y` by `v`.
pub(crate) fn draw_aligned(
    canvas: &mut Canvas,
    (x, y): (i64, i64),
    s: &str,
    (scale, c): (i64, Rgb),
    h: Align,
    v: Align,
) {
    let x0 = anchor(x, text_width(s, scale), h);
    let y0 = anchor(y, text_height(scale), v);
    draw(canvas, x0, y0, s, scale, c);
}

/// Draws `s` rotated a quarter turn anticlockwise (reading upwards), with
/// its centre at `(cx, cy)`.
pub(crate) fn draw_up_centred(canvas: &mut Canvas, cx: i64, cy: i64, s: &str, scale: i64, c: Rgb) {
    let len = text_width(s, scale);
    let x_left = cx - text_height(scale) / 2;
    let y_bottom = cy + len / 2;
    for (i, ch) in s.chars().enumerate() {
        let g = glyph(ch);
        for (row, bits) in g.iter().enumerate() {
            for col in 0..8 {
                if bits >> col & 1 == 1 {
                    let along = i as i64 * GLYPH + col;
                    let px = x_left + row as i64 * scale;
                    let py = y_bottom - (along + 1) * scale;
                    for dy in 0..scale {
                        for dx in 0..scale {
                            canvas.put(px + dx, py + dy, c);
                        }
                    }
                }
            }
        }
    }
}

/// Scale 2 if `s` fits in `room` pixels at that size, else 1.
pub(crate) fn fit_scale(s: &str, room: i64) -> i64 {
    if text_width(s, 2) <= room { 2 } else { 1 }
}
