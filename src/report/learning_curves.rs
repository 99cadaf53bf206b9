//! Learning-curve figures (Figs. 2 and 13 style) of a learning entry: one
//! panel per column and metric, one line per series (and β) with its mean
//! ± 1 s.e. over seeds against environment steps. Solid: the actor (planner
//! and policy, as the series acts); dashed: the policy's mean action alone.
//! Written as PNG and SVG, with the numbers beside them as Markdown.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::figure::{register_font, COLORS};
use super::mean_se;
use super::layout::{chart_builder, font, style_mesh, LegendItem, LegendStroke};
use super::output::{csv_text, DrawPanel, Figure, Panels};
use crate::catalogue::{Budget, Entry, Jobs, LearningBudget, LearningSpec, Named, Plan};
use crate::job::{TaskKind, TrainSpec};
use crate::learning::curve::{Metric, MetricGroup, Stroke};
use crate::results::curves::{self, CurvePoint};
use crate::results::Store;
use crate::Error;

/// A training job of the budget with its stored curve (empty when not run).
struct StoredCurve {
    job: TrainSpec,
    points: Vec<CurvePoint>,
}

/// One line of the figure: a series at one swept setting (β; M of proposal
/// transfer), the same colour in every panel.
#[derive(Clone)]
struct Line {
    series: String,
    /// [`TrainSpec::variant`].
    variant: String,
    label: String,
    color: RGBColor,
}

/// One metric at one env step, over the seeds that have it.
#[derive(Clone, Copy)]
struct Stat {
    mean: f64,
    se: Option<f64>,
    seeds: usize,
}

/// The complete curves of one (line, column), reduced to mean ± s.e. per
/// metric at the env steps they all share.
struct Aggregate {
    line: usize,
    column: String,
    seeds: usize,
    steps: Vec<u64>,
    /// Per metric of `learning.metrics`, one entry per step (none: no seed has it).
    stats: BTreeMap<Metric, Vec<Option<Stat>>>,
}

/// Targets exist on go-to-target-pose only; elsewhere they are a constant 0, not data.
fn applies_to(metric: Metric, task: TaskKind) -> bool {
    metric.group() != MetricGroup::Targets || task == TaskKind::Gttp
}

/// The lines of the budget's jobs, in catalogue order of the series then by
/// β; β is named when the series runs at several or at one other than 0.
fn lines_of(spec: &LearningSpec, jobs: &[TrainSpec]) -> Vec<Line> {
    let mut lines: Vec<Line> = vec![];
    for series in &spec.series {
        let mut variants: Vec<(f64, Option<u64>, String)> =
            jobs.iter().filter(|j| j.series == series.id).map(|j| (j.learner.bc_weight, j.transfer.as_ref().and_then(|t| t.anneal_steps), j.variant())).collect();
        variants.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        variants.dedup_by(|a, b| a.2 == b.2);
        let named = variants.len() > 1 || variants.iter().any(|v| v.0 != 0.0 || v.1.is_some());
        for (bc_weight, anneal, variant) in variants {
            let label = match (named, anneal) {
                (false, _) => series.label.clone(),
                (true, None) => format!("{} (β = {bc_weight})", series.label),
                (true, Some(m)) => format!("{} (β = {bc_weight}, M = {m})", series.label),
            };
            let color = COLORS[lines.len() % COLORS.len()];
            lines.push(Line { series: series.id.clone(), variant, label, color });
        }
    }
    lines
}

fn line_of(lines: &[Line], job: &TrainSpec) -> usize {
    lines.iter().position(|l| l.series == job.series && l.variant == job.variant()).expect("every job has a line")
}

/// Mean ± s.e. over the complete curves of every (line, column).
fn aggregates(spec: &LearningSpec, lines: &[Line], runs: &[StoredCurve]) -> Vec<Aggregate> {
    let mut groups: BTreeMap<(usize, &str), Vec<&StoredCurve>> = BTreeMap::new();
    for run in runs.iter().filter(|r| curves::complete(&r.job, &r.points)) {
        groups.entry((line_of(lines, &run.job), run.job.column.as_str())).or_default().push(run);
    }
    groups
        .into_iter()
        .map(|((line, column), group)| {
            // Seeds are averaged where every one of them was measured.
            // Points by their nominal step: an episode that ends early (a
            // fall) moves a point a few steps past its multiple of eval_every.
            fn at(r: &StoredCurve, s: u64) -> Option<&CurvePoint> {
                r.points.iter().find(|p| curves::nominal_step(&r.job, p) == s)
            }
            let mut steps: Vec<u64> = group[0].points.iter().map(|p| curves::nominal_step(&group[0].job, p)).collect();
            steps.retain(|s| group.iter().all(|r| at(r, *s).is_some()));
            steps.dedup();
            let stats = spec
                .metrics
                .iter()
                .map(|m| {
                    let per_step = steps
                        .iter()
                        .map(|s| {
                            let values: Vec<f64> = group
                                .iter()
                                .filter_map(|r| at(r, *s))
                                .filter_map(|p| m.of(p))
                                .filter(|v| v.is_finite())
                                .collect();
                            (!values.is_empty()).then(|| {
                                let (mean, se) = mean_se(&values);
                                Stat { mean, se, seeds: values.len() }
                            })
                        })
                        .collect();
                    (*m, per_step)
                })
                .collect();
            Aggregate { line, column: column.to_string(), seeds: group.len(), steps, stats }
        })
        .collect()
}

/// One drawn line: (env steps, mean, s.e.) points.
struct DrawnLine {
    color: RGBColor,
    stroke: Stroke,
    points: Vec<(f64, f64, f64)>,
}

struct Panel {
    title: String,
    y_label: String,
    lines: Vec<DrawnLine>,
    /// The paper's reference level, with its label.
    reference: Option<(String, f64)>,
    /// The env steps every panel spans, so that panels line up.
    x_range: (f64, f64),
}

/// Panels by metric group, then column, in that reading order: a group
/// without data in a column has no panel there.
fn panels(entry: &Entry, spec: &LearningSpec, reference: &BTreeMap<String, f64>, columns: &[&str], lines: &[Line], aggs: &[Aggregate]) -> Vec<Panel> {
    let mut groups: Vec<(MetricGroup, Vec<Metric>)> = vec![];
    for &m in &spec.metrics {
        match groups.iter_mut().find(|g| g.0 == m.group()) {
            Some(g) => g.1.push(m),
            None => groups.push((m.group(), vec![m])),
        }
    }
    let mut out = vec![];
    for (key, metrics) in groups {
        let y_label = key.axis_label();
        for &col in columns {
            let Some(column) = entry.column(col) else { continue };
            let mut drawn = vec![];
            for agg in aggs.iter().filter(|a| a.column == col) {
                for &m in metrics.iter().filter(|m| applies_to(**m, column.task)) {
                    let points: Vec<(f64, f64, f64)> =
                        agg.steps.iter().zip(&agg.stats[&m]).filter_map(|(s, stat)| stat.map(|st| (*s as f64, st.mean, st.se.unwrap_or(0.0)))).collect();
                    if !points.is_empty() {
                        drawn.push(DrawnLine { color: lines[agg.line].color, stroke: m.stroke(), points });
                    }
                }
            }
            if !drawn.is_empty() {
                out.push(Panel {
                    title: format!("{}: {}", column.label, y_label),
                    y_label: y_label.to_string(),
                    lines: drawn,
                    reference: (key == MetricGroup::Return).then(|| reference.get(col).map(|v| (format!("reference (paper) {v}"), *v))).flatten(),
                    x_range: (0.0, 1.0),
                });
            }
        }
    }
    let xs = || out.iter().flat_map(|p| p.lines.iter().flat_map(|l| l.points.iter().map(|q| q.0)));
    let x_range = (xs().fold(0.0, f64::min), xs().fold(1.0, f64::max));
    out.iter_mut().for_each(|p| p.x_range = x_range);
    out
}

/// Env steps as axis text: 0, 5k, 30k, 1.5M.
pub(super) fn steps_text(x: f64) -> String {
    let trim = |v: f64| {
        let s = format!("{v:.1}");
        s.strip_suffix(".0").map(str::to_string).unwrap_or(s)
    };
    match x.abs() {
        a if a >= 1e6 => format!("{}M", trim(x / 1e6)),
        a if a >= 1e3 => format!("{}k", trim(x / 1e3)),
        _ => format!("{x:.0}"),
    }
}

const GREY: RGBColor = RGBColor(120, 120, 120);

impl DrawPanel for Panel {
    fn draw_panel<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), String>
    where
        DB::ErrorType: 'static,
    {
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        let (x_lo, x_hi) = self.x_range;
        let mut ys: Vec<f64> = self.lines.iter().flat_map(|l| l.points.iter().flat_map(|q| [q.1 - q.2, q.1 + q.2])).collect();
        ys.extend(self.reference.as_ref().map(|r| r.1));
        let (mut lo, mut hi) = ys.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &y| (a.min(y), b.max(y)));
        // A flat panel (e.g. no target ever reached) still gets a readable axis.
        if hi - lo < 1.0 {
            (lo, hi) = (lo.min(0.0), hi.max(lo.min(0.0) + 1.0));
        }
        let pad = (hi - lo) * 0.08;
        let y_decimals = if hi - lo < 5.0 { 2 } else { 0 };
        let mut chart = chart_builder(area, &self.title).build_cartesian_2d(x_lo..x_hi, (lo - pad)..(hi + pad)).map_err(err)?;
        let mut mesh = chart.configure_mesh();
        style_mesh(&mut mesh);
        mesh.x_desc("environment steps")
            .y_desc(self.y_label.as_str())
            .x_labels(6)
            .x_label_formatter(&|x| steps_text(*x))
            .y_label_formatter(&|y| format!("{y:.y_decimals$}"))
            .draw()
            .map_err(err)?;
        for line in &self.lines {
            // ±1 s.e. as a light band under the line.
            let band: Vec<(f64, f64)> = line.points.iter().map(|p| (p.0, p.1 + p.2)).chain(line.points.iter().rev().map(|p| (p.0, p.1 - p.2))).collect();
            chart.draw_series(std::iter::once(Polygon::new(band, line.color.mix(0.15).filled()))).map_err(err)?;
            let xy = line.points.iter().map(|p| (p.0, p.1));
            let style = line.color.stroke_width(2);
            match line.stroke {
                Stroke::Solid => chart.draw_series(LineSeries::new(xy, style)).map(|_| ()),
                Stroke::Dashed => chart.draw_series(DashedLineSeries::new(xy, 9, 6, style)).map(|_| ()),
            }
            .map_err(err)?;
            // A dot per measured point: one evaluation with its seeds.
            chart.draw_series(line.points.iter().map(|p| Circle::new((p.0, p.1), 3, line.color.filled()))).map_err(err)?;
        }
        if let Some((label, y)) = &self.reference {
            chart.draw_series(DashedLineSeries::new([(x_lo, *y), (x_hi, *y)], 2, 4, GREY.stroke_width(2))).map_err(err)?;
            let font = ("sans-serif", font::LEGEND).into_font().color(&GREY).pos(Pos::new(HPos::Right, VPos::Bottom));
            chart.draw_series(std::iter::once(Text::new(label.clone(), (x_hi, *y), font))).map_err(err)?;
        }
        Ok(())
    }
}

/// The shared legend: one colour per line, then what each stroke measures.
fn legend_items(spec: &LearningSpec, lines: &[Line], aggs: &[Aggregate], has_reference: bool) -> Vec<LegendItem> {
    let mut items: Vec<LegendItem> = lines
        .iter()
        .enumerate()
        .filter(|(i, _)| aggs.iter().any(|a| a.line == *i))
        .map(|(_, l)| LegendItem { label: l.label.clone(), color: l.color, stroke: LegendStroke::Solid })
        .collect();
    if spec.metrics.iter().any(|m| m.is_actor()) {
        items.push(LegendItem { label: "actor (as the series acts)".into(), color: BLACK, stroke: LegendStroke::Solid });
    }
    if spec.metrics.iter().any(|m| m.stroke() == Stroke::Dashed) {
        items.push(LegendItem { label: "policy's mean action alone".into(), color: BLACK, stroke: LegendStroke::Dashed });
    }
    if has_reference {
        items.push(LegendItem { label: "the paper's reference".into(), color: GREY, stroke: LegendStroke::Dotted });
    }
    items
}

fn value_text(metric: Metric, stat: Option<Stat>, seeds: usize) -> String {
    let Some(st) = stat else { return "–".into() };
    let decimals = metric.group().decimals();
    let se = st.se.map_or("n/a".to_string(), |se| format!("{se:.decimals$}"));
    let fewer = if st.seeds < seeds { format!(" ({} seeds)", st.seeds) } else { String::new() };
    format!("{:.decimals$} ± {se}{fewer}", st.mean)
}

fn markdown(entry: &Entry, spec: &LearningSpec, budget: Named<'_, LearningBudget>, lines: &[Line], aggs: &[Aggregate], runs: &[StoredCurve]) -> String {
    let Named { name: budget, spec: b } = budget;
    let description = b.description.trim();
    let mut md = format!("# {} — {}\n\nBudget `{budget}`: {description}\n\n", entry.id, entry.title);
    let _ = writeln!(
        md,
        "Mean ± s.e. over seeds (the paper: {}) at the env steps every seed's curve has. \
         In the figure solid lines are the actor, dashed the policy's mean action alone.\n",
        spec.seeds
    );
    let metric_cols: Vec<String> = spec.metrics.iter().map(|m| format!("{m} (mean ± s.e.)")).collect();
    let _ = writeln!(md, "| series | column | setting | env steps | {} | seeds |", metric_cols.join(" | "));
    let _ = writeln!(md, "|---|---|---|---|{}---|", "---|".repeat(spec.metrics.len()));
    for agg in aggs {
        let line = &lines[agg.line];
        let task = entry.column(&agg.column).map(|c| c.task);
        for (i, step) in agg.steps.iter().enumerate() {
            let values: Vec<String> = spec
                .metrics
                .iter()
                .map(|&m| match task {
                    Some(t) if !applies_to(m, t) => "–".to_string(),
                    _ => value_text(m, agg.stats[&m][i], agg.seeds),
                })
                .collect();
            let _ = writeln!(md, "| {} | {} | {} | {step} | {} | {} |", line.label, agg.column, line.variant, values.join(" | "), agg.seeds);
        }
    }
    let unfinished: Vec<String> = runs
        .iter()
        .filter(|r| !curves::complete(&r.job, &r.points))
        .map(|r| {
            let j = &r.job;
            let done = r.points.last().map_or(0, |p| p.env_steps);
            let state = if r.points.is_empty() { "not started".to_string() } else { format!("partial: {done} of {} env steps", j.length.env_steps) };
            format!("- {} on {}, seed {} (job {}): {state}", lines[line_of(lines, j)].label, j.column, j.seed, j.id())
        })
        .collect();
    if !unfinished.is_empty() {
        let _ = writeln!(md, "\nNot drawn (incomplete curves):\n\n{}", unfinished.join("\n"));
    }
    let left_out: Vec<&str> = spec
        .series
        .iter()
        .filter(|s| b.series.as_ref().is_some_and(|ids| !ids.contains(&s.id)))
        .map(|s| s.label.as_str())
        .collect();
    if !left_out.is_empty() {
        let _ = writeln!(md, "\nNot in budget `{budget}`: {}.", left_out.join(", "));
    }
    for (col, v) in spec.reference_at(b) {
        let _ = writeln!(md, "\n{col}: the paper's reference: {v}.");
    }
    md
}

/// A learning entry's curves at the plan's budget, from `store`: only
/// complete curves are drawn; an error when the budget has none.
pub fn render(plan: &Plan, store: &Store) -> Result<Figure, Error> {
    let entry = plan.entry;
    let (Some(spec), Budget::Learning(budget @ Named { spec: b, .. }), Jobs::Training(jobs)) = (entry.learning(), plan.budget, &plan.jobs) else {
        return Err(Error::Results(format!("{} is not a learning entry", entry.id)));
    };
    let runs = jobs.iter().map(|job| Ok(StoredCurve { job: job.clone(), points: store.load_curve(job)? })).collect::<Result<Vec<_>, Error>>()?;
    if !runs.iter().any(|r| curves::complete(&r.job, &r.points)) {
        return Err(Error::Results(format!(
            "{}: no complete learning curve at budget `{budget}` in {} (fix: run `mbrl run {} --budget {budget}` first)",
            entry.id,
            store.dir().display(),
            entry.source.display()
        )));
    }
    register_font()?;
    let lines = lines_of(spec, jobs);
    let aggs = aggregates(spec, &lines, &runs);
    let columns: Vec<&str> = entry.columns.iter().map(|c| c.id.as_str()).filter(|c| jobs.iter().any(|j| j.column == *c)).collect();
    let panels = panels(entry, spec, spec.reference_at(b), &columns, &lines, &aggs);
    let has_reference = panels.iter().any(|p| p.reference.is_some());
    let legend = legend_items(spec, &lines, &aggs, has_reference);
    let title = format!("{}: {} (budget {budget})", entry.id, entry.title);
    let markdown = markdown(entry, spec, budget, &lines, &aggs, &runs);
    let csv = curves_csv(spec, &lines, &aggs);
    Ok(Figure { chart: Box::new(Panels { title, panels, legend }), markdown, csv: Some(csv) })
}

/// One line per (series and setting, column, env step, metric) the figure draws from.
fn curves_csv(spec: &LearningSpec, lines: &[Line], aggs: &[Aggregate]) -> String {
    let mut rows = vec![];
    for agg in aggs {
        let line = &lines[agg.line];
        for (i, step) in agg.steps.iter().enumerate() {
            for m in &spec.metrics {
                let Some(st) = agg.stats[m][i] else { continue };
                let se = st.se.map_or(String::new(), |s| s.to_string());
                rows.push(vec![line.series.clone(), line.variant.clone(), agg.column.clone(), step.to_string(), m.name().into(), st.mean.to_string(), se, st.seeds.to_string()]);
            }
        }
    }
    csv_text(&["series", "setting", "column", "env_steps", "metric", "mean", "se", "seeds"], rows)
}
