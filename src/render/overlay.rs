//! The text drawn onto each frame of a clip: simulated time, the return so
//! far, the agent and the task, in a dark box in the top-left corner, with
//! the figures' font through plotters' bitmap backend over the frame's RGB.

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::camera::Frame;
use crate::catalogue::Entry;
use crate::Error;

/// The box's margin from the frame's edge and its padding around the text (px).
const MARGIN: i32 = 6;
const PADDING: i32 = 5;
/// The text's colour (the test finds the overlay by it).
pub const TEXT: RGBColor = RGBColor(255, 255, 255);

/// Who acts and where, as the overlay names them.
#[derive(Clone, Debug, PartialEq)]
pub struct Caption {
    /// The row's label (its id where it has none), or a series' label and seed.
    pub agent: String,
    /// The column's label.
    pub task: String,
}

impl Caption {
    /// A table's or figure's `row`, or a learning entry's `series` at seed
    /// index `seed`, on `column` of `entry`, by their labels (a row
    /// without one by its id).
    pub fn of(entry: &Entry, row: Option<&str>, series: Option<&str>, seed: u64, column: &str) -> Self {
        let agent = match (row, series) {
            (Some(row), _) => entry.rows().iter().find(|r| r.id == row).and_then(|r| r.label.clone()).unwrap_or_else(|| row.to_string()),
            (None, Some(series)) => {
                let label = entry.learning().and_then(|l| l.series.iter().find(|s| s.id == series)).map_or(series, |s| s.label.as_str());
                format!("{label}, seed {seed}")
            }
            (None, None) => String::new(),
        };
        Caption { agent, task: entry.column(column).map_or(column.to_string(), |c| c.label.clone()) }
    }
}

fn failed<E: std::error::Error + Send + Sync>(e: DrawingAreaErrorKind<E>) -> Error {
    Error::Render(format!("the frame's overlay: {e}"))
}

/// The overlay's font size for a frame `height` px tall (13 px at 300).
fn font_size(height: usize) -> u32 {
    (height as u32 / 23).clamp(11, 20)
}

/// Draws `caption`, the time `seconds` and the return so far onto `frame`.
pub fn draw(frame: &mut Frame, caption: &Caption, seconds: f64, ret: f64) -> Result<(), Error> {
    crate::font::register_font()?;
    let lines = [format!("t = {seconds:.2} s   return {ret:.1}"), caption.agent.clone(), caption.task.clone()];
    let (w, h) = (frame.width as u32, frame.height as u32);
    let size = font_size(frame.height);
    let root = BitMapBackend::with_buffer(&mut frame.rgb, (w, h)).into_drawing_area();
    let style = ("sans-serif", size).into_font().color(&TEXT).pos(Pos::new(HPos::Left, VPos::Top));
    let line_height = size as i32 + 4;
    let widest = lines.iter().map(|l| root.estimate_text_size(l, &style).map(|s| s.0 as i32)).collect::<Result<Vec<_>, _>>().map_err(failed)?.into_iter().max().unwrap_or(0);
    let (right, bottom) = ((MARGIN + 2 * PADDING + widest).min(w as i32 - 1), MARGIN + 2 * PADDING + line_height * lines.len() as i32 - 4);
    root.draw(&Rectangle::new([(MARGIN, MARGIN), (right, bottom)], BLACK.mix(0.6).filled())).map_err(failed)?;
    for (k, line) in lines.iter().enumerate() {
        root.draw(&Text::new(line.as_str(), (MARGIN + PADDING, MARGIN + PADDING + k as i32 * line_height), style.clone())).map_err(failed)?;
    }
    root.present().map_err(failed)
}
