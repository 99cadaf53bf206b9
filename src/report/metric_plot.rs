//! `mbrl plot`: any stored metric of a learning entry's runs against env
//! steps (a curve column: returns, losses, KLs, duals, the model's loss,
//! steps/s), one panel per column in the figures' grid, a thin line per seed and each series'
//! mean ± s.e. band over its seeds. It reads each job's live file where it
//! has one, so a run can be watched while it trains; unfinished runs are drawn too.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use plotters::coord::Shift;
use plotters::prelude::*;

use super::figure::{register_font, COLORS};
use super::mean_se;
use super::layout::{chart_builder, draw_panel_legend, style_mesh};
use super::output::{csv_text, DrawPanel, Figure, Panels};
use crate::catalogue::{Jobs, Plan};
use crate::job::TrainSpec;
use crate::results::Store;
use crate::Error;

/// One seed's points.
#[derive(Clone, Debug)]
struct Run {
    seed: u64,
    points: Vec<(f64, f64)>,
}

/// One series-variant on one column: its seeds, and their mean ± s.e. per step.
#[derive(Clone, Debug)]
struct Line {
    label: String,
    color: RGBColor,
    runs: Vec<Run>,
    /// (step, mean, s.e., seeds).
    mean: Vec<(f64, f64, f64, usize)>,
}

struct Panel {
    column: String,
    /// The metric drawn (the y axis).
    metric: String,
    lines: Vec<Line>,
}

/// The step a point stands for: its multiple of `eval_every`, or the run's end
/// (seeds measure at the first episode end past each multiple).
fn nominal(job: &TrainSpec, x: f64) -> f64 {
    let (end, every) = (job.length.env_steps as f64, job.length.eval_every.max(1) as f64);
    if x >= end {
        end
    } else {
        (x / every).floor() * every
    }
}

/// `metric` of every job of a learning plan, as a figure.
pub fn render(plan: &Plan, store: &Store, metric: &str) -> Result<Figure, Error> {
    let Jobs::Training(jobs) = &plan.jobs else {
        return Err(plan.entry.error("`plot` draws a learning entry's stored metrics; a table or figure has no curves (fix: `mbrl figure`)".into()));
    };
    // A name this build never stores is refused before any file is read:
    // no run would make it.
    let known = jobs.first().map(crate::results::live_curves::metric_names).unwrap_or_default();
    if !known.iter().any(|m| m == metric) {
        return Err(plan.entry.error(format!("--metric: no metric `{metric}` in a training run's curve {}", crate::text::known_names(metric, "metrics", &known))));
    }
    let mut by_line: BTreeMap<(String, String), (Vec<Run>, Vec<&TrainSpec>)> = BTreeMap::new();
    for job in jobs {
        let points = store.metric(job, metric)?;
        let key = (job.column.clone(), format!("{} {}", job.series, job.variant()));
        let slot = by_line.entry(key).or_default();
        slot.0.push(Run { seed: job.seed, points });
        slot.1.push(job);
    }
    if by_line.values().all(|(runs, _)| runs.iter().all(|r| r.points.is_empty())) {
        return Err(Error::Results(format!(
            "{}: no stored `{metric}` at budget `{}` in {} (fix: `mbrl run {} --budget {}` first)",
            plan.entry.id,
            plan.budget.name(),
            store.dir().display(),
            plan.entry.id,
            plan.budget.name()
        )));
    }
    register_font()?;
    let mut panels: Vec<Panel> = vec![];
    let labels: Vec<String> = by_line.keys().map(|(_, l)| l.clone()).collect::<std::collections::BTreeSet<_>>().into_iter().collect();
    for ((column, label), (runs, jobs)) in by_line {
        let mut at: BTreeMap<i64, Vec<f64>> = BTreeMap::new();
        for (run, job) in runs.iter().zip(&jobs) {
            for &(x, y) in &run.points {
                at.entry(nominal(job, x) as i64).or_default().push(y);
            }
        }
        let mean = at.into_iter().map(|(x, ys)| { let (m, se) = mean_se(&ys); (x as f64, m, se.unwrap_or(0.0), ys.len()) }).collect();
        let color = COLORS[labels.iter().position(|l| *l == label).unwrap_or(0) % COLORS.len()];
        let line = Line { label, color, runs, mean };
        match panels.iter_mut().find(|p| p.column == column) {
            Some(p) => p.lines.push(line),
            None => panels.push(Panel { column, metric: metric.to_string(), lines: vec![line] }),
        }
    }
    let markdown = markdown(plan, metric, &panels);
    let csv = csv_text(
        &["column", "line", "env_steps", "mean", "se", "seeds"],
        panels.iter().flat_map(|p| p.lines.iter().flat_map(move |l| l.mean.iter().map(move |m| vec![p.column.clone(), l.label.clone(), m.0.to_string(), m.1.to_string(), m.2.to_string(), m.3.to_string()]))),
    );
    let title = format!("{}: {metric} (budget {})", plan.entry.id, plan.budget.name());
    Ok(Figure { chart: Box::new(Panels { title, panels, legend: vec![] }), markdown, csv: Some(csv) })
}

/// Each line's last mean ± s.e. and its seeds.
fn markdown(plan: &Plan, metric: &str, panels: &[Panel]) -> String {
    let mut md = format!("# {}: `{metric}` at budget `{}`\n\n| column | line | env steps | mean ± s.e. | seeds (points each) |\n|---|---|---|---|---|\n", plan.entry.id, plan.budget.name());
    for p in panels {
        for l in &p.lines {
            let last = l.mean.last().map_or("-".into(), |m| format!("{} | {:.4} ± {:.4}", m.0, m.1, m.2));
            let seeds = l.runs.iter().map(|r| format!("{}: {}", r.seed, r.points.len())).collect::<Vec<_>>().join(", ");
            let _ = writeln!(md, "| {} | {} | {last} | {seeds} |", p.column, l.label);
        }
    }
    md += "\nRead from each job's live file (`live/<id>.csv`, written at every evaluation point) where it has one, else its checkpointed curve; unfinished runs included.\n";
    md
}

impl DrawPanel for Panel {
    fn draw_panel<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), String>
    where
        DB::ErrorType: 'static,
    {
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        let all = self.lines.iter().flat_map(|l| l.runs.iter().flat_map(|r| r.points.iter().copied()));
        let (x_hi, lo, hi) = all.fold((1.0f64, f64::INFINITY, f64::NEG_INFINITY), |(x, lo, hi), (px, py)| (x.max(px), lo.min(py), hi.max(py)));
        // A column with no point yet (a live run's) gets a unit axis.
        let (lo, hi) = if !lo.is_finite() || !hi.is_finite() { (0.0, 1.0) } else if hi - lo < 1e-9 { (lo - 0.5, hi + 0.5) } else { (lo, hi) };
        let pad = (hi - lo) * 0.08;
        let mut c = chart_builder(area, &self.column).build_cartesian_2d(0.0..x_hi, (lo - pad)..(hi + pad)).map_err(err)?;
        let mut mesh = c.configure_mesh();
        style_mesh(&mut mesh);
        mesh.x_desc("environment steps").y_desc(self.metric.as_str()).x_labels(6).x_label_formatter(&|x| super::learning_curves::steps_text(*x)).draw().map_err(err)?;
        for line in &self.lines {
            let band: Vec<(f64, f64)> = line.mean.iter().map(|m| (m.0, m.1 + m.2)).chain(line.mean.iter().rev().map(|m| (m.0, m.1 - m.2))).collect();
            c.draw_series(std::iter::once(Polygon::new(band, line.color.mix(0.15).filled()))).map_err(err)?;
            for run in &line.runs {
                c.draw_series(LineSeries::new(run.points.iter().copied(), line.color.mix(0.35).stroke_width(1))).map_err(err)?;
            }
            c.draw_series(LineSeries::new(line.mean.iter().map(|m| (m.0, m.1)), line.color.stroke_width(2)))
                .map_err(err)?
                .label(line.label.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], line.color.stroke_width(2)));
        }
        draw_panel_legend(&mut c, SeriesLabelPosition::UpperLeft)
    }
}
