//! Colours: the series palette and a viridis-like perceptual colour map.

use super::raster::Rgb;

/// Series colours in the order they are handed out (red first, then a
/// colour-blind-friendlier set after Tableau 10).
pub const PALETTE: [Rgb; 10] = [
    [214, 39, 40],   // red
    [31, 119, 180],  // blue
    [44, 160, 44],   // green
    [255, 127, 14],  // orange
    [148, 103, 189], // purple
    [140, 86, 75],   // brown
    [227, 119, 194], // pink
    [23, 190, 207],  // cyan
    [188, 189, 34],  // olive
    [127, 127, 127], // grey
];

/// Particles whose value is NaN or infinite.
pub const NAN_COLOUR: Rgb = [255, 0, 255];

/// Particles flagged grey (walls, boundary particles).
pub const GREY_COLOUR: Rgb = [128, 128, 128];

/// Viridis sampled at t = 0, 0.1, ..., 1.
const VIRIDIS: [Rgb; 11] = [
    [68, 1, 84],
    [72, 36, 117],
    [65, 68, 135],
    [53, 95, 141],
    [42, 120, 142],
    [33, 145, 140],
    [34, 168, 132],
    [68, 191, 112],
    [122, 209, 81],
    [189, 223, 38],
    [253, 231, 37],
];

/// The colour map at `t` in `[0, 1]` (clamped), dark purple to yellow.
/// NaN gives [`NAN_COLOUR`].
pub fn colormap(t: f64) -> Rgb {
    if t.is_nan() {
        return NAN_COLOUR;
    }
    let t = t.clamp(0.0, 1.0) * (VIRIDIS.len() - 1) as f64;
    let i = (t.floor() as usize).min(VIRIDIS.len() - 2);
    let f = t - i as f64;
    let (a, b) = (VIRIDIS[i], VIRIDIS[i + 1]);
    let mix = |k: usize| (a[k] as f64 + (b[k] as f64 - a[k] as f64) * f).round() as u8;
    [mix(0), mix(1), mix(2)]
}
