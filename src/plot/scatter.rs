//! The scatter of designs with the non-dominated ones highlighted.

use plotters::element::{Circle, EmptyElement, Text};
use plotters::prelude::DrawingBackend;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{Color, WHITE};

use super::axes::{frame, Frame, Span};
use super::check;
use super::error::OrRender;
use super::legend::{draw_legend, LegendEntry, Symbol};
use super::render::{Area, Draw};
use super::shapes::{curve, Stroke};
use super::theme::{rgb, Theme};
use super::{PlotError, ScatterPlot, DESIGN_COLOUR, FRONT_COLOUR};

/// Radii (base pixels) of ordinary and highlighted points, width of the line joining the latter.
const DESIGN_R: f64 = 3.0;
const FRONT_R: f64 = 6.0;
const FRONT_LINE: f64 = 2.0;

/// A validated scatter plot with its ranges.
pub(super) struct Scatter<'a> {
    p: &'a ScatterPlot,
    x: (f64, f64),
    y: (f64, f64),
    /// Indices of the highlighted points in order of x.
    front: Vec<usize>,
}

impl<'a> Scatter<'a> {
    pub(super) fn new(p: &'a ScatterPlot) -> Result<Self, PlotError> {
        check::not_empty("points", p.points.len())?;
        let (mut xs, mut ys) = (Span::new(), Span::new());
        for (i, q) in p.points.iter().enumerate() {
            check::point(|| format!("points[{i}]"), q.x, q.y)?;
            xs.add(q.x);
            ys.add(q.y);
        }
        let mut front: Vec<usize> = (0..p.points.len())
            .filter(|&i| p.points[i].highlighted)
            .collect();
        if !front.is_empty() {
            check::label(|| "front_label".into(), &p.front_label)?;
        }
        front.sort_by(|&a, &b| p.points[a].x.total_cmp(&p.points[b].x));
        Ok(Scatter {
            p,
            x: xs.padded(0.05, "x range")?,
            y: ys.padded(0.05, "y range")?,
            front,
        })
    }

    fn legend(&self) -> Vec<LegendEntry> {
        let mut e = vec![LegendEntry::new(
            "designs",
            Symbol::Dot {
                colour: rgb(DESIGN_COLOUR),
                radius: DESIGN_R,
                line: None,
            },
        )];
        if !self.front.is_empty() {
            let symbol = Symbol::Dot {
                colour: rgb(FRONT_COLOUR),
                radius: FRONT_R,
                line: Some(FRONT_LINE),
            };
            e.push(LegendEntry::new(self.p.front_label.clone(), symbol));
        }
        e
    }
}

impl Draw for Scatter<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &Area<DB>) -> Result<(), PlotError> {
        let th = Theme::of(root);
        let entries = self.legend();
        let (mut chart, side) = frame(
            root,
            &Frame {
                title: &self.p.title,
                x_label: &self.p.x_label,
                y_label: &self.p.y_label,
                x: self.x,
                y: self.y,
                grid: true,
                legend: &entries,
                side_texts: &[],
            },
            &th,
        )?;
        let points = &self.p.points;
        let design = rgb(DESIGN_COLOUR).filled();
        let r = th.px(DESIGN_R);
        chart
            .draw_series(points.iter().map(|q| Circle::new((q.x, q.y), r, design)))
            .or_render()?;
        if !self.front.is_empty() {
            let pts = self
                .front
                .iter()
                .map(|&i| (points[i].x, points[i].y))
                .collect();
            let pen = (rgb(FRONT_COLOUR), th.px(FRONT_LINE));
            curve(&mut chart, pts, pen, Stroke::Solid, &th)?;
        }
        let r = th.off(FRONT_R);
        // Labels extend away from the nearer side edge, so that none is cut off by the frame.
        let right = th.font(12.5).pos(Pos::new(HPos::Left, VPos::Bottom));
        let left = th.font(12.5).pos(Pos::new(HPos::Right, VPos::Bottom));
        let mid = 0.5 * (self.x.0 + self.x.1);
        chart
            .draw_series(self.front.iter().map(|&i| {
                let q = &points[i];
                let (font, dx) = if q.x > mid {
                    (left.clone(), -(r + 2))
                } else {
                    (right.clone(), r + 2)
                };
                EmptyElement::at((q.x, q.y))
                    + Circle::new((0, 0), r + 1, WHITE.filled())
                    + Circle::new((0, 0), r, rgb(FRONT_COLOUR).filled())
                    + Text::new(q.label.clone(), (dx, -r), font)
            }))
            .or_render()?;
        draw_legend(&side, &entries, &th)?;
        Ok(())
    }
}
