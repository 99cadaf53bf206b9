//! Data aggregation's curves (`mbrl aggregate`): per column, the refit's
//! multi-step loss against its learner steps, on training windows and on
//! held-out windows of the policy's and the planner's episodes, with each
//! round's loss on its new episodes before the refit (the model's error
//! where its planner went); the rounds' returns as Markdown.

use std::fmt::Write as _;
use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::figure::{draw_legend, register_font, COLORS};
use super::output::{DrawPanels, Figure, Panels};
use crate::models::learned::weights::ModelManifest;
use crate::Error;

struct Panel {
    title: String,
    /// (label, points, dashed)
    lines: Vec<(&'static str, Vec<(f64, f64)>, bool)>,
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
        lines: vec![("training windows", points(|p| Some(p.train)), true), ("held out: policy's episodes", points(|p| p.policy), false), ("held out: planner's episodes", points(|p| p.planner), false)],
        before,
    }
}

impl DrawPanels for Panel {
    fn draw_panels<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, panels: &[Self]) -> Result<(), String>
    where
        DB::ErrorType: 'static,
    {
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        root.fill(&WHITE).map_err(err)?;
        let root = root.titled("Data aggregation: the refit's multi-step loss", ("sans-serif", 18)).map_err(err)?;
        let areas = root.split_evenly((1, panels.len().max(1)));
        for (area, panel) in areas.iter().zip(panels) {
            let ys = panel.lines.iter().flat_map(|l| l.1.iter().map(|p| p.1)).chain(panel.before.iter().map(|p| p.1)).filter(|y| y.is_finite());
            let (lo, hi) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| (a.min(y), b.max(y)));
            let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (0.0, 1.0) };
            let x_hi = panel.lines.iter().flat_map(|l| l.1.iter().map(|p| p.0)).fold(1.0, f64::max);
            let mut chart = ChartBuilder::on(area)
                .caption(panel.title.as_str(), ("sans-serif", 14))
                .margin(10)
                .x_label_area_size(35)
                .y_label_area_size(55)
                .build_cartesian_2d(0.0..x_hi, lo * 0.9..hi * 1.1)
                .map_err(err)?;
            chart
                .configure_mesh()
                .x_desc("refit learner steps")
                .y_desc("multi-step loss (eq. 20)")
                .x_label_formatter(&|x| format!("{x:.0}"))
                .bold_line_style(RGBColor(215, 215, 215))
                .light_line_style(RGBColor(240, 240, 240))
                .label_style(("sans-serif", 11))
                .draw()
                .map_err(err)?;
            for (k, (label, pts, dashed)) in panel.lines.iter().enumerate() {
                let color = COLORS[k % COLORS.len()];
                let series = if *dashed {
                    chart.draw_series(DashedLineSeries::new(pts.iter().copied(), 5, 4, color.stroke_width(1))).map_err(err)?
                } else {
                    chart.draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(2))).map_err(err)?
                };
                series.label(*label).legend(move |(x, y)| PathElement::new([(x, y), (x + 16, y)], color.stroke_width(2)));
            }
            let color = COLORS[3 % COLORS.len()];
            chart
                .draw_series(panel.before.iter().filter(|p| p.1.is_finite()).map(|&p| Circle::new(p, 4, color.filled())))
                .map_err(err)?
                .label("new episodes, before the refit")
                .legend(move |(x, y)| Circle::new((x + 8, y), 4, color.filled()));
            draw_legend(&mut chart, SeriesLabelPosition::UpperRight)?;
        }
        root.present().map_err(err)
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
    let size = (700 * panels.len().max(1) as u32, 470);
    Ok(Figure { chart: Box::new(Panels { panels, size }), markdown: markdown(&manifests), csv: None })
}
