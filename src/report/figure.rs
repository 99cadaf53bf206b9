//! Figures (Figs. 7-9 style): a metric against a swept hyper-parameter, one
//! panel per column and metric, ±1 s.e. error bars, proposal-alone baselines
//! as horizontal lines and the paper's best agent as a dashed line, in the
//! figures' grid (`layout`). Written as
//! PNG and SVG, with the numbers beside them as Markdown.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::layout::{chart_builder, draw_panel_legend, style_mesh};
use super::output::{csv_text, DrawPanel, Figure, Panels};
use super::{best_cells_by, Cell, CellKey};
use crate::catalogue::{Budget, Entry, EvalBudget, FigureMetric as Metric, FigureSpec, Named, Plan};
use crate::results::EpisodeRecord;
use crate::Error;

pub use crate::font::{font_path, register_font};

/// One drawn line: label, points (x, mean, se), or a constant level.
struct Series {
    label: String,
    points: Vec<(f64, f64, f64)>,
    color: RGBColor,
}

struct Panel {
    title: String,
    y_label: String,
    series: Vec<Series>,
    baselines: Vec<(String, f64, RGBColor)>,
    /// The paper's best-agent return scaled to this budget's episode length, and that length.
    best_agent: Option<(f64, usize)>,
    /// The x axis every panel shares.
    x: XAxis,
}

/// The swept setting's axis: its label, scale, range and the sampled values as ticks.
#[derive(Clone)]
struct XAxis {
    label: String,
    log: bool,
    range: (f64, f64),
    ticks: Vec<f64>,
}

impl XAxis {
    /// The axis over every panel's sampled x values: ticks and grid lines
    /// at those values only, as a matplotlib plot with explicit ticks (no
    /// crowded minor labels on a log axis).
    fn of(spec: &FigureSpec, panels: &[Panel]) -> Self {
        let xs: Vec<f64> = panels.iter().flat_map(|p| p.series.iter().flat_map(|s| s.points.iter().map(|q| q.0))).collect();
        let mut ticks = xs.clone();
        ticks.sort_by(f64::total_cmp);
        ticks.dedup();
        let (lo, hi) = xs.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
        let range = if xs.is_empty() { (1.0, 10.0) } else if spec.log_x { (lo / 1.5, hi * 1.5) } else { (lo - 1.0, hi + 1.0) };
        XAxis { label: spec.x.label().to_string(), log: spec.log_x, range, ticks }
    }
}

pub(crate) const COLORS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

fn metric_of(m: Metric, c: &Cell) -> (f64, f64) {
    match m {
        Metric::Return => (c.mean, c.se.unwrap_or(0.0)),
        Metric::Targets => (c.targets_mean, c.targets_se),
    }
}

fn panels(entry: &Entry, spec: &FigureSpec, columns: &[String], budget: &EvalBudget, cells: &BTreeMap<CellKey, Cell>) -> Vec<Panel> {
    let mut out = vec![];
    for &metric in &spec.metrics {
        for col in columns {
            let steps = budget.episode_length_for(col);
            let scale = steps as f64 / spec.paper_episode_length_of(col);
            let label = entry.column(col).map_or(col.clone(), |c| c.label.clone());
            let mut panel = Panel {
                title: label,
                y_label: match metric {
                    Metric::Return => "episode return".into(),
                    Metric::Targets => "targets reached per episode".into(),
                },
                series: vec![],
                baselines: vec![],
                best_agent: (metric == Metric::Return)
                    .then(|| spec.best_agent.get(col).map(|v| (v * scale, steps)))
                    .flatten(),
                x: XAxis { label: String::new(), log: false, range: (1.0, 10.0), ticks: vec![] },
            };
            for (i, row) in entry.rows().iter().enumerate() {
                let color = COLORS[i % COLORS.len()];
                let name = row.label.clone().unwrap_or_else(|| row.id.clone());
                let mine: Vec<(&CellKey, &Cell)> = cells.iter().filter(|(k, _)| &k.row == &row.id && &k.column == col).collect();
                if row.planner.is_none() {
                    if let Some((_, c)) = mine.iter().max_by(|a, b| a.1.mean.total_cmp(&b.1.mean)) {
                        panel.baselines.push((format!("{name} (no planning)"), metric_of(metric, c).0, color));
                    }
                    continue;
                }
                let mut by_series: BTreeMap<Option<i64>, Vec<(f64, f64, f64)>> = BTreeMap::new();
                for (k, c) in mine {
                    if let Some(x) = k.x {
                        let (m, se) = metric_of(metric, c);
                        by_series.entry(k.series).or_default().push((x as f64, m, se));
                    }
                }
                let n = by_series.len();
                for (j, (s, points)) in by_series.into_iter().enumerate() {
                    let label = match (s, spec.series_by) {
                        (Some(v), Some(p)) if n > 0 => format!("{name}, {} = {v}", short(p.label())),
                        _ => name.clone(),
                    };
                    let color = if n > 1 { COLORS[(i + j) % COLORS.len()] } else { color };
                    panel.series.push(Series { label, points, color });
                }
            }
            out.push(panel);
        }
    }
    let x = XAxis::of(spec, &out);
    out.iter_mut().for_each(|p| p.x = x.clone());
    out
}

/// An x axis whose ticks and grid lines sit at given values (the sampled x
/// values) instead of the axis's own key points: on a log axis those crowd
/// into overlapping minor labels.
struct Ticks<R> {
    inner: R,
    points: Vec<f64>,
}

impl<R: Ranged<ValueType = f64>> Ranged for Ticks<R> {
    type FormatOption = plotters::coord::ranged1d::DefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        self.inner.map(value, limit)
    }

    fn key_points<Hint: plotters::coord::ranged1d::KeyPointHint>(&self, _hint: Hint) -> Vec<f64> {
        self.points.clone()
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.inner.range()
    }
}

fn short(label: &str) -> &str {
    label.rsplit(' ').next().unwrap_or(label)
}

/// A panel's y axis: (low, high, padding, decimals), with headroom above
/// the data for the legend.
fn y_range(panel: &Panel) -> (f64, f64, f64, usize) {
    let mut ys: Vec<f64> = panel.series.iter().flat_map(|s| s.points.iter().flat_map(|q| [q.1 - q.2, q.1 + q.2])).collect();
    ys.extend(panel.baselines.iter().map(|b| b.1));
    ys.extend(panel.best_agent.map(|b| b.0));
    let (mut lo, mut hi) = ys.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &y| (a.min(y), b.max(y)));
    if !lo.is_finite() {
        (lo, hi) = (0.0, 1.0);
    }
    // A flat panel (e.g. no target ever reached) still gets a readable axis.
    if hi - lo < 1.0 {
        (lo, hi) = (lo.min(0.0), hi.max(lo.min(0.0) + 1.0));
    }
    let pad = ((hi - lo) * 0.08).max(1e-3);
    let hi = hi + (hi - lo) * 0.45;
    (lo, hi, pad, if hi - lo < 5.0 { 2 } else { 0 })
}

/// A dashed horizontal line at `y` as short segments along the x range.
fn dashes(x_lo: f64, x_hi: f64, y: f64, log_x: bool) -> Vec<Vec<(f64, f64)>> {
    let n = 40;
    let at = |k: usize| {
        let t = k as f64 / n as f64;
        if log_x { x_lo * (x_hi / x_lo).powf(t) } else { x_lo + (x_hi - x_lo) * t }
    };
    (0..n).filter(|i| i % 2 == 0).map(|i| vec![(at(i), y), (at(i + 1), y)]).collect()
}

impl DrawPanel for Panel {
    fn draw_panel<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), String>
    where
        DB::ErrorType: 'static,
    {
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        let (lo, hi, pad, y_decimals) = y_range(self);
        let (x_lo, x_hi) = self.x.range;
        let mut builder = chart_builder(area, &self.title);
        macro_rules! plot {
            ($chart:expr) => {{
                let mut chart = $chart;
                let mut mesh = chart.configure_mesh();
                style_mesh(&mut mesh);
                mesh.x_desc(self.x.label.as_str())
                    .y_desc(self.y_label.as_str())
                    .x_label_formatter(&|x| format!("{x:.0}"))
                    .y_label_formatter(&|y| format!("{y:.y_decimals$}"))
                    .draw()
                    .map_err(err)?;
                for s in &self.series {
                    let color = s.color;
                    chart
                        .draw_series(LineSeries::new(s.points.iter().map(|p| (p.0, p.1)), color.stroke_width(2)))
                        .map_err(err)?
                        .label(s.label.as_str())
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2)));
                    chart
                        .draw_series(s.points.iter().map(|p| ErrorBar::new_vertical(p.0, p.1 - p.2, p.1, p.1 + p.2, color.filled(), 8)))
                        .map_err(err)?;
                }
                for (label, y, color) in &self.baselines {
                    let (color, y) = (*color, *y);
                    chart
                        .draw_series(LineSeries::new(vec![(x_lo, y), (x_hi, y)], color.stroke_width(1)))
                        .map_err(err)?
                        .label(label.as_str())
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(1)));
                }
                if let Some((y, steps)) = self.best_agent {
                    chart
                        .draw_series(dashes(x_lo, x_hi, y, self.x.log).into_iter().map(|s| PathElement::new(s, BLACK.stroke_width(1))))
                        .map_err(err)?
                        .label(format!("best agent (paper), scaled to {steps} steps"))
                        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 6, y), (x + 9, y), (x + 15, y)], BLACK.stroke_width(1)));
                }
                draw_panel_legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
            }};
        }
        let ticks = self.x.ticks.clone();
        if self.x.log {
            let x_axis = Ticks { inner: plotters::coord::combinators::LogCoord::<f64>::from((x_lo..x_hi).log_scale()), points: ticks };
            plot!(builder.build_cartesian_2d(x_axis, (lo - pad)..(hi + pad)).map_err(err)?);
        } else {
            let x_axis = Ticks { inner: plotters::coord::types::RangedCoordf64::from(x_lo..x_hi), points: ticks };
            plot!(builder.build_cartesian_2d(x_axis, (lo - pad)..(hi + pad)).map_err(err)?);
        }
        Ok(())
    }
}

/// A figure entry's chart and numbers from its results: only complete
/// jobs are drawn, partial ones listed as partial.
pub fn render(plan: &Plan, records: &[EpisodeRecord]) -> Result<Figure, Error> {
    let entry = plan.entry;
    let (Some(spec), Budget::Evaluation(budget @ Named { spec: b, .. })) = (entry.figure(), plan.budget) else {
        return Err(Error::Results(format!("{} is not a figure entry", entry.id)));
    };
    register_font()?;
    let columns: Vec<String> = entry.budget_columns(b).iter().map(|c| c.id.clone()).collect();
    let all_cells = best_cells_by(records, Some(spec.x), spec.series_by);
    let cells: BTreeMap<CellKey, Cell> = all_cells.iter().filter(|(_, c)| c.complete()).map(|(k, c)| (k.clone(), c.clone())).collect();
    let panels = panels(entry, spec, &columns, b, &cells);
    let markdown = numbers(entry, spec, budget, &columns, &all_cells, &panels);
    let csv = csv_text(
        &["column", "row", spec.x.label(), "series", "mean", "se", "targets_mean", "targets_se", "reached_fraction", "episodes", "planned_episodes"],
        all_cells.iter().map(|(k, c)| {
            let opt = |v: Option<i64>| v.map_or(String::new(), |v| v.to_string());
            let se = c.se.map_or(String::new(), |s| s.to_string());
            let (t, ts, r) = (c.targets_mean.to_string(), c.targets_se.to_string(), c.reached_fraction.to_string());
            vec![k.column.clone(), k.row.clone(), opt(k.x), opt(k.series), c.mean.to_string(), se, t, ts, r, c.episodes.to_string(), c.planned_episodes.to_string()]
        }),
    );
    let title = format!("{}: {} (budget {budget})", entry.id, entry.title);
    Ok(Figure { chart: Box::new(Panels { title, panels, legend: vec![] }), markdown, csv: Some(csv) })
}

/// The figure's numbers: every cell, then what a panel lacks and its reference.
fn numbers(entry: &Entry, spec: &FigureSpec, budget: Named<'_, EvalBudget>, columns: &[String], all_cells: &BTreeMap<CellKey, Cell>, panels: &[Panel]) -> String {
    let Named { name: budget, spec: b } = budget;
    let mut md = format!("# {} — {}\n\nBudget `{budget}`: {}\n\n", entry.id, entry.title, b.description);
    let _ = writeln!(md, "| column | row | {} | series | return (mean ± s.e.) | targets / episode | episodes reaching a target | episodes |", spec.x.label());
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|");
    for (k, c) in all_cells {
        let x = k.x.map_or("–".into(), |v| v.to_string());
        let s = k.series.map_or("–".into(), |v| v.to_string());
        let _ = writeln!(
            md,
            "| {} | {} | {x} | {s} | {} | {:.2} ± {:.2} | {:.0} % | {}{} |",
            k.column,
            k.row,
            c.mean_se_text(1),
            c.targets_mean,
            c.targets_se,
            100.0 * c.reached_fraction,
            c.episodes,
            if c.complete() { String::new() } else { format!(" of {} (partial: not drawn)", c.planned_episodes) }
        );
    }
    for p in panels.iter().take(columns.len()) {
        if let Some((y, steps)) = p.best_agent {
            let _ = writeln!(md, "\n{}: the paper's best agent, scaled to {steps} steps: {y:.0}.", p.title);
        }
    }
    md
}
