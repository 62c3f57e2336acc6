//! Small, dependency-free PNG plots for people to look at: sensor histories
//! against experimental data ([`Figure`]) and particle snapshots coloured by
//! a value such as pressure ([`Snapshot`]).
//!
//! Everything is rasterised here: white background, framed axes with 1-2-5
//! (or decade) ticks and labels, 2-3 px data lines, and text from the
//! `font8x8` bitmap font at 1x or 2x. Images are written with the `png`
//! crate. Drawing never panics on empty, constant or non-finite data, and
//! nothing is drawn outside the image.

mod axes;
mod colormap;
mod figure;
mod raster;
mod snapshot;
mod text;
mod ticks;

pub use colormap::{GREY_COLOUR, NAN_COLOUR, PALETTE, colormap};
pub use figure::Figure;
pub use raster::{Image, PixelRect, Rgb};
pub use snapshot::Snapshot;
pub use ticks::nice_ticks;
