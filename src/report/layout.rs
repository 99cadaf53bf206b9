//! One layout for every multi-panel figure: a title strip, the panels in a
//! grid of at most [`MAX_COLS`] per row (in reading order: left to right,
//! then down), and an optional shared legend strip below. The figure is
//! [`READ_WIDTH`] pixels wide, the width the README and the report page show
//! it at, so the font sizes of [`font`] are the sizes a reader sees: a row
//! of six panels 3,000 px wide would be shrunk to a third, its 12 px labels
//! to 4 px.

use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// The width a figure is drawn at and read at (px).
pub const READ_WIDTH: u32 = 1000;
/// Panels per row, at most: two at 500 px each keep a panel's axes, ticks
/// and in-panel legend legible.
pub const MAX_COLS: usize = 2;
/// A panel's height (px).
pub const PANEL_HEIGHT: u32 = 400;
/// The figure title's strip (px).
pub const TITLE_HEIGHT: u32 = 40;

/// Font sizes every figure draws with; none below [`font::SMALLEST`].
/// plotters' size is the font's whole height, ascender to descender: DejaVu
/// Sans's em is [`font::EM_PER_SIZE`] of it in the PNG (the SVG writes
/// `font-size` as size / 1.24, about the same).
pub mod font {
    pub const TITLE: u32 = 22;
    /// A panel's caption.
    pub const CAPTION: u32 = 17;
    /// Axis descriptions and tick labels.
    pub const AXIS: u32 = 15;
    /// Legend entries and notes inside a panel.
    pub const LEGEND: u32 = 14;
    pub const SMALLEST: u32 = LEGEND;
    /// DejaVu Sans: 2,048 units per em, 2,384 from ascender to descender.
    pub const EM_PER_SIZE: f64 = 2048.0 / 2384.0;
}

/// Where `panels` panels go: rows × columns of equal cells.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Grid {
    pub panels: usize,
    pub rows: usize,
    pub cols: usize,
}

impl Grid {
    pub fn of(panels: usize) -> Self {
        let cols = panels.clamp(1, MAX_COLS);
        Grid { panels, rows: panels.div_ceil(cols).max(1), cols }
    }

    /// (row, column) of panel `index`, in reading order.
    pub fn cell(&self, index: usize) -> (usize, usize) {
        (index / self.cols, index % self.cols)
    }

    /// The figure's size with a legend strip `legend_height` px tall below the panels.
    pub fn size(&self, legend_height: u32) -> (u32, u32) {
        (READ_WIDTH, TITLE_HEIGHT + self.rows as u32 * PANEL_HEIGHT + legend_height)
    }

    /// Draws the white background and the title on `root`, and returns
    /// each panel's area in order and the legend strip below them.
    pub fn split<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, title: &str) -> Result<(Vec<DrawingArea<DB, Shift>>, DrawingArea<DB, Shift>), String>
    where
        DB::ErrorType: 'static,
    {
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        root.fill(&WHITE).map_err(err)?;
        let (title_area, rest) = root.split_vertically(TITLE_HEIGHT);
        // A long title is set smaller rather than cut at the edges.
        let mut size = font::TITLE;
        while size > font::SMALLEST && title_area.estimate_text_size(title, &("sans-serif", size).into_text_style(&title_area)).map_err(err)?.0 + 20 > READ_WIDTH {
            size -= 1;
        }
        let style = ("sans-serif", size).into_font().color(&BLACK).pos(Pos::new(HPos::Center, VPos::Center));
        title_area.draw(&Text::new(title.to_string(), (READ_WIDTH as i32 / 2, TITLE_HEIGHT as i32 / 2), style)).map_err(err)?;
        let (grid, legend) = rest.split_vertically(self.rows as u32 * PANEL_HEIGHT);
        let mut areas = grid.split_evenly((self.rows, self.cols));
        areas.truncate(self.panels);
        Ok((areas, legend))
    }
}

/// A panel's chart builder: its caption, margins and label areas as every figure sets them.
pub fn chart_builder<'a, 'b, DB: DrawingBackend>(area: &'a DrawingArea<DB, Shift>, caption: &str) -> ChartBuilder<'a, 'b, DB> {
    let mut builder = ChartBuilder::on(area);
    builder.caption(caption, ("sans-serif", font::CAPTION)).margin(10).x_label_area_size(48).y_label_area_size(72);
    builder
}

/// A panel's mesh: grid colours and fonts as every figure sets them; the
/// caller adds its axis descriptions and formatters.
pub fn style_mesh<X: plotters::coord::ranged1d::Ranged, Y: plotters::coord::ranged1d::Ranged, DB: DrawingBackend>(mesh: &mut plotters::chart::MeshStyle<'_, '_, X, Y, DB>) {
    mesh.bold_line_style(RGBColor(215, 215, 215))
        .light_line_style(RGBColor(240, 240, 240))
        .max_light_lines(1)
        .label_style(("sans-serif", font::AXIS))
        .axis_desc_style(("sans-serif", font::AXIS));
}

/// A legend entry of a shared legend strip: its sample stroke, colour and text.
pub struct LegendItem {
    pub label: String,
    pub color: RGBColor,
    pub stroke: LegendStroke,
}

#[derive(Clone, Copy)]
pub enum LegendStroke {
    Solid,
    Thin,
    Dashed,
    Dotted,
    Dot,
}

/// Height of one legend line, and the width given to each entry (three to a row).
const LEGEND_LINE: u32 = 24;
const LEGEND_ENTRY: u32 = 330;

/// The height of the strip `items` need (none for no items).
pub fn legend_height(items: usize) -> u32 {
    if items == 0 {
        return 0;
    }
    let per_row = (READ_WIDTH / LEGEND_ENTRY).max(1) as usize;
    items.div_ceil(per_row) as u32 * LEGEND_LINE + 12
}

/// The shared legend, in the strip below the panels: what every panel's
/// colours and strokes mean, so no legend covers a curve.
pub fn draw_legend_strip<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, items: &[LegendItem]) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let per_row = (READ_WIDTH / LEGEND_ENTRY).max(1) as usize;
    let font = ("sans-serif", font::LEGEND).into_font().color(&BLACK).pos(Pos::new(HPos::Left, VPos::Center));
    for (i, item) in items.iter().enumerate() {
        let x = 20 + (i % per_row) as i32 * LEGEND_ENTRY as i32;
        let y = (LEGEND_LINE / 2 + (i / per_row) as u32 * LEGEND_LINE) as i32 + 4;
        let sample = vec![(x, y), (x + 36, y)];
        let style = item.color.stroke_width(2);
        match item.stroke {
            LegendStroke::Solid => area.draw(&PathElement::new(sample, style)),
            LegendStroke::Thin => area.draw(&PathElement::new(sample, item.color.stroke_width(1))),
            LegendStroke::Dashed => area.draw(&DashedPathElement::new(sample, 7, 5, style)),
            LegendStroke::Dotted => area.draw(&DashedPathElement::new(sample, 2, 4, style)),
            LegendStroke::Dot => area.draw(&Circle::new((x + 18, y), 4, item.color.filled())),
        }
        .map_err(err)?;
        area.draw(&Text::new(item.label.clone(), (x + 44, y), font.clone())).map_err(err)?;
    }
    Ok(())
}

/// The legend of a panel's labelled series at `position`, inside the panel.
pub fn draw_panel_legend<'a, DB: DrawingBackend + 'a, CT: plotters::coord::CoordTranslate>(chart: &mut ChartContext<'a, DB, CT>, position: SeriesLabelPosition) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    chart
        .configure_series_labels()
        .position(position)
        .label_font(("sans-serif", font::LEGEND))
        .background_style(WHITE.mix(0.8))
        .border_style(RGBColor(200, 200, 200))
        .draw()
        .map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn six_panels_are_three_rows_of_two_at_the_read_width_in_reading_order() {
        let grid = Grid::of(6);
        assert_eq!((grid.rows, grid.cols), (3, 2));
        let (w, h) = grid.size(0);
        assert!(w <= READ_WIDTH, "{w} px wide");
        // The smallest text, scaled to the read width, is at least 11 px to the em.
        assert!(font::SMALLEST as f64 * font::EM_PER_SIZE * READ_WIDTH as f64 / w as f64 >= 11.0);
        assert_eq!(h, TITLE_HEIGHT + 3 * PANEL_HEIGHT);
        assert_eq!(Grid::of(1), Grid { panels: 1, rows: 1, cols: 1 });
        assert_eq!((Grid::of(3).rows, Grid::of(3).cols), (2, 2));
        assert_eq!(grid.cell(3), (1, 1));
        // The areas themselves: panel k at row k / 2, column k % 2.
        crate::font::register_font().unwrap();
        let mut buffer = vec![0u8; (w * h * 3) as usize];
        let root = BitMapBackend::with_buffer(&mut buffer, (w, h)).into_drawing_area();
        let (areas, _) = grid.split(&root, "a title").unwrap();
        assert_eq!(areas.len(), 6);
        for (k, area) in areas.iter().enumerate() {
            let (row, col) = grid.cell(k);
            let (x, y) = area.get_base_pixel();
            assert_eq!((x as u32, y as u32), (col as u32 * READ_WIDTH / 2, TITLE_HEIGHT + row as u32 * PANEL_HEIGHT), "panel {k}");
        }
    }
}
