//! The report page's chart of a table: one panel per column, each row's
//! best cell (ours, ±1 s.e.) beside the paper's value (±1 s.e.), the
//! paper's scaled to this budget's episode length where the two differ
//! (returns add up over steps, so a shorter episode earns less).

use std::collections::BTreeMap;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::figure::{register_font, COLORS};
use super::layout::{chart_builder, style_mesh, LegendItem, LegendStroke};
use super::output::{DrawPanel, Figure, Panels};
use super::Cell;
use crate::catalogue::{Entry, EvalBudget, Reported};
use crate::Error;

/// The budget whose episode lengths the paper's numbers are over.
const PAPER_BUDGET: &str = "paper";

/// One row on one column: ours and the paper's (mean, s.e.), either may be missing.
#[derive(Clone, Debug, PartialEq)]
pub struct RowPoint {
    pub label: String,
    pub ours: Option<(f64, f64)>,
    pub paper: Option<(f64, f64)>,
}

/// One column's panel.
#[derive(Clone, Debug, PartialEq)]
pub struct ColumnPanel {
    pub title: String,
    pub rows: Vec<RowPoint>,
}

/// The paper's episode length on `column`, and ours at `budget`.
fn lengths(entry: &Entry, budget: &EvalBudget, column: &str) -> (Option<usize>, usize) {
    let paper = entry.grid().and_then(|g| g.budgets.get(PAPER_BUDGET)).map(|b| b.episode_length_for(column));
    (paper, budget.episode_length_for(column))
}

/// The panels of a table at `budget` over its best complete cells: a
/// column where no row has a complete cell has none.
pub fn panels(entry: &Entry, budget: &EvalBudget, best: &BTreeMap<(String, String), Cell>) -> Vec<ColumnPanel> {
    let mut out = vec![];
    for col in entry.budget_columns(budget) {
        let (paper_len, ours_len) = lengths(entry, budget, &col.id);
        let scale = paper_len.map_or(1.0, |p| ours_len as f64 / p as f64);
        let rows: Vec<RowPoint> = entry
            .rows()
            .iter()
            .filter(|r| r.runs_on(&col.id))
            .map(|r| RowPoint {
                label: r.label.clone().unwrap_or_else(|| r.id.clone()),
                ours: best.get(&(r.id.clone(), col.id.clone())).filter(|c| c.complete()).map(|c| (c.mean, c.se.unwrap_or(0.0))),
                paper: match r.paper.get(&col.id) {
                    Some(Reported::MeanSe([m, s])) => Some((m * scale, s * scale)),
                    _ => None,
                },
            })
            .filter(|p| p.ours.is_some())
            .collect();
        if rows.is_empty() {
            continue;
        }
        let title = match paper_len {
            Some(p) if p != ours_len => format!("{}: {ours_len} steps (paper's × {ours_len}/{p})", col.label),
            Some(_) => format!("{}: {ours_len} steps", col.label),
            None => format!("{}: {ours_len} steps (paper's as reported)", col.label),
        };
        out.push(ColumnPanel { title, rows });
    }
    out
}

/// The chart of `panels` in the figures' grid, or none without panels.
pub fn figure(panels: Vec<ColumnPanel>) -> Result<Option<Figure>, Error> {
    if panels.is_empty() {
        return Ok(None);
    }
    register_font()?;
    let legend = vec![
        LegendItem { label: "ours (best setting of the sweep)".into(), color: OURS, stroke: LegendStroke::Dot },
        LegendItem { label: "the paper's; bars ±1 standard error".into(), color: PAPER, stroke: LegendStroke::Thin },
    ];
    Ok(Some(Figure { chart: Box::new(Panels { title: String::new(), panels, legend }), markdown: String::new(), csv: None }))
}

const OURS: RGBColor = COLORS[0];
const PAPER: RGBColor = RGBColor(90, 90, 90);

/// The x range over every bar of a panel, with 0 and a margin.
fn x_range(panel: &ColumnPanel) -> (f64, f64) {
    let bars = panel.rows.iter().flat_map(|r| [r.ours, r.paper]).flatten();
    let (lo, hi) = bars.fold((0.0f64, 0.0f64), |(lo, hi), (m, s)| (lo.min(m - s), hi.max(m + s)));
    let pad = ((hi - lo) * 0.05).max(1.0);
    (lo - pad, hi + pad)
}

impl DrawPanel for ColumnPanel {
    fn draw_panel<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), String>
    where
        DB::ErrorType: 'static,
    {
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        let n = self.rows.len();
        // Row k from the top at y = n - 1 - k; ours just above, the paper's just below.
        let y_of = |k: usize| (n - 1 - k) as f64;
        let (x_lo, x_hi) = x_range(self);
        let mut chart = chart_builder(area, &self.title).y_label_area_size(150).build_cartesian_2d(x_lo..x_hi, -0.6..(n as f64 - 0.4)).map_err(err)?;
        let label = |y: &f64| {
            let k = y.round();
            match (y - k).abs() < 1e-6 && k >= 0.0 && (k as usize) < n {
                true => self.rows[n - 1 - k as usize].label.clone(),
                false => String::new(),
            }
        };
        let mut mesh = chart.configure_mesh();
        style_mesh(&mut mesh);
        mesh.disable_y_mesh().y_labels(n + 1).y_label_formatter(&label).x_desc("episode return").x_label_formatter(&|x| format!("{x:.0}")).draw().map_err(err)?;
        // The error bar's width is its marker's diameter: the paper's hollow one a little larger, to stay hollow.
        let bar = |y: f64, (m, s): (f64, f64), style: ShapeStyle, width| ErrorBar::new_horizontal(y, m - s, m, m + s, style, width);
        let ours = self.rows.iter().enumerate().filter_map(|(k, r)| r.ours.map(|v| bar(y_of(k) + 0.15, v, OURS.filled().stroke_width(2), 8)));
        chart.draw_series(ours).map_err(err)?;
        let paper = self.rows.iter().enumerate().filter_map(|(k, r)| r.paper.map(|v| bar(y_of(k) - 0.15, v, PAPER.stroke_width(2), 11)));
        chart.draw_series(paper).map_err(err)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_panel_spans_every_bar_and_zero() {
        let panel = ColumnPanel {
            title: "t".into(),
            rows: vec![RowPoint { label: "a".into(), ours: Some((100.0, 10.0)), paper: Some((300.0, 20.0)) }, RowPoint { label: "b".into(), ours: Some((-50.0, 5.0)), paper: None }],
        };
        let (lo, hi) = x_range(&panel);
        assert!(lo < -55.0 && hi > 320.0, "{lo}..{hi}");
        assert!(lo > -80.0 && hi < 350.0, "a margin of 5 %: {lo}..{hi}");
    }
}
