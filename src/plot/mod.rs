//! Plots of a frequency response, a parameter-plane map, a heatmap and a scatter of designs,
//! rendered in memory.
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
//!   band, the backlash ±b and dashed [`Overlay`] curves.
//! * [`map_plot`]: the state label (`1/0`, `1/1`, `2/0-1`, `0/-`, …) of every point of a
//!   parameter grid in categorical colours ([`map_colours`]); equal neighbouring cells are merged
//!   into rectangles, so even a 501 × 801 grid gives a small SVG. Outlined [`Rect`]s mark
//!   intervals or tolerance boxes.
//! * [`heatmap_plot`]: a continuous value on a parameter grid in the viridis colormap
//!   ([`heatmap_colour`]) with a colour bar; missing values grey.
//! * [`scatter_plot`]: designs as points in a plane of two objectives, the non-dominated ones
//!   highlighted, joined and labelled.
//!
//! Layout: this file holds the public data types, constants and entry functions; `render`
//! (font, PNG/SVG, size check), `theme` (colours, sizes), `legend` (side panel), `axes` (frame,
//! ranges, ticks), `shapes` (curves and marks shared by the charts), `cells` (gridded charts),
//! `check` (input validation) and one module per chart type hold the machinery.

mod axes;
mod cells;
mod check;
mod error;
mod heatmap;
mod legend;
mod map;
mod render;
mod scatter;
mod shapes;
mod sweep;
mod theme;

pub use error::PlotError;
pub use map::{map_colours, COMMON_LABELS};
pub use sweep::stability_runs;
pub use theme::heatmap_colour;

/// Default x-axis label of a frequency-response plot.
pub const DEFAULT_SWEEP_X_LABEL: &str = "Ω (mesh frequency / natural frequency)";
/// Default y-axis label of a frequency-response plot.
pub const DEFAULT_SWEEP_Y_LABEL: &str = "λ (dynamic transmission error / bc)";
/// Label of the safe state of a map: one stable solution, no impact.
pub const SAFE_STATE: &str = "1/0";
/// Another map label drawn in [`SAFE_STATE_COLOUR`] (e.g. for maps of a safe/unsafe verdict).
pub const SAFE_LABEL: &str = "safe";
/// Fixed colour (RGB) of [`SAFE_STATE`] and [`SAFE_LABEL`] in every map: light green.
pub const SAFE_STATE_COLOUR: [u8; 3] = [166, 219, 160];
/// Label of the map state without any stable period-1 solution.
pub const NO_STABLE_STATE: &str = "0/-";
/// Fixed colour (RGB) of [`NO_STABLE_STATE`] in every map: grey.
pub const NO_STABLE_STATE_COLOUR: [u8; 3] = [170, 170, 170];
/// Smallest accepted image width or height in pixels.
pub const MIN_PIXELS: u32 = 200;
/// Largest accepted image width or height in pixels.
pub const MAX_PIXELS: u32 = 8000;
/// Muted colours (RGB) of the sweep [`Overlay`]s, in order, repeating beyond four.
pub const OVERLAY_COLOURS: [[u8; 3]; 4] = [
    [112, 150, 96],  // sage green
    [150, 112, 168], // muted violet
    [96, 150, 160],  // slate teal
    [168, 132, 96],  // tan
];
/// Strong outline colours (RGB) of the map [`Rect`]s, in order, repeating beyond four.
pub const RECT_COLOURS: [[u8; 3]; 4] = [
    [220, 0, 140], // magenta
    [0, 150, 255], // azure
    [20, 20, 20],  // near black
    [255, 110, 0], // vivid orange
];
/// Colour (RGB) of the missing cells of a heatmap: neutral grey.
pub const MISSING_COLOUR: [u8; 3] = [196, 196, 196];
/// Colour (RGB) of the ordinary points of a scatter plot: muted blue-grey.
pub const DESIGN_COLOUR: [u8; 3] = [128, 146, 172];
/// Colour (RGB) of the highlighted (non-dominated) points of a scatter plot and their line.
pub const FRONT_COLOUR: [u8; 3] = [214, 39, 40];

// ---------------------------------------------------------------------------------------------
// Frequency response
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

/// A second curve drawn over a sweep, e.g. the first-order approximation used by a search:
/// its λ amplitude against Ω, thin, dashed and in a muted colour ([`OVERLAY_COLOURS`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Overlay {
    /// Legend text, e.g. `"first-order (search form), dashed"`. Not empty.
    pub label: String,
    /// The curve in drawing order; only `omega` and `lambda_amp` are used. At least one point.
    pub points: Vec<SweepPoint>,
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
    /// Further λ-amplitude curves, dashed (they take part in the axis ranges).
    pub overlays: Vec<Overlay>,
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
            overlays: Vec::new(),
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

// ---------------------------------------------------------------------------------------------
// Gridded charts
// ---------------------------------------------------------------------------------------------

/// A point marked (with a text) on a map or heatmap, e.g. the design point.
#[derive(Debug, Clone, PartialEq)]
pub struct MarkedPoint {
    /// x coordinate.
    pub x: f64,
    /// y coordinate.
    pub y: f64,
    /// Text written next to the marker and in the legend.
    pub text: String,
}

/// An outlined rectangle on a map (no fill), e.g. a robust safe backlash interval across the
/// whole Ω axis or a tolerance box; clipped to the plot area, colours [`RECT_COLOURS`].
#[derive(Debug, Clone, PartialEq)]
pub struct Rect {
    /// `(lo, hi)` on x, `lo ≤ hi` (may extend beyond the grid).
    pub x: (f64, f64),
    /// `(lo, hi)` on y, `lo ≤ hi` (may extend beyond the grid).
    pub y: (f64, f64),
    /// Legend text. Not empty.
    pub label: String,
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
    /// Label of every grid point, row-major: label `j * x.len() + i` is the point
    /// `(x[i], y[j])`. Length `x.len() * y.len()`, no empty labels.
    pub labels: GridLabels,
    /// Operating band `(lo, hi)` on x, drawn as two vertical lines.
    pub band: Option<(f64, f64)>,
    /// A marked point.
    pub marked: Option<MarkedPoint>,
    /// Points `(x, y)` of region boundaries, overlaid as small dots.
    pub boundary: Vec<(f64, f64)>,
    /// Outlined rectangles, each with a legend entry.
    pub rects: Vec<Rect>,
}

impl MapPlot {
    /// A map without band, marked point, boundary points or rectangles.
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
        x: Vec<f64>,
        y: Vec<f64>,
        labels: impl Into<GridLabels>,
    ) -> Self {
        MapPlot {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            x,
            y,
            labels: labels.into(),
            band: None,
            marked: None,
            boundary: Vec::new(),
            rects: Vec::new(),
        }
    }
}

/// The labels of a grid's points in order, each distinct label stored once.
///
/// A map of 501 × 801 points has a handful of distinct states; the points hold the number of
/// their label, so building, checking and colouring a map costs no string per point.
///
/// Two are equal when their points have the same labels, however the labels are stored.
#[derive(Clone, Default)]
pub struct GridLabels {
    /// The distinct labels in order of first appearance (after [`GridLabels::set`], possibly
    /// some no point uses).
    names: Vec<String>,
    /// The number of each point's label in `names`.
    ids: Vec<u32>,
    /// `names` by label, for [`GridLabels::push`].
    index: std::collections::HashMap<String, u32>,
}

impl GridLabels {
    /// No labels, room for `n` points.
    pub fn with_capacity(n: usize) -> Self {
        GridLabels {
            ids: Vec::with_capacity(n),
            ..GridLabels::default()
        }
    }

    /// The number of `label` in the distinct labels, added if new.
    fn id_of(&mut self, label: &str) -> u32 {
        // Neighbouring points mostly share their label.
        if let Some(&last) = self.ids.last() {
            if self.names[last as usize] == label {
                return last;
            }
        }
        if let Some(&k) = self.index.get(label) {
            return k;
        }
        // More distinct labels than points a Vec can hold would be needed to overflow.
        let k = u32::try_from(self.names.len()).expect("fewer than 2³² distinct labels");
        self.names.push(label.to_string());
        self.index.insert(label.to_string(), k);
        k
    }

    /// Append the label of the next point.
    pub fn push(&mut self, label: &str) {
        let k = self.id_of(label);
        self.ids.push(k);
    }

    /// Replace the label of point `i`; `false` (and no change) if there is no point `i`.
    pub fn set(&mut self, i: usize, label: &str) -> bool {
        if i >= self.ids.len() {
            return false;
        }
        self.ids[i] = self.id_of(label);
        true
    }

    /// Remove the last point's label.
    pub fn pop(&mut self) -> Option<&str> {
        let k = self.ids.pop()?;
        Some(&self.names[k as usize])
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.ids.len()
    }

    /// No points.
    pub fn is_empty(&self) -> bool {
        self.ids.is_empty()
    }

    /// The label of point `i`.
    pub fn get(&self, i: usize) -> Option<&str> {
        self.ids.get(i).map(|&k| self.names[k as usize].as_str())
    }

    /// The labels of the points in order.
    pub fn iter(&self) -> GridLabelsIter<'_> {
        GridLabelsIter {
            names: &self.names,
            ids: self.ids.iter(),
        }
    }

    /// The distinct labels (indexed by [`GridLabels::ids`]).
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The number of each point's label in [`GridLabels::names`].
    pub fn ids(&self) -> &[u32] {
        &self.ids
    }
}

impl PartialEq for GridLabels {
    fn eq(&self, other: &Self) -> bool {
        self.len() == other.len() && self.iter().eq(other.iter())
    }
}

impl std::fmt::Debug for GridLabels {
    /// The labels of the points, in order.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list().entries(self.iter()).finish()
    }
}

impl<S: AsRef<str>> FromIterator<S> for GridLabels {
    fn from_iter<I: IntoIterator<Item = S>>(iter: I) -> Self {
        let iter = iter.into_iter();
        let mut g = GridLabels::with_capacity(iter.size_hint().0);
        for l in iter {
            g.push(l.as_ref());
        }
        g
    }
}

impl From<Vec<String>> for GridLabels {
    fn from(v: Vec<String>) -> Self {
        v.into_iter().collect()
    }
}

/// The labels of a [`GridLabels`]' points in order.
#[derive(Debug, Clone)]
pub struct GridLabelsIter<'a> {
    names: &'a [String],
    ids: std::slice::Iter<'a, u32>,
}

impl<'a> Iterator for GridLabelsIter<'a> {
    type Item = &'a str;
    fn next(&mut self) -> Option<&'a str> {
        self.ids.next().map(|&k| self.names[k as usize].as_str())
    }
    fn size_hint(&self) -> (usize, Option<usize>) {
        self.ids.size_hint()
    }
}

impl<'a> IntoIterator for &'a GridLabels {
    type Item = &'a str;
    type IntoIter = GridLabelsIter<'a>;
    fn into_iter(self) -> Self::IntoIter {
        self.iter()
    }
}

/// Input of [`heatmap_plot`]: a continuous value at every point of a parameter grid.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct HeatmapPlot {
    /// Title above the chart (may be empty).
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// x grid values, strictly increasing (at least one).
    pub x: Vec<f64>,
    /// y grid values, strictly increasing (at least one).
    pub y: Vec<f64>,
    /// Value of every grid point, row-major: `values[j * x.len() + i]` is the point
    /// `(x[i], y[j])`; `None` marks a missing or failed point (grey, legend entry "n/a").
    /// Length `x.len() * y.len()`; the present values finite.
    pub values: Vec<Option<f64>>,
    /// Title of the colour bar (the quantity and its unit).
    pub value_label: String,
    /// Points marked with a text, each with a legend entry.
    pub marked: Vec<MarkedPoint>,
}

// ---------------------------------------------------------------------------------------------
// Scatter
// ---------------------------------------------------------------------------------------------

/// One design of a [`ScatterPlot`].
#[derive(Debug, Clone, PartialEq)]
pub struct ScatterPoint {
    /// x coordinate.
    pub x: f64,
    /// y coordinate.
    pub y: f64,
    /// Text written beside a highlighted point, e.g. the case id (unused otherwise).
    pub label: String,
    /// Drawn larger in [`FRONT_COLOUR`], labelled, and joined to the other highlighted points in
    /// order of x (the non-dominated designs).
    pub highlighted: bool,
}

/// Input of [`scatter_plot`]: designs in the plane of two objectives.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ScatterPlot {
    /// Title above the chart (may be empty).
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// All designs; at least one.
    pub points: Vec<ScatterPoint>,
    /// Legend text of the highlighted points, e.g. `"non-dominated"`.
    pub front_label: String,
}

// ---------------------------------------------------------------------------------------------
// Entry points
// ---------------------------------------------------------------------------------------------

/// Render a frequency-response plot as `(png, svg)` of `width` × `height` pixels.
///
/// λ amplitude against Ω, solid where stable and dashed where unstable ([`stability_runs`]);
/// λmax and λmin thinner in another colour, also solid/dashed; overlays thin, dashed and muted;
/// folds as red triangles; impact regions and the operating band shaded; ±b as grey lines;
/// legend on the right.
pub fn sweep_plot(p: &SweepPlot, width: u32, height: u32) -> Result<(Vec<u8>, String), PlotError> {
    render::both(&sweep::Sweep::new(p)?, width, height)
}

/// [`sweep_plot`], PNG only.
pub fn sweep_png(p: &SweepPlot, width: u32, height: u32) -> Result<Vec<u8>, PlotError> {
    render::png(&sweep::Sweep::new(p)?, width, height)
}

/// [`sweep_plot`], SVG only.
pub fn sweep_svg(p: &SweepPlot, width: u32, height: u32) -> Result<String, PlotError> {
    render::svg(&sweep::Sweep::new(p)?, width, height)
}

/// Render a parameter-plane map as `(png, svg)` of `width` × `height` pixels.
///
/// Every grid point is a cell with edges halfway between neighbouring grid values (the outer
/// cells as wide as their inner neighbour; a single grid value v spans v ± 10 %, or ± 1 for
/// v = 0), coloured by [`map_colours`]. Equal horizontal runs of a row are merged into one
/// rectangle, and identical runs of consecutive rows are merged further; the legend lists every
/// label present, then the band, marked point, boundary and rectangles.
pub fn map_plot(m: &MapPlot, width: u32, height: u32) -> Result<(Vec<u8>, String), PlotError> {
    render::both(&map::Map::new(m)?, width, height)
}

/// [`map_plot`], PNG only.
pub fn map_png(m: &MapPlot, width: u32, height: u32) -> Result<Vec<u8>, PlotError> {
    render::png(&map::Map::new(m)?, width, height)
}

/// [`map_plot`], SVG only.
pub fn map_svg(m: &MapPlot, width: u32, height: u32) -> Result<String, PlotError> {
    render::svg(&map::Map::new(m)?, width, height)
}

/// Render a heatmap as `(png, svg)` of `width` × `height` pixels.
///
/// Cells as in [`map_plot`], coloured by [`heatmap_colour`] from the smallest present value
/// (dark violet) to the largest (yellow); constant values take the middle colour. Missing
/// values are [`MISSING_COLOUR`] with the legend entry "n/a". The side panel holds the legend
/// and a colour bar titled `value_label` with numbered ticks.
pub fn heatmap_plot(
    p: &HeatmapPlot,
    width: u32,
    height: u32,
) -> Result<(Vec<u8>, String), PlotError> {
    render::both(&heatmap::Heatmap::new(p)?, width, height)
}

/// Render a scatter of designs as `(png, svg)` of `width` × `height` pixels.
///
/// Every point a small circle in [`DESIGN_COLOUR`] (legend "designs"); the highlighted ones
/// larger in [`FRONT_COLOUR`], joined in order of x by a line and labelled with their `label`
/// (legend `front_label`).
pub fn scatter_plot(
    p: &ScatterPlot,
    width: u32,
    height: u32,
) -> Result<(Vec<u8>, String), PlotError> {
    render::both(&scatter::Scatter::new(p)?, width, height)
}
