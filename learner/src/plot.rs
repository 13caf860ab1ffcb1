//! What the learner's charts share (a run's plots, the experiments' figures, the gridworld
//! study's): the palette, an x–y chart with its axes and labels, and the legend.

use lnt_evaluator::font::FONT;
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use std::ops::Range;

/// The colours of a chart's lines, in order (matplotlib's first eight).
pub const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
];

/// A plotters error as the message the learner's figures report.
pub fn err(e: impl std::fmt::Display) -> String {
    e.to_string()
}

/// The sizes of a chart's text and margins, in pixels.
#[derive(Clone, Copy)]
pub struct Style {
    pub caption: u32,
    pub margin: u32,
    pub x_label_area: u32,
    pub y_label_area: u32,
    pub labels: u32,
}

/// A chart on its own page.
pub const PAGE: Style = Style {
    caption: 18,
    margin: 14,
    x_label_area: 40,
    y_label_area: 60,
    labels: 13,
};
/// A chart that is one panel of a figure.
pub const PANEL: Style = Style {
    caption: 16,
    margin: 10,
    x_label_area: 36,
    y_label_area: 56,
    labels: 12,
};

/// What a chart shows: its caption, its axes' ranges and their names.
pub struct Axes<'a> {
    pub caption: &'a str,
    pub x: Range<f64>,
    pub y: Range<f64>,
    pub x_desc: &'a str,
    pub y_desc: &'a str,
    /// Five x labels in thousands ("20k"), for an env-steps axis.
    pub x_in_thousands: bool,
}

pub type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// An x–y chart on `area` with its caption, mesh and axis labels drawn.
pub fn chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    axes: Axes,
    style: Style,
) -> Result<Chart<'a, DB>, String> {
    let mut chart = ChartBuilder::on(area)
        .caption(axes.caption, (FONT, style.caption))
        .margin(style.margin)
        .x_label_area_size(style.x_label_area)
        .y_label_area_size(style.y_label_area)
        .build_cartesian_2d(axes.x, axes.y)
        .map_err(err)?;
    let thousands = |x: &f64| format!("{}k", (x / 1000.0).round());
    let mut mesh = chart.configure_mesh();
    mesh.x_desc(axes.x_desc)
        .y_desc(axes.y_desc)
        .label_style((FONT, style.labels));
    if axes.x_in_thousands {
        mesh.x_labels(5).x_label_formatter(&thousands);
    }
    mesh.draw().map_err(err)?;
    Ok(chart)
}

/// A legend entry's key: a short line of `color`, `len` pixels long.
pub fn key(color: RGBColor, len: i32) -> impl Fn((i32, i32)) -> PathElement<(i32, i32)> {
    move |(x, y)| PathElement::new(vec![(x, y), (x + len, y)], color.stroke_width(2))
}

/// Draws the legend of the series labelled so far: framed, on a light background, at `position`
/// (plotters' own choice where `None`).
pub fn legend<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    position: Option<SeriesLabelPosition>,
    font: u32,
) -> Result<(), String> {
    let mut labels = chart.configure_series_labels();
    if let Some(p) = position {
        labels.position(p);
    }
    labels
        .label_font((FONT, font))
        .border_style(BLACK)
        .background_style(WHITE.mix(0.8))
        .draw()
        .map_err(err)
}
