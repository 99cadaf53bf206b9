//! Data aggregation's curves (`mbrl aggregate`): per column, the refit's
//! multi-step loss against its learner steps, on training windows and on
//! held-out windows of the policy's and the planner's episodes, with each
//! round's loss on its new episodes before the refit (the model's error
//! where its planner went); the rounds' returns as Markdown.

use std::fmt::Write as _;
use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::figure::{register_font, COLORS};
use super::layout::{chart_builder, style_mesh, LegendItem, LegendStroke};
use super::output::{DrawPanel, Figure, Panels};
use crate::models::learned::weights::ModelManifest;
use crate::Error;

struct Panel {
    title: String,
    /// The points of each of [`LINES`], in its order.
    lines: [Vec<(f64, f64)>; 3],
    /// Each round's loss on its new episodes, at the step its refit began.
    before: Vec<(f64, f64)>,
}

fn panel(m: &ModelManifest) -> Panel {
    let rounds = m.aggregation.as_ref().map_or(&[][..], |a| a.rounds.as_slice());
    let points = |f: fn(&crate::models::learned::weights::HeldOutPoint) -> Option<f64>| rounds.iter().flat_map(|r| r.curve.iter().filter_map(move |p| f(p).map(|y| (p.step as f64, y)))).collect();
    let mut start = 0.0;
    let mut before = vec![];
    for r in rounds {
        if let Some(loss) = r.loss_on_new {
            before.push((start, loss));
        }
        start = r.learner_steps as f64;
    }
    Panel {
        title: m.column.clone(),
        lines: [points(|p| Some(p.train)), points(|p| p.policy), points(|p| p.planner)],
        before,
    }
}

/// The refit's lines, in their colours and strokes (every panel draws the same).
const LINES: [(&str, LegendStroke); 3] = [("training windows", LegendStroke::Dashed), ("held out: policy's episodes", LegendStroke::Solid), ("held out: planner's episodes", LegendStroke::Solid)];
/// The colour of each round's loss on its new episodes.
const BEFORE: RGBColor = COLORS[3];

fn legend() -> Vec<LegendItem> {
    let mut items: Vec<LegendItem> = LINES.iter().enumerate().map(|(k, (label, stroke))| LegendItem { label: label.to_string(), color: COLORS[k], stroke: *stroke }).collect();
    items.push(LegendItem { label: "new episodes, before the refit".into(), color: BEFORE, stroke: LegendStroke::Dot });
    items
}

impl DrawPanel for Panel {
    fn draw_panel<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), String>
    where
        DB::ErrorType: 'static,
    {
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        let ys = self.lines.iter().flatten().map(|p| p.1).chain(self.before.iter().map(|p| p.1)).filter(|y| y.is_finite());
        let (lo, hi) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| (a.min(y), b.max(y)));
        let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (0.0, 1.0) };
        let x_hi = self.lines.iter().flatten().map(|p| p.0).fold(1.0, f64::max);
        let mut chart = chart_builder(area, &self.title).build_cartesian_2d(0.0..x_hi, lo * 0.9..hi * 1.1).map_err(err)?;
        let mut mesh = chart.configure_mesh();
        style_mesh(&mut mesh);
        mesh.x_desc("refit learner steps").y_desc("multi-step loss (eq. 20)").x_labels(6).x_label_formatter(&|x| super::learning_curves::steps_text(*x)).draw().map_err(err)?;
        for (k, (pts, (_, stroke))) in self.lines.iter().zip(LINES).enumerate() {
            let color = COLORS[k % COLORS.len()];
            match stroke {
                LegendStroke::Dashed => chart.draw_series(DashedLineSeries::new(pts.iter().copied(), 5, 4, color.stroke_width(1))).map(|_| ()),
                _ => chart.draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(2))).map(|_| ()),
            }
            .map_err(err)?;
        }
        chart.draw_series(self.before.iter().filter(|p| p.1.is_finite()).map(|&p| Circle::new(p, 4, BEFORE.filled()))).map_err(err)?;
        Ok(())
    }
}

fn markdown(manifests: &[ModelManifest]) -> String {
    let mut md = String::from(
        "# Data aggregation\n\nPer round: the mean return (in the simulator) of SMC over the model as it was before the round's refit, per proposal, over the round's episodes; the multi-step loss on those episodes before the refit; then the held-out loss after it (the policy's and the planner's held-out episodes).\n\n",
    );
    md += "| column | round | returns over the model | loss on the new episodes | held out after: policy | planner | training steps of data |\n|---|---|---|---|---|---|---|\n";
    for m in manifests {
        for r in m.aggregation.iter().flat_map(|a| &a.rounds) {
            let rets: Vec<String> = r.returns().iter().map(|(p, x)| format!("{p} {x:.0}")).collect();
            let last = r.curve.last();
            let f = |x: Option<f64>| x.map_or("–".into(), |x| format!("{x:.4}"));
            let _ = writeln!(md, "| {} | {} | {} | {} | {} | {} | {} |", m.column, r.round, rets.join(", "), f(r.loss_on_new), f(last.and_then(|p| p.policy)), f(last.and_then(|p| p.planner)), r.train_steps);
        }
    }
    if let Some(m) = manifests.first() {
        let _ = writeln!(md, "\nModels from revision {}.", m.git_rev);
    }
    md
}

/// The curves of the aggregated models in `dir/<column>/` for `columns`.
pub fn render(dir: &Path, columns: &[String]) -> Result<Figure, Error> {
    let manifests: Vec<ModelManifest> = columns.iter().map(|c| crate::models::learned::weights::load_model_manifest(&dir.join(c))).collect::<Result<_, _>>()?;
    if let Some(m) = manifests.iter().find(|m| m.aggregation.is_none()) {
        return Err(Error::Results(format!("{}: the model of {} is not an aggregated one (fix: `make aggregate`)", dir.display(), m.column)));
    }
    register_font()?;
    let panels: Vec<Panel> = manifests.iter().map(panel).collect();
    let title = "Data aggregation: the refit's multi-step loss".to_string();
    Ok(Figure { chart: Box::new(Panels { title, panels, legend: legend() }), markdown: markdown(&manifests), csv: None })
}
