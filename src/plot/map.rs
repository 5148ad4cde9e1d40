//! The categorical parameter-plane map.

use std::collections::BTreeSet;

use plotters::element::Circle;
use plotters::prelude::{DrawingBackend, LineSeries};
use plotters::style::{Color, RGBColor, BLACK, WHITE};

use super::axes::{frame, Chart2d, Frame};
use super::cells::{check_grid, Cells};
use super::check;
use super::error::OrRender;
use super::legend::{draw_legend, LegendEntry, Symbol};
use super::render::{Area, Draw};
use super::shapes::{inside, mark, outline};
use super::theme::{categorical, cycle, line_style, rgb, Theme};
use super::{
    MapPlot, PlotError, NO_STABLE_STATE, NO_STABLE_STATE_COLOUR, RECT_COLOURS, SAFE_LABEL,
    SAFE_STATE, SAFE_STATE_COLOUR,
};

/// Outline width (base pixels) of the rectangles.
const RECT_WIDTH: f64 = 2.0;

/// The colour of every distinct label of a map, in sorted label order (the legend order).
///
/// [`SAFE_STATE`] and [`SAFE_LABEL`] are always [`SAFE_STATE_COLOUR`] (light green) and
/// [`NO_STABLE_STATE`] always [`NO_STABLE_STATE_COLOUR`] (grey). Every other label has a colour
/// of its own, the same in every picture whatever other labels it shares it with: the
/// [`COMMON_LABELS`] take the categorical palette in their order (the commonest the most
/// distinct colours), any other label the colour its name hashes to beyond them; where two
/// labels of one picture meet on one colour, the later in sorted order takes the next free one.
pub fn map_colours<'a, S>(labels: impl IntoIterator<Item = &'a S>) -> Vec<(String, [u8; 3])>
where
    S: AsRef<str> + ?Sized + 'a,
{
    let distinct: BTreeSet<&str> = labels.into_iter().map(AsRef::as_ref).collect();
    let mut taken = BTreeSet::new();
    distinct
        .into_iter()
        .map(|label| {
            let colour = match label {
                SAFE_STATE | SAFE_LABEL => SAFE_STATE_COLOUR,
                NO_STABLE_STATE => NO_STABLE_STATE_COLOUR,
                _ => {
                    let mut k = colour_number(label);
                    while !taken.insert(k) {
                        k += 1;
                    }
                    categorical(k)
                }
            };
            (label.to_string(), colour)
        })
        .collect()
}

/// The `n/I` states met most often in maps and charts, commonest first, and the charts'
/// `1/0, margin` (a margin violated in a `1/0` band: yellow, the palette's caution colour, not
/// a green beside `safe`): each keeps the palette colour of its position in every picture.
pub const COMMON_LABELS: [&str; 10] = [
    "1/1",
    "2/0-1",
    "2/1",
    "1/2",
    "1/0, margin",
    "2/0-2",
    "2/1-2",
    "2/0",
    "1/F",
    "3/0-1",
];

/// The preferred colour number of a label: its place in [`COMMON_LABELS`], else a number
/// beyond them from the FNV-1a hash of its name (a fixed function, so the same in every run
/// and picture).
fn colour_number(label: &str) -> usize {
    if let Some(k) = COMMON_LABELS.iter().position(|&c| c == label) {
        return k;
    }
    let h = label.bytes().fold(0xcbf2_9ce4_8422_2325_u64, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    });
    COMMON_LABELS.len() + (h % 64) as usize
}

/// A validated map with its cells.
pub(super) struct Map<'a> {
    m: &'a MapPlot,
    colours: Vec<(String, [u8; 3])>,
    cells: Cells,
}

impl<'a> Map<'a> {
    pub(super) fn new(m: &'a MapPlot) -> Result<Self, PlotError> {
        check_grid(&m.x, &m.y, m.labels.len(), "labels")?;
        // Each distinct label is checked once; a bad one is named by its first point.
        let names = m.labels.names();
        let mut first: Vec<Option<usize>> = vec![None; names.len()];
        for (i, &k) in m.labels.ids().iter().enumerate() {
            first[k as usize].get_or_insert(i);
        }
        let mut used: Vec<(usize, &str)> = first
            .iter()
            .zip(names)
            .filter_map(|(i, l)| i.map(|i| (i, l.as_str())))
            .collect();
        used.sort_unstable();
        for &(i, l) in &used {
            check::label(|| format!("labels[{i}]"), l)?;
        }
        check::band(m.band)?;
        if let Some(mk) = &m.marked {
            check::point(|| "marked".into(), mk.x, mk.y)?;
        }
        for (i, &(x, y)) in m.boundary.iter().enumerate() {
            check::point(|| format!("boundary[{i}]"), x, y)?;
        }
        for (i, r) in m.rects.iter().enumerate() {
            check::interval(&format!("rects[{i}].x"), ("lo", "hi"), r.x.0, r.x.1)?;
            check::interval(&format!("rects[{i}].y"), ("lo", "hi"), r.y.0, r.y.1)?;
            check::label(|| format!("rects[{i}].label"), &r.label)?;
        }
        let colours = map_colours(used.iter().map(|&(_, l)| l));
        // The colour number of each distinct label, then of each point.
        let colour_of: Vec<usize> = names
            .iter()
            .map(|l| {
                colours
                    .binary_search_by(|(c, _)| c.as_str().cmp(l.as_str()))
                    .unwrap_or(0)
            })
            .collect();
        let ids: Vec<usize> = m
            .labels
            .ids()
            .iter()
            .map(|&k| colour_of[k as usize])
            .collect();
        let fills: Vec<RGBColor> = colours.iter().map(|(_, c)| rgb(*c)).collect();
        let cells = Cells::new(&m.x, &m.y, &ids, &fills)?;
        Ok(Map { m, colours, cells })
    }

    fn legend(&self) -> Vec<LegendEntry> {
        let m = self.m;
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
                    width: 2.0,
                },
            ));
        }
        if let Some(mk) = &m.marked {
            e.push(LegendEntry::new(mk.text.clone(), Symbol::Mark));
        }
        if !m.boundary.is_empty() {
            let dot = Symbol::Dot {
                colour: BLACK,
                radius: 2.0,
                line: None,
            };
            e.push(LegendEntry::new("boundary", dot));
        }
        for (k, r) in m.rects.iter().enumerate() {
            let c = cycle(&RECT_COLOURS, k);
            e.push(LegendEntry::new(r.label.clone(), Symbol::Outline(c)));
        }
        e
    }

    /// Boundary dots, then the band edges (black on a white halo), then the rectangles.
    fn draw_overlays<DB: DrawingBackend>(
        &self,
        chart: &mut Chart2d<'_, DB>,
        th: &Theme,
    ) -> Result<(), PlotError> {
        let m = self.m;
        let r = th.px(1.0).max(1);
        let dots: Vec<Circle<(f64, f64), u32>> = m
            .boundary
            .iter()
            .filter(|&&(x, y)| inside(chart, x, y))
            .map(|&(x, y)| Circle::new((x, y), r, RGBColor(40, 40, 40).filled()))
            .collect();
        chart.draw_series(dots).or_render()?;
        if let Some((lo, hi)) = m.band {
            let (y0, y1) = self.cells.y_range();
            let lw = th.px(2.0);
            let edges: Vec<f64> = [lo, hi]
                .into_iter()
                .filter(|&x| inside(chart, x, y0))
                .collect();
            for x in edges {
                for (colour, width) in [(WHITE, lw + 2), (BLACK, lw)] {
                    let style = line_style(colour.to_rgba(), width);
                    chart
                        .draw_series(LineSeries::new([(x, y0), (x, y1)], style))
                        .or_render()?;
                }
            }
        }
        for (k, rect) in m.rects.iter().enumerate() {
            let c = cycle(&RECT_COLOURS, k);
            outline(chart, (rect.x, rect.y), c, th.px(RECT_WIDTH))?;
        }
        Ok(())
    }
}

impl Draw for Map<'_> {
    const CELLS: bool = true;

    fn draw<DB: DrawingBackend>(&self, root: &Area<DB>) -> Result<(), PlotError> {
        let th = Theme::of(root);
        let entries = self.legend();
        let (mut chart, side) = frame(
            root,
            &Frame {
                title: &self.m.title,
                x_label: &self.m.x_label,
                y_label: &self.m.y_label,
                x: self.cells.x_range(),
                y: self.cells.y_range(),
                grid: false,
                legend: &entries,
                side_texts: &[],
            },
            &th,
        )?;
        self.cells.draw(&mut chart)?;
        self.draw_overlays(&mut chart, &th)?;
        if let Some(mk) = &self.m.marked {
            mark(&mut chart, mk, &th)?;
        }
        draw_legend(&side, &entries, &th)?;
        Ok(())
    }
}
