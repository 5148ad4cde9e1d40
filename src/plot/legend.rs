//! The side panel: page layout (title, chart, legend) and the legend box of every chart.

use plotters::element::{
    Circle, Cross, DashedPathElement, PathElement, Rectangle, Text, TriangleMarker,
};
use plotters::prelude::DrawingBackend;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{Color, RGBAColor, RGBColor, TextStyle, BLACK, WHITE};

use super::error::OrRender;
use super::render::Area;
use super::theme::{line_style, Theme};
use super::PlotError;

/// How a legend entry is drawn. Sizes are base pixels ([`Theme::px`]).
pub(super) enum Symbol {
    /// Text only (a heading).
    Heading,
    /// Filled square.
    Swatch(RGBAColor),
    /// Square outline (an outlined rectangle of the chart).
    Outline(RGBColor),
    /// Short line, solid or dashed.
    Line {
        colour: RGBAColor,
        width: f64,
        dashed: bool,
    },
    /// Fold marker.
    Triangle(RGBColor),
    /// Filled dot, alone or on a line of `line` base pixels.
    Dot {
        colour: RGBColor,
        radius: f64,
        line: Option<f64>,
    },
    /// Marked-point symbol (circle with cross).
    Mark,
    /// Short vertical line (band edge).
    VLine { colour: RGBColor, width: f64 },
}

pub(super) struct LegendEntry {
    pub(super) label: String,
    pub(super) symbol: Symbol,
}

impl LegendEntry {
    pub(super) fn new(label: impl Into<String>, symbol: Symbol) -> Self {
        LegendEntry {
            label: label.into(),
            symbol,
        }
    }
}

/// Width of the symbol column of the legend.
pub(super) const SYMBOL_W: f64 = 30.0;

/// Width of the side panel for the legend labels and `extra` texts (capped at 45 % of the image).
fn side_width<DB: DrawingBackend>(
    root: &Area<DB>,
    entries: &[LegendEntry],
    extra: &[String],
    th: &Theme,
) -> Result<u32, PlotError> {
    let font = th.legend();
    let mut text_w = 0u32;
    for text in entries.iter().map(|e| &e.label).chain(extra) {
        let (w, _) = root.estimate_text_size(text, &font).or_render()?;
        text_w = text_w.max(w);
    }
    let total = th.px(SYMBOL_W) + th.px(40.0) + text_w;
    let (width, _) = root.dim_in_pixel();
    Ok(total.min(width * 45 / 100))
}

/// Fill white, write the title (if any), then split into (chart area, side panel) with room in
/// the panel for the legend `entries` and the `extra` texts.
pub(super) fn layout<DB: DrawingBackend>(
    root: &Area<DB>,
    title: &str,
    entries: &[LegendEntry],
    extra: &[String],
    th: &Theme,
) -> Result<(Area<DB>, Area<DB>), PlotError> {
    root.fill(&WHITE).or_render()?;
    let body = if title.trim().is_empty() {
        root.clone()
    } else {
        root.titled(title, fitted_title(root, title, th)?)
            .or_render()?
    };
    let side_w = side_width(root, entries, extra, th)?;
    let (w, _) = body.dim_in_pixel();
    Ok(body.split_horizontally(w.saturating_sub(side_w)))
}

/// The title font, made smaller (down to 60 %) when the title is wider than the picture, so that
/// long titles (a model's whole parameter list) are not cut off.
fn fitted_title<DB: DrawingBackend>(
    root: &Area<DB>,
    title: &str,
    th: &Theme,
) -> Result<TextStyle<'static>, PlotError> {
    let (w, _) = root.dim_in_pixel();
    let room = w.saturating_sub(2 * th.margin()).max(1) as f64;
    let (tw, _) = root.estimate_text_size(title, &th.title()).or_render()?;
    let scale = (room / tw.max(1) as f64).clamp(0.6, 1.0);
    Ok(th.scaled_title(scale))
}

/// Draw the legend entries in a box at the top of `area`; entries that do not fit are summarised
/// as "… n more". Returns the first pixel row below the box.
pub(super) fn draw_legend<DB: DrawingBackend>(
    area: &Area<DB>,
    entries: &[LegendEntry],
    th: &Theme,
) -> Result<i32, PlotError> {
    let top = th.margin() as i32;
    if entries.is_empty() {
        return Ok(top);
    }
    let (w, h) = area.dim_in_pixel();
    let (w, h) = (w as i32, h as i32);
    let row = th.off(24.0);
    let pad = th.off(8.0);
    let fit = ((h - top - 3 * pad) / row).max(1) as usize;
    let (shown, more) = if entries.len() > fit {
        (fit.saturating_sub(1), entries.len() + 1 - fit)
    } else {
        (entries.len(), 0)
    };
    let rows = shown + usize::from(more > 0);
    let (x0, x1) = (pad, w - pad);
    let (y0, y1) = (top, top + pad + rows as i32 * row + pad / 2);
    area.draw(&Rectangle::new([(x0, y0), (x1, y1)], WHITE.filled()))
        .or_render()?;
    area.draw(&Rectangle::new(
        [(x0, y0), (x1, y1)],
        line_style(RGBColor(150, 150, 150).to_rgba(), 1),
    ))
    .or_render()?;
    let font = th.legend().pos(Pos::new(HPos::Left, VPos::Center));
    let sx0 = x0 + pad;
    let sx1 = sx0 + th.off(SYMBOL_W);
    for (k, e) in entries.iter().take(shown).enumerate() {
        let yc = y0 + pad + k as i32 * row + row / 2;
        let text_x = match e.symbol {
            Symbol::Heading => sx0,
            _ => sx1 + pad,
        };
        draw_symbol(area, &e.symbol, (sx0, sx1), yc, th)?;
        area.draw(&Text::new(e.label.clone(), (text_x, yc), font.clone()))
            .or_render()?;
    }
    if more > 0 {
        let yc = y0 + pad + shown as i32 * row + row / 2;
        area.draw(&Text::new(format!("… {more} more"), (sx0, yc), font))
            .or_render()?;
    }
    Ok(y1)
}

/// Draw one legend symbol between the pixel columns `sx0..sx1`, centred on row `yc`.
fn draw_symbol<DB: DrawingBackend>(
    area: &Area<DB>,
    symbol: &Symbol,
    (sx0, sx1): (i32, i32),
    yc: i32,
    th: &Theme,
) -> Result<(), PlotError> {
    let half = th.off(6.0);
    let centre = ((sx0 + sx1) / 2, yc);
    let square = [(sx0 + 2, yc - half), (sx1 - 2, yc + half)];
    match symbol {
        Symbol::Heading => {}
        Symbol::Swatch(c) => {
            area.draw(&Rectangle::new(square, c.filled())).or_render()?;
            area.draw(&Rectangle::new(
                square,
                line_style(RGBColor(90, 90, 90).to_rgba(), 1),
            ))
            .or_render()?;
        }
        Symbol::Outline(c) => {
            let style = line_style(c.to_rgba(), th.px(2.0));
            area.draw(&Rectangle::new(square, style)).or_render()?;
        }
        Symbol::Line {
            colour,
            width,
            dashed,
        } => legend_line(area, *colour, th.px(*width), *dashed, (sx0, sx1), yc, th)?,
        Symbol::Triangle(c) => {
            area.draw(&TriangleMarker::new(centre, th.px(7.0) + 2, BLACK.filled()))
                .or_render()?;
            area.draw(&TriangleMarker::new(centre, th.px(7.0), c.filled()))
                .or_render()?;
        }
        Symbol::Dot {
            colour,
            radius,
            line,
        } => {
            if let Some(width) = line {
                let (c, w) = (colour.to_rgba(), th.px(*width));
                legend_line(area, c, w, false, (sx0, sx1), yc, th)?;
            }
            area.draw(&Circle::new(centre, th.px(*radius), colour.filled()))
                .or_render()?;
        }
        Symbol::Mark => {
            let style = line_style(BLACK.to_rgba(), th.px(2.0));
            area.draw(&Circle::new(centre, th.px(6.0), style))
                .or_render()?;
            area.draw(&Cross::new(centre, th.px(6.0), style))
                .or_render()?;
        }
        Symbol::VLine { colour, width } => {
            area.draw(&PathElement::new(
                vec![(centre.0, yc - half - 2), (centre.0, yc + half + 2)],
                line_style(colour.to_rgba(), th.px(*width)),
            ))
            .or_render()?;
        }
    }
    Ok(())
}

/// A horizontal legend line across the symbol column.
fn legend_line<DB: DrawingBackend>(
    area: &Area<DB>,
    colour: RGBAColor,
    width: u32,
    dashed: bool,
    (sx0, sx1): (i32, i32),
    yc: i32,
    th: &Theme,
) -> Result<(), PlotError> {
    let style = line_style(colour, width);
    let path = vec![(sx0, yc), (sx1, yc)];
    if dashed {
        area.draw(&DashedPathElement::new(path, th.px(6.0), th.px(4.0), style))
            .or_render()
    } else {
        area.draw(&PathElement::new(path, style)).or_render()
    }
}
