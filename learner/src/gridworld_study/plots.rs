//! The study's figures: `early_aborts.png` (where aborts happened, as Fig. 1–2) and `q_min.png`
//! (hard resets and steps to solve against `Q_min`, one line per abort rule, as Fig. 3 and 11).

use super::summary::{Entry, Summary};
use crate::plot::{self, Axes, PAGE, PALETTE, Style, err};
use lnt_controller::AbortRule;
use lnt_envs::grid_layout::{Cell, GridLayout};
use lnt_evaluator::font::{FONT, ensure_font};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;

const CELL: i32 = 40;

fn rule_color(rule: AbortRule) -> RGBColor {
    match rule {
        AbortRule::Max => PALETTE[0],
        AbortRule::Mean => PALETTE[2],
        AbortRule::Min => PALETTE[1],
        AbortRule::None => RGBColor(60, 60, 60),
    }
}

fn heat(v: f64, vmax: f64) -> RGBColor {
    let t = if vmax > 0.0 {
        (v / vmax).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let lerp = |a: f64, b: f64| (a + (b - a) * t).round() as u8;
    RGBColor(lerp(255.0, 8.0), lerp(255.0, 69.0), lerp(255.0, 148.0))
}

/// Draws one heat-map panel per entry: rows are abort rules, columns `Q_min` values.
pub fn early_aborts(path: &Path, layout: &GridLayout, summary: &Summary) -> Result<(), String> {
    ensure_font()?;
    let rules: Vec<AbortRule> = summary.entries.iter().fold(Vec::new(), |mut v, e| {
        if !v.contains(&e.abort_rule) {
            v.push(e.abort_rule);
        }
        v
    });
    let cols = summary.entries.len().div_ceil(rules.len().max(1)).max(1);
    let (w, h) = (layout.width as i32, layout.height as i32);
    let (panel_w, panel_h) = (w * CELL + 24, h * CELL + 44);
    let header = 40;
    let size = (
        (panel_w * cols as i32) as u32,
        (panel_h * rules.len() as i32 + header) as u32,
    );
    let root = BitMapBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let title = format!(
        "Early aborts per cell, mean over {} seeds ({}; each panel on its own scale)",
        summary.seeds, summary.layout.name
    );
    root.draw(&Text::new(title, (12, 12), (FONT, 20).into_font()))
        .map_err(err)?;
    for (i, e) in summary.entries.iter().enumerate() {
        let row = rules.iter().position(|r| *r == e.abort_rule).unwrap_or(0) as i32;
        let col = summary.entries[..i]
            .iter()
            .filter(|o| o.abort_rule == e.abort_rule)
            .count() as i32;
        draw_panel(&root, layout, e, (col * panel_w + 12, header + row * panel_h))?;
    }
    root.present().map_err(err)
}

fn draw_panel<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    layout: &GridLayout,
    e: &Entry,
    (x0, y0): (i32, i32),
) -> Result<(), String> {
    let vmax = e
        .abort_counts_mean
        .iter()
        .flatten()
        .fold(0.0, |a: f64, &b| a.max(b));
    let label = format!("{}, Q_min = {} (darkest {vmax:.1})", e.abort_rule, e.q_min);
    root.draw(&Text::new(label, (x0, y0 + 4), (FONT, 16).into_font()))
        .map_err(err)?;
    let centered = Pos::new(HPos::Center, VPos::Center);
    for (i, cell) in layout.cells.iter().enumerate() {
        let (r, c) = layout.coords(i);
        let (cx, cy) = (x0 + c as i32 * CELL, y0 + 26 + r as i32 * CELL);
        let v = e
            .abort_counts_mean
            .get(r)
            .and_then(|row| row.get(c))
            .copied()
            .unwrap_or(0.0);
        let fill = if *cell == Cell::Wall {
            RGBColor(70, 70, 70)
        } else {
            heat(v, vmax)
        };
        let rect = [(cx, cy), (cx + CELL, cy + CELL)];
        root.draw(&Rectangle::new(rect, fill.filled())).map_err(err)?;
        root.draw(&Rectangle::new(rect, RGBColor(200, 200, 200).stroke_width(1)))
            .map_err(err)?;
        if cell.is_absorbing() {
            let inner = [(cx + 2, cy + 2), (cx + CELL - 2, cy + CELL - 2)];
            root.draw(&Rectangle::new(inner, RED.stroke_width(3)))
                .map_err(err)?;
        }
        let text_color = if v > 0.55 * vmax { WHITE } else { BLACK };
        let letter = match cell {
            Cell::Start | Cell::Goal | Cell::AbsorbingGoal | Cell::Absorbing => Some(cell.to_char()),
            _ => None,
        };
        if let Some(ch) = letter {
            let font = (FONT, 15).into_font().color(&text_color).pos(centered);
            root.draw(&Text::new(ch.to_string(), (cx + CELL / 2, cy + 12), font))
                .map_err(err)?;
        }
        if v > 0.0 && *cell != Cell::Wall {
            let font = (FONT, 12).into_font().color(&text_color).pos(centered);
            root.draw(&Text::new(format!("{v:.1}"), (cx + CELL / 2, cy + 28), font))
                .map_err(err)?;
        }
    }
    Ok(())
}

/// One line chart: its title, its y-axis label, and the value it draws of each entry.
type Panel = (String, &'static str, fn(&Entry) -> Option<f64>);

/// Hard resets, steps to solve, and the solved and reversible-goal fractions against `Q_min`, one
/// line per rule. A missing point means no seed of that entry solved the task (as in Fig. 11).
pub fn q_min(path: &Path, summary: &Summary) -> Result<(), String> {
    ensure_font()?;
    let root = BitMapBackend::new(path, (1100, 880)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let panels = root.split_evenly((2, 2));
    let n = summary.seeds;
    let charts: [Panel; 4] = [
        (format!("Median hard resets ({n} seeds)"), "hard resets", |e| {
            Some(e.hard_resets_median)
        }),
        (
            "Median env steps to solve (solved seeds)".into(),
            "env steps",
            |e| e.steps_to_solve_median,
        ),
        (format!("Fraction of {n} seeds solved"), "solved", |e| {
            Some(e.solved_fraction)
        }),
        (
            "Final greedy policy reaches a reversible goal".into(),
            "fraction of seeds",
            |e| Some(e.reversible_goal_fraction),
        ),
    ];
    for (area, (title, y_desc, value)) in panels.iter().zip(charts) {
        line_chart(area, &title, y_desc, summary, value)?;
    }
    root.present().map_err(err)
}

fn line_chart<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    y_desc: &str,
    summary: &Summary,
    value: fn(&Entry) -> Option<f64>,
) -> Result<(), String> {
    let qs = summary.entries.iter().map(|e| f64::from(e.q_min));
    let (qlo, qhi) = qs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), q| {
        (a.min(q), b.max(q))
    });
    let pad = ((qhi - qlo) * 0.05).max(0.01);
    let ymax = summary
        .entries
        .iter()
        .filter_map(value)
        .fold(0.0, f64::max)
        .max(1.0)
        * 1.1;
    let axes = Axes {
        caption: title,
        x: (qlo - pad)..(qhi + pad),
        y: 0.0..ymax,
        x_desc: "Q_min",
        y_desc,
        x_in_thousands: false,
    };
    let style = Style {
        margin: 12,
        y_label_area: 64,
        ..PAGE
    };
    let mut chart = plot::chart(area, axes, style)?;
    let mut rules: Vec<AbortRule> = Vec::new();
    for e in &summary.entries {
        if !rules.contains(&e.abort_rule) {
            rules.push(e.abort_rule);
        }
    }
    for rule in rules {
        let color = rule_color(rule);
        let mut pts: Vec<(f64, Option<f64>)> = summary
            .entries
            .iter()
            .filter(|e| e.abort_rule == rule)
            .map(|e| (f64::from(e.q_min), value(e)))
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        let present: Vec<(f64, f64)> = pts.iter().filter_map(|&(q, v)| v.map(|v| (q, v))).collect();
        for run in pts.split(|(_, v)| v.is_none()) {
            let seg: Vec<(f64, f64)> = run.iter().filter_map(|&(q, v)| v.map(|v| (q, v))).collect();
            chart
                .draw_series(LineSeries::new(seg, color.stroke_width(2)))
                .map_err(err)?;
        }
        chart
            .draw_series(present.iter().map(|&p| Circle::new(p, 4, color.filled())))
            .map_err(err)?
            .label(rule.name())
            .legend(plot::key(color, 20));
    }
    plot::legend(&mut chart, None, 14)
}
