//! The learned models' quality: open-loop prediction error against horizon
//! on held-out episodes, one panel per column, the learned model (solid)
//! beside a model that predicts no change (dashed), over the whole
//! observation and per group. Written as PNG and SVG, with the numbers as
//! Markdown.

use std::fmt::Write as _;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::figure::{register_font, COLORS};
use super::layout::{chart_builder, draw_panel_legend, style_mesh};
use super::output::{DrawPanel, Figure, Panels};
use crate::results::model_error::ALL_GROUPS;
use crate::results::{ModelErrorRecord, Store};
use crate::Error;

/// Horizons the Markdown table shows.
const TABLE_HORIZONS: [u64; 4] = [1, 5, 10, 20];

struct Panel {
    title: String,
    /// (group, learned points, hold-still points)
    lines: Vec<(String, Vec<(f64, f64)>, Vec<(f64, f64)>)>,
}

fn panels(records: &[ModelErrorRecord]) -> Vec<Panel> {
    let mut columns: Vec<&str> = records.iter().map(|r| r.column.as_str()).collect();
    columns.dedup();
    columns
        .iter()
        .map(|col| {
            let mine: Vec<&ModelErrorRecord> = records.iter().filter(|r| r.column == *col).collect();
            let mut groups: Vec<&str> = mine.iter().map(|r| r.group.as_str()).collect();
            groups.dedup();
            let lines = groups
                .iter()
                .map(|g| {
                    let rs: Vec<&&ModelErrorRecord> = mine.iter().filter(|r| r.group == *g).collect();
                    let pts = |f: fn(&ModelErrorRecord) -> f64| rs.iter().map(|r| (r.horizon as f64, f(r).max(1e-6))).collect();
                    (g.to_string(), pts(|r| r.learned), pts(|r| r.hold_still))
                })
                .collect();
            Panel { title: col.to_string(), lines }
        })
        .collect()
}

impl DrawPanel for Panel {
    fn draw_panel<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), String>
    where
        DB::ErrorType: 'static,
    {
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        let ys = self.lines.iter().flat_map(|l| l.1.iter().chain(&l.2).map(|p| p.1));
        let (lo, hi) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| (a.min(y), b.max(y)));
        let x_hi = self.lines.iter().flat_map(|l| l.1.iter().map(|p| p.0)).fold(1.0, f64::max);
        let mut chart = chart_builder(area, &self.title).build_cartesian_2d(1.0..x_hi, (lo * 0.8..hi * 1.25).log_scale()).map_err(err)?;
        let mut mesh = chart.configure_mesh();
        style_mesh(&mut mesh);
        mesh.x_desc("steps ahead (open loop)").y_desc("squared error / var").x_label_formatter(&|x| format!("{x:.0}")).draw().map_err(err)?;
        for (k, (group, learned, still)) in self.lines.iter().enumerate() {
            // The whole observation in the first colour, each group in its own after it.
            let color = if k < COLORS.len() {
                COLORS[k]
            } else {
                let (r, g, b) = Palette99::pick(3 * k).rgb();
                RGBColor(r, g, b)
            };
            let width = if group == ALL_GROUPS { 3 } else { 1 };
            chart
                .draw_series(LineSeries::new(learned.iter().copied(), color.stroke_width(width)))
                .map_err(err)?
                .label(group.clone())
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 16, y)], color.stroke_width(2)));
            chart.draw_series(DashedLineSeries::new(still.iter().copied(), 5, 4, color.stroke_width(1))).map_err(err)?;
        }
        draw_panel_legend(&mut chart, SeriesLabelPosition::LowerRight)
    }
}

fn markdown(records: &[ModelErrorRecord]) -> String {
    let mut md = String::from(
        "# Learned models: open-loop prediction error\n\nMean squared error per number in units of its held-out variance, open loop from a held-out state under the logged actions; in brackets, a model that predicts no change.\n\n",
    );
    let mut head = String::from("| column | group |");
    let mut rule = String::from("|---|---|");
    for h in TABLE_HORIZONS {
        let _ = write!(head, " {h} step{} |", if h == 1 { "" } else { "s" });
        rule += "---|";
    }
    md += &format!("{head}\n{rule}\n");
    for r in records.iter().filter(|r| r.horizon == 1) {
        let mut line = format!("| {} | {} |", r.column, r.group);
        for h in TABLE_HORIZONS {
            match records.iter().find(|x| x.column == r.column && x.group == r.group && x.horizon == h) {
                Some(x) => {
                    let _ = write!(line, " {:.3} ({:.3}) |", x.learned, x.hold_still);
                }
                None => line += " – |",
            }
        }
        md += &line;
        md.push('\n');
    }
    let windows: Vec<String> =
        records.iter().filter(|r| r.horizon == 1 && r.group == ALL_GROUPS).map(|r| format!("{} {}", r.column, r.windows)).collect();
    let _ = write!(md, "\nHeld-out windows (start states) per column: {}.", windows.join(", "));
    if let Some(r) = records.first() {
        let _ = write!(md, " Models from revision {}.\n", r.git_rev);
    }
    md
}

/// The learned models' error against horizon, from the stored records of
/// `make pretrain`'s entry (the file stem the caller writes it under: `model_error`).
pub fn render(store: &Store) -> Result<Figure, Error> {
    let records = store.load_model_error()?;
    if records.is_empty() {
        return Err(Error::Results(format!("{}: no model-error records (fix: run `make pretrain`, which evaluates the models)", store.dir().display())));
    }
    register_font()?;
    let title = "Learned models: open-loop error on held-out episodes (solid: learned; dashed: no change)".to_string();
    // The records themselves are the store's `model_error` file (Parquet and CSV).
    Ok(Figure { chart: Box::new(Panels { title, panels: panels(&records), legend: vec![] }), markdown: markdown(&records), csv: None })
}
