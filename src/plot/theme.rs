//! Colours and sizes shared by the charts.

use plotters::prelude::{DrawingBackend, ViridisRGB};
use plotters::style::{Color, HSLColor, IntoFont, RGBAColor, RGBColor, ShapeStyle, TextStyle};

use super::render::Area;

/// Categorical colours given, in sorted label order, to the map labels other than the fixed
/// ones (no light green and no grey among them). Colours beyond the palette are spread around
/// the hue circle by the golden angle.
const PALETTE: [[u8; 3]; 10] = [
    [242, 142, 43],  // orange
    [78, 121, 167],  // blue
    [225, 87, 89],   // red
    [176, 122, 161], // purple
    [237, 201, 72],  // yellow
    [118, 183, 178], // teal
    [255, 157, 167], // pink
    [156, 117, 95],  // brown
    [31, 61, 122],   // dark blue
    [89, 161, 79],   // dark green
];

/// Colour number `k` of the categorical sequence: the palette, then golden-angle hues.
pub(super) fn categorical(k: usize) -> [u8; 3] {
    if let Some(c) = PALETTE.get(k) {
        return *c;
    }
    let hue = ((k - PALETTE.len()) as f64 * 0.381_966_011_250_105 + 0.05).fract();
    let c = HSLColor(hue, 0.55, 0.55).to_rgba();
    [c.0, c.1, c.2]
}

/// The colour of `t` ∈ [0, 1] in the viridis colormap used by [`super::heatmap_plot`]:
/// `[68, 1, 84]` (dark violet) at 0 to `[254, 232, 37]` (yellow) at 1. Values outside are
/// clamped; NaN gives the colour of 0.
pub fn heatmap_colour(t: f64) -> [u8; 3] {
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let c: RGBColor = ViridisRGB::get_color(t);
    [c.0, c.1, c.2]
}

/// `colours[k]`, cycling.
pub(super) fn cycle(colours: &[[u8; 3]], k: usize) -> RGBColor {
    rgb(colours[k % colours.len()])
}

pub(super) fn rgb(c: [u8; 3]) -> RGBColor {
    RGBColor(c[0], c[1], c[2])
}

/// An unfilled stroke.
pub(super) fn line_style(colour: RGBAColor, width: u32) -> ShapeStyle {
    ShapeStyle {
        color: colour,
        filled: false,
        stroke_width: width,
    }
}

/// Sizes scaled with the image: every length in the code is given for a 650 px image.
pub(super) struct Theme {
    pub(super) s: f64,
}

impl Theme {
    pub(super) fn new(width: u32, height: u32) -> Self {
        Theme {
            s: (f64::from(width.min(height)) / 650.0).clamp(0.5, 4.0),
        }
    }
    /// The sizes for the image `root`.
    pub(super) fn of<DB: DrawingBackend>(root: &Area<DB>) -> Self {
        let (w, h) = root.dim_in_pixel();
        Theme::new(w, h)
    }
    /// `base` pixels of a 650 px image, at least 1.
    pub(super) fn px(&self, base: f64) -> u32 {
        (base * self.s).round().max(1.0) as u32
    }
    /// [`Theme::px`] as a signed pixel offset.
    pub(super) fn off(&self, base: f64) -> i32 {
        self.px(base) as i32
    }
    /// Margin around the chart; also the top of the legend.
    pub(super) fn margin(&self) -> u32 {
        self.px(12.0)
    }
    pub(super) fn font(&self, base: f64) -> TextStyle<'static> {
        ("sans-serif", base * self.s).into_font().into()
    }
    pub(super) fn title(&self) -> TextStyle<'static> {
        self.font(19.0)
    }
    /// The title font at `scale` × its size.
    pub(super) fn scaled_title(&self, scale: f64) -> TextStyle<'static> {
        self.font(19.0 * scale)
    }
    pub(super) fn axis(&self) -> TextStyle<'static> {
        self.font(15.0)
    }
    pub(super) fn ticks(&self) -> TextStyle<'static> {
        self.font(12.5)
    }
    pub(super) fn legend(&self) -> TextStyle<'static> {
        self.font(13.5)
    }
}
