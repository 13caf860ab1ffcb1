//! The experiments' figures, drawn like the paper's from the stored runs: per task, the mean over
//! seeds of each arm (its min–max spread shaded) against env steps, and for sweeps the final
//! values against the varied setting.

use super::aggregate::{Band, Stat, band, grid, rate_per_10k, stat};
use super::catalog::{Cell, Experiment, Figure};
use super::store::RunResult;
use crate::gridworld_study::plots as grid_plots;
use crate::plot::{self, Axes, PALETTE, err};
use lnt_evaluator::font::ensure_font;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// Grid points of a band.
const POINTS: usize = 60;
/// The size of one panel.
const PANEL_SIZE: (u32, u32) = (560, 340);

/// A cell with the stored runs of its seeds.
pub struct CellRuns<'a> {
    pub cell: &'a Cell,
    pub runs: Vec<&'a RunResult>,
}

/// What a panel plots of a run.
#[derive(Clone, Copy)]
enum Series {
    Eval,
    HardResets,
    /// Hard resets per 10k env steps, over tenths of the run.
    HardResetRate,
    EpisodeLength,
}

/// A run's cumulative hard resets against env steps, from (0, 0).
pub fn hard_reset_curve(r: &RunResult) -> Vec<(f64, f64)> {
    let Some((s, _)) = r.train() else { return vec![] };
    std::iter::once((0.0, 0.0))
        .chain(
            s.hard_reset_history
                .iter()
                .map(|p| (p.env_steps as f64, p.hard_resets as f64)),
        )
        .collect()
}

fn series(r: &RunResult, what: Series) -> Vec<(f64, f64)> {
    let Some((s, c)) = r.train() else { return vec![] };
    match what {
        Series::Eval => s.eval_history.iter().map(|&(x, y)| (x as f64, y)).collect(),
        Series::HardResets => hard_reset_curve(r),
        Series::HardResetRate => rate_per_10k(&hard_reset_curve(r), 10),
        // The last 50 episodes' mean where the run recorded it, else the mean so far.
        Series::EpisodeLength if !c.recent_forward_episode_length.is_empty() => c
            .env_steps
            .iter()
            .zip(&c.recent_forward_episode_length)
            .filter_map(|(&x, y)| Some((x as f64, (*y)?)))
            .collect(),
        Series::EpisodeLength => c
            .env_steps
            .iter()
            .zip(&c.forward_episode_length)
            .map(|(&x, &y)| (x as f64, y))
            .collect(),
    }
}

/// The band of `cell`'s seeds.
fn cell_band(c: &CellRuns, what: Series) -> Band {
    let s: Vec<Vec<(f64, f64)>> = c
        .runs
        .iter()
        .map(|r| series(r, what))
        .filter(|s| !s.is_empty())
        .collect();
    band(&s, &grid(&s, POINTS))
}

/// A final value of each seed of `cell` (the seeds whose runs have one).
pub fn seed_values(c: &CellRuns, f: impl Fn(&RunResult) -> Option<f64>) -> Vec<f64> {
    c.runs.iter().filter_map(|r| f(r)).collect()
}

/// The statistics of a final value over the seeds of `cell`.
pub fn finals(c: &CellRuns, f: impl Fn(&RunResult) -> Option<f64>) -> Option<Stat> {
    stat(&seed_values(c, f))
}

fn bands_panel(
    area: &DrawingArea<BitMapBackend, Shift>,
    title: &str,
    y_desc: &str,
    lines: &[(String, Band)],
) -> Result<(), String> {
    let xmax = lines
        .iter()
        .flat_map(|(_, b)| b.x.last().copied())
        .fold(1.0, f64::max);
    let ymax = lines
        .iter()
        .flat_map(|(_, b)| b.max.iter().copied())
        .fold(0.0, f64::max)
        .max(1e-3)
        * 1.1;
    let axes = Axes {
        caption: title,
        x: 0.0..xmax,
        y: 0.0..ymax,
        x_desc: "env steps",
        y_desc,
        x_in_thousands: true,
    };
    let mut chart = plot::chart(area, axes, plot::PANEL)?;
    for (i, (label, b)) in lines.iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        let mut outline: Vec<(f64, f64)> = b.x.iter().copied().zip(b.max.iter().copied()).collect();
        outline.extend(b.x.iter().copied().zip(b.min.iter().copied()).rev());
        if outline.len() > 2 {
            chart
                .draw_series(std::iter::once(Polygon::new(outline, color.mix(0.15))))
                .map_err(err)?;
        }
        chart
            .draw_series(LineSeries::new(
                b.x.iter().copied().zip(b.mean.iter().copied()),
                color.stroke_width(2),
            ))
            .map_err(err)?
            .label(label.as_str())
            .legend(plot::key(color, 18));
    }
    plot::legend(
        &mut chart,
        Some(SeriesLabelPosition::UpperLeft),
        plot::PANEL.labels,
    )
}

fn points_panel(
    area: &DrawingArea<BitMapBackend, Shift>,
    title: &str,
    x_desc: &str,
    y_desc: &str,
    points: &[(f64, Stat)],
) -> Result<(), String> {
    let xmax = points.iter().map(|p| p.0).fold(1.0, f64::max) * 1.1;
    let ymax = points.iter().map(|p| p.1.max).fold(0.0, f64::max).max(1e-3) * 1.15;
    let axes = Axes {
        caption: title,
        x: 0.0..xmax,
        y: 0.0..ymax,
        x_desc,
        y_desc,
        x_in_thousands: false,
    };
    let mut chart = plot::chart(area, axes, plot::PANEL)?;
    let color = PALETTE[0];
    chart
        .draw_series(
            points
                .iter()
                .map(|(x, s)| PathElement::new(vec![(*x, s.min), (*x, s.max)], color.stroke_width(2))),
        )
        .map_err(err)?;
    chart
        .draw_series(LineSeries::new(
            points.iter().map(|(x, s)| (*x, s.mean)),
            color.stroke_width(1),
        ))
        .map_err(err)?;
    chart
        .draw_series(
            points
                .iter()
                .map(|(x, s)| Circle::new((*x, s.mean), 4, color.filled())),
        )
        .map_err(err)?;
    Ok(())
}

/// The tasks of `cells`, in order of first appearance.
pub fn tasks<'a>(cells: &[CellRuns<'a>]) -> Vec<&'a str> {
    let mut t: Vec<&str> = Vec::new();
    for c in cells {
        if !t.contains(&c.cell.task) {
            t.push(c.cell.task);
        }
    }
    t
}

/// Writes the PNG at `path` again at the best compression: the figures are kept in the
/// repository, and plotters' encoder writes them about five times larger.
pub fn recompress(path: &Path) -> Result<(), String> {
    let file = std::fs::File::open(path).map_err(err)?;
    let mut reader = png::Decoder::new(std::io::BufReader::new(file))
        .read_info()
        .map_err(err)?;
    let mut pixels = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut pixels).map_err(err)?;
    pixels.truncate(info.buffer_size());
    let tmp = path.with_extension("png.tmp");
    {
        let out = std::io::BufWriter::new(std::fs::File::create(&tmp).map_err(err)?);
        let mut enc = png::Encoder::new(out, info.width, info.height);
        enc.set_color(info.color_type);
        enc.set_depth(info.bit_depth);
        enc.set_compression(png::Compression::Best);
        enc.set_adaptive_filter(png::AdaptiveFilterType::Adaptive);
        enc.write_header()
            .map_err(err)?
            .write_image_data(&pixels)
            .map_err(err)?;
    }
    std::fs::rename(&tmp, path).map_err(err)
}

/// Draws experiment `e`'s figure at `path` from its cells' stored runs.
pub fn draw(e: &Experiment, cells: &[CellRuns], path: &Path) -> Result<(), String> {
    draw_plain(e, cells, path)?;
    recompress(path)
}

fn draw_plain(e: &Experiment, cells: &[CellRuns], path: &Path) -> Result<(), String> {
    ensure_font()?;
    if e.figure == Figure::Gridworld {
        let summary = cells
            .iter()
            .flat_map(|c| &c.runs)
            .find_map(|r| match &r.outcome {
                super::store::Outcome::Gridworld { summary } => Some(summary),
                _ => None,
            })
            .ok_or("no stored gridworld study")?;
        return grid_plots::q_min(path, summary);
    }
    let tasks = tasks(cells);
    let panels: Vec<(&str, Series)> = match e.figure {
        Figure::EpisodeLength => vec![("forward episode length", Series::EpisodeLength)],
        _ => vec![
            ("eval reward per step", Series::Eval),
            ("cumulative hard resets", Series::HardResets),
            ("hard resets per 10k steps", Series::HardResetRate),
        ],
    };
    let sweep = match e.figure {
        Figure::Sweep { varied } => Some(varied),
        _ => None,
    };
    let cols = panels.len() + if sweep.is_some() { 2 } else { 0 };
    let size = (
        PANEL_SIZE.0 * cols as u32,
        PANEL_SIZE.1 * tasks.len().max(1) as u32,
    );
    let root = BitMapBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let areas = root.split_evenly((tasks.len().max(1), cols));
    for (row, task) in tasks.iter().enumerate() {
        let mine: Vec<&CellRuns> = cells.iter().filter(|c| c.cell.task == *task).collect();
        for (col, (name, what)) in panels.iter().enumerate() {
            let lines: Vec<(String, Band)> = mine
                .iter()
                .map(|c| {
                    (
                        format!("{} ({} seeds)", c.cell.arm, c.runs.len()),
                        cell_band(c, *what),
                    )
                })
                .collect();
            bands_panel(&areas[row * cols + col], &format!("{task}: {name}"), name, &lines)?;
        }
        if let Some(varied) = sweep {
            let pts = |f: &dyn Fn(&RunResult) -> Option<f64>| -> Vec<(f64, Stat)> {
                mine.iter()
                    .filter_map(|c| Some((c.cell.value?, finals(c, f)?)))
                    .collect()
            };
            let eval = pts(&|r: &RunResult| r.train().and_then(|(s, _)| s.final_eval_reward));
            let resets = pts(&|r: &RunResult| r.train().map(|(s, _)| s.hard_resets as f64));
            let base = row * cols + panels.len();
            points_panel(
                &areas[base],
                &format!("{task}: final eval"),
                varied,
                "eval reward per step",
                &eval,
            )?;
            points_panel(
                &areas[base + 1],
                &format!("{task}: hard resets"),
                varied,
                "total hard resets",
                &resets,
            )?;
        }
    }
    root.present().map_err(err)
}
