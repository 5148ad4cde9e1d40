//! Plots of a frequency response and of a parameter-plane map, rendered in memory.
//!
//! The functions take plain data (no other gearopt types) and return the image bytes: PNG as
//! `Vec<u8>`, SVG as `String`. Writing them to files is the job of the io/cli layer.
//!
//! Text is drawn with DejaVu Sans, embedded through the `dejavu` crate and registered with
//! plotters' `ab_glyph` font backend on first use, so plots render on a machine without any
//! system font (licence: `LICENSES/DejaVu-fonts.txt`).
//!
//! * [`sweep_plot`]: λ amplitude against Ω along a continuation branch (which may fold back),
//!   stable parts solid and unstable parts dashed, λmax/λmin, folds, impact regions, operating
//!   band and the backlash ±b.
//! * [`map_plot`]: the state label (`1/0`, `1/1`, `2/0-1`, `0/-`, …) of every point of a
//!   parameter grid in categorical colours ([`map_colours`]); equal neighbouring cells are merged
//!   into rectangles, so even a 501 × 801 grid gives a small SVG.

use std::collections::BTreeSet;
use std::fmt::Display;
use std::sync::OnceLock;

use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use image::{ColorType, ImageEncoder};
use plotters::coord::Shift;
use plotters::element::{
    Circle, Cross, DashedPathElement, EmptyElement, PathElement, Rectangle, Text, TriangleMarker,
};
use plotters::prelude::{
    BitMapBackend, ChartBuilder, DashedLineSeries, DrawingArea, DrawingBackend, IntoDrawingArea,
    LineSeries, SVGBackend,
};
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{
    Color, FontStyle, HSLColor, IntoFont, RGBAColor, RGBColor, ShapeStyle, TextStyle, BLACK, WHITE,
};
use thiserror::Error;

/// Default x-axis label of a frequency-response plot.
pub const DEFAULT_SWEEP_X_LABEL: &str = "Ω (mesh frequency / natural frequency)";
/// Default y-axis label of a frequency-response plot.
pub const DEFAULT_SWEEP_Y_LABEL: &str = "λ (dynamic transmission error / bc)";
/// Label of the safe state of a map: one stable solution, no impact.
pub const SAFE_STATE: &str = "1/0";
/// Fixed colour (RGB) of [`SAFE_STATE`] in every map: light green.
pub const SAFE_STATE_COLOUR: [u8; 3] = [166, 219, 160];
/// Label of the map state without any stable period-1 solution.
pub const NO_STABLE_STATE: &str = "0/-";
/// Fixed colour (RGB) of [`NO_STABLE_STATE`] in every map: grey.
pub const NO_STABLE_STATE_COLOUR: [u8; 3] = [170, 170, 170];
/// Smallest accepted image width or height in pixels.
pub const MIN_PIXELS: u32 = 200;
/// Largest accepted image width or height in pixels.
pub const MAX_PIXELS: u32 = 8000;

/// Categorical colours given, in sorted label order, to the map labels other than
/// [`SAFE_STATE`] and [`NO_STABLE_STATE`] (no light green and no grey among them). Labels beyond
/// the palette get colours spread around the hue circle by the golden angle.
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

/// Everything that can go wrong when a plot is made. No plot function panics on bad data.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PlotError {
    /// The requested image size is outside [`MIN_PIXELS`]..=[`MAX_PIXELS`].
    #[error("image size {width} × {height} px is outside the allowed {min}..={max} px per side")]
    Size {
        /// Requested width.
        width: u32,
        /// Requested height.
        height: u32,
        /// [`MIN_PIXELS`].
        min: u32,
        /// [`MAX_PIXELS`].
        max: u32,
    },
    /// A required data set is empty.
    #[error("nothing to plot: {what} is empty")]
    Empty {
        /// Which data set.
        what: String,
    },
    /// A value is NaN or infinite.
    #[error("{what} is not finite ({value})")]
    NonFinite {
        /// Which value, e.g. `points[3].omega`.
        what: String,
        /// The offending value.
        value: f64,
    },
    /// Two data sets that must correspond have incompatible lengths.
    #[error("{what} has {len} entries, expected {expected}")]
    Length {
        /// Which data set.
        what: String,
        /// Its length.
        len: usize,
        /// The length required by the other data.
        expected: usize,
    },
    /// A grid is not strictly increasing.
    #[error("{what} must be strictly increasing, but entry {index} ({value}) ≤ entry {prev_index} ({prev})", prev_index = .index - 1)]
    NotIncreasing {
        /// Which grid.
        what: String,
        /// Index of the first entry not above its predecessor.
        index: usize,
        /// That entry.
        value: f64,
        /// Its predecessor.
        prev: f64,
    },
    /// Any other invalid input, with the reason.
    #[error("invalid {what}: {reason}")]
    Invalid {
        /// Which input.
        what: String,
        /// Why it is rejected.
        reason: String,
    },
    /// The embedded font could not be registered.
    #[error("the embedded DejaVu Sans font could not be loaded")]
    Font,
    /// The drawing backend reported an error.
    #[error("rendering failed: {0}")]
    Render(String),
    /// PNG encoding failed.
    #[error("PNG encoding failed: {0}")]
    Encode(String),
}

/// Map any backend error into [`PlotError::Render`].
trait OrRender<T> {
    fn or_render(self) -> Result<T, PlotError>;
}

impl<T, E: Display> OrRender<T> for Result<T, E> {
    fn or_render(self) -> Result<T, PlotError> {
        self.map_err(|e| PlotError::Render(e.to_string()))
    }
}

// ---------------------------------------------------------------------------------------------
// Data types
// ---------------------------------------------------------------------------------------------

/// One point of a frequency-response branch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweepPoint {
    /// Ω, mesh frequency / mesh natural frequency.
    pub omega: f64,
    /// First-harmonic amplitude of λ.
    pub lambda_amp: f64,
    /// Largest λ over a period.
    pub lambda_max: f64,
    /// Smallest λ over a period.
    pub lambda_min: f64,
    /// Whether the solution is (strictly) stable; marginal points (folds, bifurcations) are
    /// `false`.
    pub stable: bool,
}

/// A fold (turning point) of the branch, marked on the λ-amplitude curve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FoldPoint {
    /// Ω of the fold.
    pub omega: f64,
    /// λ amplitude at the fold.
    pub lambda_amp: f64,
}

/// An Ω-interval of the branch with one impact index, shaded in the plot.
#[derive(Debug, Clone, PartialEq)]
pub struct ImpactRegion {
    /// Lower end of the interval.
    pub omega_lo: f64,
    /// Upper end of the interval.
    pub omega_hi: f64,
    /// Impact index label, e.g. `"1"`, `"2"`, `"F"` (legend: `impact I = <label>`).
    pub label: String,
}

/// Input of [`sweep_plot`]: a frequency-response branch and its annotations.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepPlot {
    /// Title above the chart (may be empty).
    pub title: String,
    /// x-axis label ([`DEFAULT_SWEEP_X_LABEL`] by default).
    pub x_label: String,
    /// y-axis label ([`DEFAULT_SWEEP_Y_LABEL`] by default).
    pub y_label: String,
    /// The branch in branch order (Ω need not be monotone). At least one point.
    pub points: Vec<SweepPoint>,
    /// Folds to mark.
    pub folds: Vec<FoldPoint>,
    /// Impact regions to shade.
    pub impacts: Vec<ImpactRegion>,
    /// Operating band `(omega_lo, omega_hi)` to shade.
    pub band: Option<(f64, f64)>,
    /// Backlash b (> 0): horizontal reference lines at ±b for λmax/λmin.
    pub backlash: Option<f64>,
}

impl Default for SweepPlot {
    fn default() -> Self {
        SweepPlot {
            title: String::new(),
            x_label: DEFAULT_SWEEP_X_LABEL.to_string(),
            y_label: DEFAULT_SWEEP_Y_LABEL.to_string(),
            points: Vec::new(),
            folds: Vec::new(),
            impacts: Vec::new(),
            band: None,
            backlash: None,
        }
    }
}

impl SweepPlot {
    /// A plot of `points` with the given title, default axis labels and no annotations.
    pub fn new(title: impl Into<String>, points: Vec<SweepPoint>) -> Self {
        SweepPlot {
            title: title.into(),
            points,
            ..SweepPlot::default()
        }
    }
}

/// A maximal stretch of a branch drawn in one style by [`sweep_plot`]: points
/// `start..=end`. Consecutive runs share their boundary point, so the drawn line has no gaps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StabilityRun {
    /// Index of the first point.
    pub start: usize,
    /// Index of the last point (inclusive).
    pub end: usize,
    /// Drawn solid (stable) or dashed (unstable).
    pub stable: bool,
}

/// Split a branch into runs of equal drawing style from the per-point stability flags.
///
/// The segment between points i and i+1 is drawn stable when *either* end is stable: the points
/// flagged unstable at the edge of a stable stretch are the marginal fold or bifurcation points,
/// so the stable line reaches them and the dashed line starts there. Runs are maximal sequences
/// of segments of one style; the boundary point belongs to both neighbouring runs. One point gives
/// one run of that point; no points give no runs.
pub fn stability_runs(stable: &[bool]) -> Vec<StabilityRun> {
    let mut runs: Vec<StabilityRun> = Vec::new();
    if stable.len() == 1 {
        runs.push(StabilityRun {
            start: 0,
            end: 0,
            stable: stable[0],
        });
        return runs;
    }
    for i in 0..stable.len().saturating_sub(1) {
        let seg = stable[i] || stable[i + 1];
        match runs.last_mut() {
            Some(run) if run.stable == seg => run.end = i + 1,
            _ => runs.push(StabilityRun {
                start: i,
                end: i + 1,
                stable: seg,
            }),
        }
    }
    runs
}

/// A point marked (with a text) on a map, e.g. the design point.
#[derive(Debug, Clone, PartialEq)]
pub struct MarkedPoint {
    /// x coordinate.
    pub x: f64,
    /// y coordinate.
    pub y: f64,
    /// Text written next to the marker and in the legend.
    pub text: String,
}

/// Input of [`map_plot`]: the state label of every point of a parameter grid.
#[derive(Debug, Clone, PartialEq)]
pub struct MapPlot {
    /// Title above the chart, e.g. with the fixed parameters (may be empty).
    pub title: String,
    /// x-axis label (parameter name).
    pub x_label: String,
    /// y-axis label (parameter name).
    pub y_label: String,
    /// x grid values, strictly increasing (NΩ ≥ 1).
    pub x: Vec<f64>,
    /// y grid values, strictly increasing (Np ≥ 1).
    pub y: Vec<f64>,
    /// Label of every grid point, row-major: `labels[j * x.len() + i]` is the point
    /// `(x[i], y[j])`. Length `x.len() * y.len()`, no empty labels.
    pub labels: Vec<String>,
    /// Operating band `(lo, hi)` on x, drawn as two vertical lines.
    pub band: Option<(f64, f64)>,
    /// A marked point.
    pub marked: Option<MarkedPoint>,
    /// Points `(x, y)` of region boundaries, overlaid as small dots.
    pub boundary: Vec<(f64, f64)>,
}

impl MapPlot {
    /// A map without band, marked point or boundary points.
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
        x: Vec<f64>,
        y: Vec<f64>,
        labels: Vec<String>,
    ) -> Self {
        MapPlot {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            x,
            y,
            labels,
            band: None,
            marked: None,
            boundary: Vec::new(),
        }
    }
}

/// The colour of every distinct label of a map, in sorted label order (the legend order).
///
/// [`SAFE_STATE`] is always [`SAFE_STATE_COLOUR`] (light green) and [`NO_STABLE_STATE`] always
/// [`NO_STABLE_STATE_COLOUR`] (grey); the other labels take the categorical palette in sorted
/// order, so the colours depend only on the set of labels present.
pub fn map_colours(labels: &[String]) -> Vec<(String, [u8; 3])> {
    let distinct: BTreeSet<&str> = labels.iter().map(String::as_str).collect();
    let mut next = 0usize;
    distinct
        .into_iter()
        .map(|label| {
            let colour = match label {
                SAFE_STATE => SAFE_STATE_COLOUR,
                NO_STABLE_STATE => NO_STABLE_STATE_COLOUR,
                _ => {
                    let c = categorical(next);
                    next += 1;
                    c
                }
            };
            (label.to_string(), colour)
        })
        .collect()
}

/// Colour number `k` of the categorical sequence: the palette, then golden-angle hues.
fn categorical(k: usize) -> [u8; 3] {
    if let Some(c) = PALETTE.get(k) {
        return *c;
    }
    let hue = ((k - PALETTE.len()) as f64 * 0.381_966_011_250_105 + 0.05).fract();
    let c = HSLColor(hue, 0.55, 0.55).to_rgba();
    [c.0, c.1, c.2]
}

// ---------------------------------------------------------------------------------------------
// Public entry points
// ---------------------------------------------------------------------------------------------

/// Render a frequency-response plot as `(png, svg)` of `width` × `height` pixels.
///
/// λ amplitude against Ω, solid where stable and dashed where unstable ([`stability_runs`]);
/// λmax and λmin thinner in another colour, also solid/dashed; folds as red triangles; impact
/// regions and the operating band shaded; ±b as grey lines; legend on the right.
pub fn sweep_plot(p: &SweepPlot, width: u32, height: u32) -> Result<(Vec<u8>, String), PlotError> {
    let prep = SweepPrep::new(p, width, height)?;
    let png = render_png(width, height, |root| draw_sweep(root, p, &prep))?;
    let svg = render_svg(width, height, |root| draw_sweep(root, p, &prep))?;
    Ok((png, svg))
}

/// [`sweep_plot`], PNG only.
pub fn sweep_png(p: &SweepPlot, width: u32, height: u32) -> Result<Vec<u8>, PlotError> {
    let prep = SweepPrep::new(p, width, height)?;
    render_png(width, height, |root| draw_sweep(root, p, &prep))
}

/// [`sweep_plot`], SVG only.
pub fn sweep_svg(p: &SweepPlot, width: u32, height: u32) -> Result<String, PlotError> {
    let prep = SweepPrep::new(p, width, height)?;
    render_svg(width, height, |root| draw_sweep(root, p, &prep))
}

/// Render a parameter-plane map as `(png, svg)` of `width` × `height` pixels.
///
/// Every grid point is a cell with edges halfway between neighbouring grid values (the outer
/// cells as wide as their inner neighbour, or 1 for a single grid value), coloured by
/// [`map_colours`]. Equal horizontal runs of a row are merged into one rectangle, and identical
/// runs of consecutive rows are merged further; the legend lists every label present.
pub fn map_plot(m: &MapPlot, width: u32, height: u32) -> Result<(Vec<u8>, String), PlotError> {
    let prep = MapPrep::new(m, width, height)?;
    let png = render_png(width, height, |root| draw_map(root, m, &prep))?;
    let svg = render_svg(width, height, |root| draw_map(root, m, &prep))?;
    Ok((png, crisp_rects(svg)))
}

/// [`map_plot`], PNG only.
pub fn map_png(m: &MapPlot, width: u32, height: u32) -> Result<Vec<u8>, PlotError> {
    let prep = MapPrep::new(m, width, height)?;
    render_png(width, height, |root| draw_map(root, m, &prep))
}

/// [`map_plot`], SVG only.
pub fn map_svg(m: &MapPlot, width: u32, height: u32) -> Result<String, PlotError> {
    let prep = MapPrep::new(m, width, height)?;
    render_svg(width, height, |root| draw_map(root, m, &prep)).map(crisp_rects)
}

/// Ask SVG renderers not to anti-alias rectangle edges, so that adjacent map cells show no
/// hairline seams when the image is scaled (one style element after the opening `<svg>` tag).
fn crisp_rects(mut svg: String) -> String {
    if let Some(end) = svg.find('>') {
        svg.insert_str(
            end + 1,
            "\n<style>rect { shape-rendering: crispEdges; }</style>",
        );
    }
    svg
}

// ---------------------------------------------------------------------------------------------
// Rendering infrastructure
// ---------------------------------------------------------------------------------------------

/// Register the embedded font once; report (not panic) if it cannot be parsed.
fn ensure_font() -> Result<(), PlotError> {
    static FONT: OnceLock<bool> = OnceLock::new();
    let ok = *FONT.get_or_init(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular())
            .is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(PlotError::Font)
    }
}

fn check_size(width: u32, height: u32) -> Result<(), PlotError> {
    let range = MIN_PIXELS..=MAX_PIXELS;
    if range.contains(&width) && range.contains(&height) {
        Ok(())
    } else {
        Err(PlotError::Size {
            width,
            height,
            min: MIN_PIXELS,
            max: MAX_PIXELS,
        })
    }
}

fn render_png<F>(width: u32, height: u32, draw: F) -> Result<Vec<u8>, PlotError>
where
    F: FnOnce(&DrawingArea<BitMapBackend<'_>, Shift>) -> Result<(), PlotError>,
{
    ensure_font()?;
    let mut buf = vec![255u8; width as usize * height as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (width, height)).into_drawing_area();
        draw(&root)?;
        root.present().or_render()?;
    }
    let mut out = Vec::new();
    PngEncoder::new_with_quality(&mut out, CompressionType::Fast, FilterType::Adaptive)
        .write_image(&buf, width, height, ColorType::Rgb8)
        .map_err(|e| PlotError::Encode(e.to_string()))?;
    Ok(out)
}

fn render_svg<F>(width: u32, height: u32, draw: F) -> Result<String, PlotError>
where
    F: FnOnce(&DrawingArea<SVGBackend<'_>, Shift>) -> Result<(), PlotError>,
{
    ensure_font()?;
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (width, height)).into_drawing_area();
        draw(&root)?;
        root.present().or_render()?;
    }
    Ok(out)
}

/// Sizes scaled with the image.
struct Theme {
    s: f64,
}

impl Theme {
    fn new(width: u32, height: u32) -> Self {
        Theme {
            s: (f64::from(width.min(height)) / 650.0).clamp(0.5, 4.0),
        }
    }
    fn px(&self, base: f64) -> u32 {
        (base * self.s).round().max(1.0) as u32
    }
    fn font(&self, base: f64) -> TextStyle<'static> {
        ("sans-serif", base * self.s).into_font().into()
    }
    fn title(&self) -> TextStyle<'static> {
        self.font(19.0)
    }
    fn axis(&self) -> TextStyle<'static> {
        self.font(15.0)
    }
    fn ticks(&self) -> TextStyle<'static> {
        self.font(12.5)
    }
    fn legend(&self) -> TextStyle<'static> {
        self.font(13.5)
    }
}

fn rgb(c: [u8; 3]) -> RGBColor {
    RGBColor(c[0], c[1], c[2])
}

fn line_style(colour: RGBAColor, width: u32) -> ShapeStyle {
    ShapeStyle {
        color: colour,
        filled: false,
        stroke_width: width,
    }
}

/// How a legend entry is drawn.
enum Symbol {
    /// Text only (a heading).
    Heading,
    /// Filled square.
    Swatch(RGBAColor),
    /// Short line, solid or dashed.
    Line {
        colour: RGBAColor,
        width: u32,
        dashed: bool,
    },
    /// Fold marker.
    Triangle(RGBColor),
    /// Small dot.
    Dot(RGBColor),
    /// Marked-point symbol (circle with cross).
    Mark,
    /// Short vertical line (band edge).
    VLine { colour: RGBColor, width: u32 },
}

struct LegendEntry {
    label: String,
    symbol: Symbol,
}

impl LegendEntry {
    fn new(label: impl Into<String>, symbol: Symbol) -> Self {
        LegendEntry {
            label: label.into(),
            symbol,
        }
    }
}

const SYMBOL_W: f64 = 30.0;

/// Width of the legend panel (capped at 45 % of the image).
fn legend_width<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    entries: &[LegendEntry],
    th: &Theme,
) -> Result<u32, PlotError> {
    let font = th.legend();
    let mut text_w = 0u32;
    for e in entries {
        let (w, _) = root.estimate_text_size(&e.label, &font).or_render()?;
        text_w = text_w.max(w);
    }
    let total = th.px(SYMBOL_W) + th.px(40.0) + text_w;
    let (width, _) = root.dim_in_pixel();
    Ok(total.min(width * 45 / 100))
}

/// Draw the legend entries in a box at the top of `area`; entries that do not fit are summarised
/// as "… n more".
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[LegendEntry],
    top: i32,
    th: &Theme,
) -> Result<(), PlotError> {
    if entries.is_empty() {
        return Ok(());
    }
    let (w, h) = area.dim_in_pixel();
    let (w, h) = (w as i32, h as i32);
    let row = th.px(24.0) as i32;
    let pad = th.px(8.0) as i32;
    let fit = ((h - top - 3 * pad) / row).max(1) as usize;
    let (shown, more) = if entries.len() > fit {
        (fit.saturating_sub(1), entries.len() + 1 - fit)
    } else {
        (entries.len(), 0)
    };
    let rows = shown + usize::from(more > 0);
    let x0 = pad;
    let x1 = w - pad;
    let y0 = top;
    let y1 = top + pad + rows as i32 * row + pad / 2;
    area.draw(&Rectangle::new([(x0, y0), (x1, y1)], WHITE.filled()))
        .or_render()?;
    area.draw(&Rectangle::new(
        [(x0, y0), (x1, y1)],
        line_style(RGBColor(150, 150, 150).to_rgba(), 1),
    ))
    .or_render()?;
    let font = th.legend().pos(Pos::new(HPos::Left, VPos::Center));
    let sx0 = x0 + pad;
    let sx1 = sx0 + th.px(SYMBOL_W) as i32;
    let half = th.px(6.0) as i32;
    for (k, e) in entries.iter().take(shown).enumerate() {
        let yc = y0 + pad + k as i32 * row + row / 2;
        let text_x = match e.symbol {
            Symbol::Heading => sx0,
            _ => sx1 + pad,
        };
        match &e.symbol {
            Symbol::Heading => {}
            Symbol::Swatch(c) => {
                area.draw(&Rectangle::new(
                    [(sx0 + 2, yc - half), (sx1 - 2, yc + half)],
                    c.filled(),
                ))
                .or_render()?;
                area.draw(&Rectangle::new(
                    [(sx0 + 2, yc - half), (sx1 - 2, yc + half)],
                    line_style(RGBColor(90, 90, 90).to_rgba(), 1),
                ))
                .or_render()?;
            }
            Symbol::Line {
                colour,
                width,
                dashed,
            } => {
                let style = line_style(*colour, *width);
                if *dashed {
                    area.draw(&DashedPathElement::new(
                        vec![(sx0, yc), (sx1, yc)],
                        th.px(6.0),
                        th.px(4.0),
                        style,
                    ))
                    .or_render()?;
                } else {
                    area.draw(&PathElement::new(vec![(sx0, yc), (sx1, yc)], style))
                        .or_render()?;
                }
            }
            Symbol::Triangle(c) => {
                let centre = ((sx0 + sx1) / 2, yc);
                area.draw(&TriangleMarker::new(centre, th.px(7.0) + 2, BLACK.filled()))
                    .or_render()?;
                area.draw(&TriangleMarker::new(centre, th.px(7.0), c.filled()))
                    .or_render()?;
            }
            Symbol::Dot(c) => {
                area.draw(&Circle::new(((sx0 + sx1) / 2, yc), th.px(2.0), c.filled()))
                    .or_render()?;
            }
            Symbol::Mark => {
                let centre = ((sx0 + sx1) / 2, yc);
                let style = line_style(BLACK.to_rgba(), th.px(2.0));
                area.draw(&Circle::new(centre, th.px(6.0), style))
                    .or_render()?;
                area.draw(&Cross::new(centre, th.px(6.0), style))
                    .or_render()?;
            }
            Symbol::VLine { colour, width } => {
                let xm = (sx0 + sx1) / 2;
                area.draw(&PathElement::new(
                    vec![(xm, yc - half - 2), (xm, yc + half + 2)],
                    line_style(colour.to_rgba(), *width),
                ))
                .or_render()?;
            }
        }
        area.draw(&Text::new(e.label.clone(), (text_x, yc), font.clone()))
            .or_render()?;
    }
    if more > 0 {
        let yc = y0 + pad + shown as i32 * row + row / 2;
        area.draw(&Text::new(format!("… {more} more"), (sx0, yc), font))
            .or_render()?;
    }
    Ok(())
}

/// A pixel-addressed drawing area.
type Area<DB> = DrawingArea<DB, Shift>;

/// Title (if any), then split into (chart area, legend area).
fn layout<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    entries: &[LegendEntry],
    th: &Theme,
) -> Result<(Area<DB>, Area<DB>), PlotError> {
    root.fill(&WHITE).or_render()?;
    let body = if title.trim().is_empty() {
        root.clone()
    } else {
        root.titled(title, th.title()).or_render()?
    };
    let legend_w = legend_width(root, entries, th)?;
    let (w, _) = body.dim_in_pixel();
    Ok(body.split_horizontally(w.saturating_sub(legend_w)))
}

/// Number of axis labels for `pixels` of axis length with about `spacing` pixels per label.
fn tick_count(pixels: u32, spacing: f64) -> usize {
    (f64::from(pixels) / spacing).clamp(3.0, 12.0) as usize
}

/// Axis range `[lo, hi]` widened by `frac` of its span on both sides (or by a fixed amount if
/// the span is zero); an error if the result is not finite.
fn padded(lo: f64, hi: f64, frac: f64, what: &str) -> Result<(f64, f64), PlotError> {
    let span = hi - lo;
    let (a, b) = if span > 0.0 {
        (lo - frac * span, hi + frac * span)
    } else {
        let d = if lo != 0.0 { 0.1 * lo.abs() } else { 1.0 };
        (lo - d, hi + d)
    };
    if a.is_finite() && b.is_finite() && b > a {
        Ok((a, b))
    } else {
        Err(PlotError::Invalid {
            what: what.to_string(),
            reason: format!("the data range [{lo}, {hi}] cannot be drawn"),
        })
    }
}

fn finite(what: impl FnOnce() -> String, value: f64) -> Result<(), PlotError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(PlotError::NonFinite {
            what: what(),
            value,
        })
    }
}

fn check_band(band: Option<(f64, f64)>) -> Result<(), PlotError> {
    if let Some((lo, hi)) = band {
        finite(|| "band.lo".into(), lo)?;
        finite(|| "band.hi".into(), hi)?;
        if lo > hi {
            return Err(PlotError::Invalid {
                what: "band".into(),
                reason: format!("lower end {lo} is above upper end {hi}"),
            });
        }
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Frequency response
// ---------------------------------------------------------------------------------------------

const AMP_COLOUR: RGBColor = RGBColor(31, 89, 160);
const EXTREME_COLOUR: RGBColor = RGBColor(214, 110, 20);
const FOLD_COLOUR: RGBColor = RGBColor(200, 20, 30);
const BACKLASH_COLOUR: RGBColor = RGBColor(110, 110, 110);
const BAND_COLOUR: RGBColor = RGBColor(90, 160, 220);
const SHADE_ALPHA: f64 = 0.28;
const BAND_ALPHA: f64 = 0.2;

fn impact_colour(label: &str, k: usize) -> RGBColor {
    match label {
        "1" => RGBColor(255, 170, 90),
        "2" => RGBColor(230, 80, 90),
        "F" => RGBColor(160, 120, 200),
        _ => rgb(categorical(k + 3)),
    }
}

/// Validated layout data of a sweep plot.
struct SweepPrep {
    x: (f64, f64),
    y: (f64, f64),
    runs: Vec<StabilityRun>,
    /// Distinct impact labels in order of first appearance, with their colours.
    impact_labels: Vec<(String, RGBColor)>,
}

impl SweepPrep {
    fn new(p: &SweepPlot, width: u32, height: u32) -> Result<Self, PlotError> {
        check_size(width, height)?;
        if p.points.is_empty() {
            return Err(PlotError::Empty {
                what: "the branch (points)".into(),
            });
        }
        let (mut xlo, mut xhi) = (f64::INFINITY, f64::NEG_INFINITY);
        let (mut ylo, mut yhi) = (f64::INFINITY, f64::NEG_INFINITY);
        for (i, q) in p.points.iter().enumerate() {
            finite(|| format!("points[{i}].omega"), q.omega)?;
            finite(|| format!("points[{i}].lambda_amp"), q.lambda_amp)?;
            finite(|| format!("points[{i}].lambda_max"), q.lambda_max)?;
            finite(|| format!("points[{i}].lambda_min"), q.lambda_min)?;
            xlo = xlo.min(q.omega);
            xhi = xhi.max(q.omega);
            for v in [q.lambda_amp, q.lambda_max, q.lambda_min] {
                ylo = ylo.min(v);
                yhi = yhi.max(v);
            }
        }
        for (i, f) in p.folds.iter().enumerate() {
            finite(|| format!("folds[{i}].omega"), f.omega)?;
            finite(|| format!("folds[{i}].lambda_amp"), f.lambda_amp)?;
            xlo = xlo.min(f.omega);
            xhi = xhi.max(f.omega);
            ylo = ylo.min(f.lambda_amp);
            yhi = yhi.max(f.lambda_amp);
        }
        let mut impact_labels: Vec<(String, RGBColor)> = Vec::new();
        for (i, r) in p.impacts.iter().enumerate() {
            finite(|| format!("impacts[{i}].omega_lo"), r.omega_lo)?;
            finite(|| format!("impacts[{i}].omega_hi"), r.omega_hi)?;
            if r.omega_lo > r.omega_hi {
                return Err(PlotError::Invalid {
                    what: format!("impacts[{i}]"),
                    reason: format!("omega_lo {} is above omega_hi {}", r.omega_lo, r.omega_hi),
                });
            }
            if r.label.trim().is_empty() {
                return Err(PlotError::Invalid {
                    what: format!("impacts[{i}]"),
                    reason: "empty label".into(),
                });
            }
            xlo = xlo.min(r.omega_lo);
            xhi = xhi.max(r.omega_hi);
            if !impact_labels.iter().any(|(l, _)| *l == r.label) {
                let c = impact_colour(&r.label, impact_labels.len());
                impact_labels.push((r.label.clone(), c));
            }
        }
        check_band(p.band)?;
        if let Some((lo, hi)) = p.band {
            xlo = xlo.min(lo);
            xhi = xhi.max(hi);
        }
        if let Some(b) = p.backlash {
            finite(|| "backlash".into(), b)?;
            if b <= 0.0 {
                return Err(PlotError::Invalid {
                    what: "backlash".into(),
                    reason: format!("b = {b} must be positive"),
                });
            }
            ylo = ylo.min(-b);
            yhi = yhi.max(b);
        }
        let stable: Vec<bool> = p.points.iter().map(|q| q.stable).collect();
        Ok(SweepPrep {
            x: padded(xlo, xhi, 0.02, "Ω range")?,
            y: padded(ylo, yhi, 0.05, "λ range")?,
            runs: stability_runs(&stable),
            impact_labels,
        })
    }

    fn legend(&self, p: &SweepPlot, th: &Theme) -> Vec<LegendEntry> {
        let mut e = vec![
            LegendEntry::new(
                "λ amplitude",
                Symbol::Line {
                    colour: AMP_COLOUR.to_rgba(),
                    width: th.px(2.5),
                    dashed: false,
                },
            ),
            LegendEntry::new(
                "λmax, λmin",
                Symbol::Line {
                    colour: EXTREME_COLOUR.to_rgba(),
                    width: th.px(1.2),
                    dashed: false,
                },
            ),
        ];
        if self.runs.iter().any(|r| r.stable) {
            e.push(LegendEntry::new(
                "stable",
                Symbol::Line {
                    colour: BLACK.to_rgba(),
                    width: th.px(1.5),
                    dashed: false,
                },
            ));
        }
        if self.runs.iter().any(|r| !r.stable) {
            e.push(LegendEntry::new(
                "unstable",
                Symbol::Line {
                    colour: BLACK.to_rgba(),
                    width: th.px(1.5),
                    dashed: true,
                },
            ));
        }
        if !p.folds.is_empty() {
            e.push(LegendEntry::new("fold", Symbol::Triangle(FOLD_COLOUR)));
        }
        if p.backlash.is_some() {
            e.push(LegendEntry::new(
                "±b",
                Symbol::Line {
                    colour: BACKLASH_COLOUR.to_rgba(),
                    width: th.px(1.0),
                    dashed: false,
                },
            ));
        }
        for (label, c) in &self.impact_labels {
            e.push(LegendEntry::new(
                format!("impact I = {label}"),
                Symbol::Swatch(c.mix(SHADE_ALPHA)),
            ));
        }
        if p.band.is_some() {
            e.push(LegendEntry::new(
                "operating band",
                Symbol::Swatch(BAND_COLOUR.mix(BAND_ALPHA)),
            ));
        }
        e
    }
}

fn draw_sweep<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    p: &SweepPlot,
    prep: &SweepPrep,
) -> Result<(), PlotError> {
    let (w, h) = root.dim_in_pixel();
    let th = Theme::new(w, h);
    let entries = prep.legend(p, &th);
    let (main, legend) = layout(root, &p.title, &entries, &th)?;
    let (x0, x1) = prep.x;
    let (y0, y1) = prep.y;
    let top = th.px(12.0);
    let mut chart = ChartBuilder::on(&main)
        .margin(top)
        .x_label_area_size(th.px(52.0))
        .y_label_area_size(th.px(72.0))
        .build_cartesian_2d(x0..x1, y0..y1)
        .or_render()?;
    chart
        .configure_mesh()
        .x_labels(tick_count(main.dim_in_pixel().0, th.s * 75.0))
        .y_labels(tick_count(main.dim_in_pixel().1, th.s * 45.0))
        .x_desc(p.x_label.as_str())
        .y_desc(p.y_label.as_str())
        .axis_desc_style(th.axis())
        .label_style(th.ticks())
        .bold_line_style(RGBColor(215, 215, 215))
        .light_line_style(RGBColor(240, 240, 240))
        .draw()
        .or_render()?;

    // Shading first, under the curves.
    for r in &p.impacts {
        let c = prep
            .impact_labels
            .iter()
            .find(|(l, _)| *l == r.label)
            .map_or(BACKLASH_COLOUR, |(_, c)| *c);
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(r.omega_lo, y1), (r.omega_hi, y0)],
                c.mix(SHADE_ALPHA).filled(),
            )))
            .or_render()?;
    }
    if let Some((lo, hi)) = p.band {
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(lo, y1), (hi, y0)],
                BAND_COLOUR.mix(BAND_ALPHA).filled(),
            )))
            .or_render()?;
        for x in [lo, hi] {
            chart
                .draw_series(LineSeries::new(
                    [(x, y0), (x, y1)],
                    line_style(BAND_COLOUR.to_rgba(), th.px(1.5)),
                ))
                .or_render()?;
        }
    }
    if let Some(b) = p.backlash {
        for y in [b, -b] {
            chart
                .draw_series(LineSeries::new(
                    [(x0, y), (x1, y)],
                    line_style(BACKLASH_COLOUR.to_rgba(), th.px(1.0)),
                ))
                .or_render()?;
        }
    }

    // Curves: λmax, λmin thin, then λ amplitude thick on top.
    let dash = th.px(7.0);
    let gap = th.px(5.0);
    type Pick = fn(&SweepPoint) -> f64;
    let curves: [(Pick, RGBColor, u32); 3] = [
        (|q| q.lambda_max, EXTREME_COLOUR, th.px(1.2)),
        (|q| q.lambda_min, EXTREME_COLOUR, th.px(1.2)),
        (|q| q.lambda_amp, AMP_COLOUR, th.px(2.5)),
    ];
    for (pick, colour, width) in curves {
        let style = line_style(colour.to_rgba(), width);
        for run in &prep.runs {
            let pts: Vec<(f64, f64)> = p.points[run.start..=run.end]
                .iter()
                .map(|q| (q.omega, pick(q)))
                .collect();
            if pts.len() == 1 {
                chart
                    .draw_series(std::iter::once(Circle::new(
                        pts[0],
                        width + 1,
                        colour.filled(),
                    )))
                    .or_render()?;
            } else if run.stable {
                chart.draw_series(LineSeries::new(pts, style)).or_render()?;
            } else {
                chart
                    .draw_series(DashedLineSeries::new(pts, dash, gap, style))
                    .or_render()?;
            }
        }
    }

    // Folds on top.
    let size = th.px(7.0);
    chart
        .draw_series(p.folds.iter().map(|f| {
            EmptyElement::at((f.omega, f.lambda_amp))
                + TriangleMarker::new((0, 0), size + 2, BLACK.filled())
                + TriangleMarker::new((0, 0), size, FOLD_COLOUR.filled())
        }))
        .or_render()?;

    draw_legend(&legend, &entries, top as i32, &th)
}

// ---------------------------------------------------------------------------------------------
// Parameter-plane map
// ---------------------------------------------------------------------------------------------

/// A rectangle of equal cells: columns `i0..=i1`, rows `j0..=j1`, label number `k`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Block {
    i0: usize,
    i1: usize,
    j0: usize,
    j1: usize,
    k: usize,
}

/// Merge the cells of a row-major `nx`-wide grid of label numbers into rectangles: runs of equal
/// label in a row, extended upwards while the next row has exactly the same run.
fn merge_blocks(nx: usize, ids: &[usize]) -> Vec<Block> {
    let mut done: Vec<Block> = Vec::new();
    let mut open: Vec<Block> = Vec::new();
    for (j, row) in ids.chunks(nx).enumerate() {
        let mut next: Vec<Block> = Vec::new();
        let mut p = 0;
        let mut i0 = 0;
        for i in 1..=row.len() {
            if i < row.len() && row[i] == row[i0] {
                continue;
            }
            let (a, b, k) = (i0, i - 1, row[i0]);
            i0 = i;
            // `open` is sorted by i0 and tiles the previous row.
            while p < open.len() && open[p].i0 < a {
                done.push(open[p]);
                p += 1;
            }
            match open.get(p) {
                Some(o) if o.i0 == a && o.i1 == b && o.k == k => {
                    next.push(Block { j1: j, ..*o });
                    p += 1;
                }
                _ => next.push(Block {
                    i0: a,
                    i1: b,
                    j0: j,
                    j1: j,
                    k,
                }),
            }
        }
        done.extend_from_slice(&open[p..]);
        open = next;
    }
    done.extend(open);
    done
}

/// Cell edges halfway between grid values; the outer cells are as wide as their neighbour.
fn cell_edges(v: &[f64]) -> Vec<f64> {
    let n = v.len();
    if n == 1 {
        return vec![v[0] - 0.5, v[0] + 0.5];
    }
    let mut e = Vec::with_capacity(n + 1);
    e.push(v[0] - 0.5 * (v[1] - v[0]));
    for i in 1..n {
        e.push(0.5 * (v[i - 1] + v[i]));
    }
    e.push(v[n - 1] + 0.5 * (v[n - 1] - v[n - 2]));
    e
}

fn check_grid(what: &str, v: &[f64]) -> Result<(), PlotError> {
    if v.is_empty() {
        return Err(PlotError::Empty { what: what.into() });
    }
    for (i, &x) in v.iter().enumerate() {
        finite(|| format!("{what}[{i}]"), x)?;
        if i > 0 && x <= v[i - 1] {
            return Err(PlotError::NotIncreasing {
                what: what.into(),
                index: i,
                value: x,
                prev: v[i - 1],
            });
        }
    }
    Ok(())
}

/// Validated layout data of a map.
struct MapPrep {
    xe: Vec<f64>,
    ye: Vec<f64>,
    colours: Vec<(String, [u8; 3])>,
    blocks: Vec<Block>,
}

impl MapPrep {
    fn new(m: &MapPlot, width: u32, height: u32) -> Result<Self, PlotError> {
        check_size(width, height)?;
        check_grid("x", &m.x)?;
        check_grid("y", &m.y)?;
        let (nx, ny) = (m.x.len(), m.y.len());
        let expected = nx.checked_mul(ny).ok_or_else(|| PlotError::Invalid {
            what: "grid".into(),
            reason: "too many points".into(),
        })?;
        if m.labels.len() != expected {
            return Err(PlotError::Length {
                what: format!("labels (grid {ny} rows × {nx} columns)"),
                len: m.labels.len(),
                expected,
            });
        }
        if let Some(i) = m.labels.iter().position(|l| l.trim().is_empty()) {
            return Err(PlotError::Invalid {
                what: format!("labels[{i}]"),
                reason: "empty label".into(),
            });
        }
        check_band(m.band)?;
        if let Some(mk) = &m.marked {
            finite(|| "marked.x".into(), mk.x)?;
            finite(|| "marked.y".into(), mk.y)?;
        }
        for (i, &(x, y)) in m.boundary.iter().enumerate() {
            finite(|| format!("boundary[{i}].x"), x)?;
            finite(|| format!("boundary[{i}].y"), y)?;
        }
        let xe = cell_edges(&m.x);
        let ye = cell_edges(&m.y);
        for (what, e) in [("x", &xe), ("y", &ye)] {
            let (lo, hi) = (e[0], e[e.len() - 1]);
            if !(lo.is_finite() && hi.is_finite() && hi > lo) {
                return Err(PlotError::Invalid {
                    what: format!("{what} grid"),
                    reason: format!("the range [{lo}, {hi}] cannot be drawn"),
                });
            }
        }
        let colours = map_colours(&m.labels);
        let ids: Vec<usize> = m
            .labels
            .iter()
            .map(|l| {
                colours
                    .binary_search_by(|(c, _)| c.as_str().cmp(l.as_str()))
                    .unwrap_or(0)
            })
            .collect();
        let blocks = merge_blocks(nx, &ids);
        Ok(MapPrep {
            xe,
            ye,
            colours,
            blocks,
        })
    }

    fn legend(&self, m: &MapPlot, th: &Theme) -> Vec<LegendEntry> {
        let mut e = vec![LegendEntry::new("state", Symbol::Heading)];
        for (label, c) in &self.colours {
            e.push(LegendEntry::new(
                label.clone(),
                Symbol::Swatch(rgb(*c).to_rgba()),
            ));
        }
        if m.band.is_some() {
            e.push(LegendEntry::new(
                "operating band",
                Symbol::VLine {
                    colour: BLACK,
                    width: th.px(2.0),
                },
            ));
        }
        if let Some(mk) = &m.marked {
            e.push(LegendEntry::new(mk.text.clone(), Symbol::Mark));
        }
        if !m.boundary.is_empty() {
            e.push(LegendEntry::new("boundary", Symbol::Dot(BLACK)));
        }
        e
    }
}

fn draw_map<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    m: &MapPlot,
    prep: &MapPrep,
) -> Result<(), PlotError> {
    let (w, h) = root.dim_in_pixel();
    let th = Theme::new(w, h);
    let entries = prep.legend(m, &th);
    let (main, legend) = layout(root, &m.title, &entries, &th)?;
    let (xe, ye) = (&prep.xe, &prep.ye);
    let (x0, x1) = (xe[0], xe[xe.len() - 1]);
    let (y0, y1) = (ye[0], ye[ye.len() - 1]);
    let top = th.px(12.0);
    let mut chart = ChartBuilder::on(&main)
        .margin(top)
        .x_label_area_size(th.px(52.0))
        .y_label_area_size(th.px(72.0))
        .build_cartesian_2d(x0..x1, y0..y1)
        .or_render()?;

    let fills: Vec<ShapeStyle> = prep.colours.iter().map(|(_, c)| rgb(*c).filled()).collect();
    chart
        .draw_series(prep.blocks.iter().map(|b| {
            Rectangle::new(
                [(xe[b.i0], ye[b.j1 + 1]), (xe[b.i1 + 1], ye[b.j0])],
                fills[b.k],
            )
        }))
        .or_render()?;

    // Axes (no grid lines) on top of the cells.
    chart
        .configure_mesh()
        .disable_mesh()
        .x_labels(tick_count(main.dim_in_pixel().0, th.s * 75.0))
        .y_labels(tick_count(main.dim_in_pixel().1, th.s * 45.0))
        .x_desc(m.x_label.as_str())
        .y_desc(m.y_label.as_str())
        .axis_desc_style(th.axis())
        .label_style(th.ticks())
        .draw()
        .or_render()?;

    let inside = |x: f64, y: f64| (x0..=x1).contains(&x) && (y0..=y1).contains(&y);
    let r = th.px(1.0).max(1);
    chart
        .draw_series(
            m.boundary
                .iter()
                .filter(|&&(x, y)| inside(x, y))
                .map(|&(x, y)| Circle::new((x, y), r, RGBColor(40, 40, 40).filled())),
        )
        .or_render()?;

    if let Some((lo, hi)) = m.band {
        for x in [lo, hi] {
            if !(x0..=x1).contains(&x) {
                continue;
            }
            let lw = th.px(2.0);
            chart
                .draw_series(LineSeries::new(
                    [(x, y0), (x, y1)],
                    line_style(WHITE.to_rgba(), lw + 2),
                ))
                .or_render()?;
            chart
                .draw_series(LineSeries::new(
                    [(x, y0), (x, y1)],
                    line_style(BLACK.to_rgba(), lw),
                ))
                .or_render()?;
        }
    }

    if let Some(mk) = &m.marked {
        if inside(mk.x, mk.y) {
            let rr = th.px(6.0) as i32;
            let style = line_style(BLACK.to_rgba(), th.px(2.0));
            let text = th.font(13.0).pos(Pos::new(HPos::Left, VPos::Bottom));
            chart
                .draw_series(std::iter::once(
                    EmptyElement::at((mk.x, mk.y))
                        + Circle::new((0, 0), rr + 1, WHITE.mix(0.6).filled())
                        + Circle::new((0, 0), rr, style)
                        + Cross::new((0, 0), rr, style)
                        + Text::new(mk.text.clone(), (rr + 3, -rr - 1), text),
                ))
                .or_render()?;
        }
    }

    draw_legend(&legend, &entries, top as i32, &th)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn merge_tiles_the_grid_exactly() {
        // 5 × 4 grid with a block structure.
        let ids = [
            0, 0, 1, 1, 2, //
            0, 0, 1, 1, 2, //
            0, 1, 1, 1, 2, //
            3, 3, 3, 3, 3,
        ];
        let blocks = merge_blocks(5, &ids);
        let mut seen = [usize::MAX; 20];
        for b in &blocks {
            for j in b.j0..=b.j1 {
                for i in b.i0..=b.i1 {
                    assert_eq!(seen[j * 5 + i], usize::MAX, "cell covered twice");
                    seen[j * 5 + i] = b.k;
                }
            }
        }
        assert_eq!(seen, ids);
        // Rows 0–1: three runs merged vertically, the run of label 2 continues through row 2;
        // row 2 adds two runs, row 3 one.
        assert_eq!(blocks.len(), 6);
    }

    #[test]
    fn edges_are_midpoints() {
        assert_eq!(cell_edges(&[0.0, 1.0, 3.0]), vec![-0.5, 0.5, 2.0, 4.0]);
        assert_eq!(cell_edges(&[2.0]), vec![1.5, 2.5]);
    }
}
