//! Output formats: each a [`Report`] that writes what it can of a rendered
//! table or figure (Markdown, LaTeX, CSV, PNG, SVG), as criterion.rs's
//! reports do. A report's methods default to doing nothing; [`Reports`] hands each
//! call on to every enabled output, so a caller names the formats and a
//! folder, never a file path.

use std::path::{Path, PathBuf};

use super::layout::{draw_legend_strip, legend_height, Grid, LegendItem};
use crate::Error;

/// A chart that draws itself on a plotters backend of each kind.
pub trait Chart {
    fn draw_png(&self, path: &Path) -> Result<(), String>;
    fn draw_svg(&self, path: &Path) -> Result<(), String>;
}

/// One panel of a figure, drawn onto its area of the grid, on whichever backend.
pub trait DrawPanel {
    fn draw_panel<DB: plotters::prelude::DrawingBackend>(&self, area: &plotters::prelude::DrawingArea<DB, plotters::coord::Shift>) -> Result<(), String>
    where
        DB::ErrorType: 'static;
}

/// A titled figure of panels in [`Grid`]'s layout, with the legend they
/// share (none: each panel draws its own): a [`Chart`] on every backend.
pub struct Panels<P> {
    pub title: String,
    pub panels: Vec<P>,
    pub legend: Vec<LegendItem>,
}

impl<P: DrawPanel> Panels<P> {
    /// The figure's size in pixels.
    pub fn size(&self) -> (u32, u32) {
        Grid::of(self.panels.len()).size(legend_height(self.legend.len()))
    }

    fn draw<DB: plotters::prelude::DrawingBackend>(&self, root: plotters::prelude::DrawingArea<DB, plotters::coord::Shift>) -> Result<(), String>
    where
        DB::ErrorType: 'static,
    {
        let (areas, legend) = Grid::of(self.panels.len()).split(&root, &self.title)?;
        draw_legend_strip(&legend, &self.legend)?;
        for (area, panel) in areas.iter().zip(&self.panels) {
            panel.draw_panel(area)?;
        }
        root.present().map_err(|e| e.to_string())
    }
}

impl<P: DrawPanel> Chart for Panels<P> {
    fn draw_png(&self, path: &Path) -> Result<(), String> {
        use plotters::prelude::IntoDrawingArea;
        self.draw(plotters::prelude::BitMapBackend::new(path, self.size()).into_drawing_area())
    }

    fn draw_svg(&self, path: &Path) -> Result<(), String> {
        use plotters::prelude::IntoDrawingArea;
        self.draw(plotters::prelude::SVGBackend::new(path, self.size()).into_drawing_area())
    }
}

/// A table: its Markdown, its LaTeX, and its cells as CSV.
pub struct Table {
    pub markdown: String,
    pub latex: String,
    pub csv: String,
}

/// A figure: its chart, and its numbers as Markdown and (where they are a
/// table of their own) as CSV.
pub struct Figure {
    pub chart: Box<dyn Chart>,
    pub markdown: String,
    pub csv: Option<String>,
}

/// CSV text: a header line, then one line per row; a field with a comma, a
/// quote or a line break is quoted.
pub fn csv_text(header: &[&str], rows: impl IntoIterator<Item = Vec<String>>) -> String {
    let field = |f: &str| if f.contains([',', '"', '\n']) { format!("\"{}\"", f.replace('"', "\"\"")) } else { f.to_string() };
    let mut out = header.join(",") + "\n";
    for row in rows {
        out += &row.iter().map(|f| field(f)).collect::<Vec<_>>().join(",");
        out.push('\n');
    }
    out
}

/// One output format. `name` is the file stem (the entry's id); each
/// method returns the file it wrote, if it wrote one.
pub trait Report {
    fn table(&self, _name: &str, _table: &Table) -> Result<Option<PathBuf>, Error> {
        Ok(None)
    }

    fn figure(&self, _name: &str, _figure: &Figure) -> Result<Option<PathBuf>, Error> {
        Ok(None)
    }
}

fn write(path: PathBuf, text: &str) -> Result<Option<PathBuf>, Error> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|e| Error::Results(format!("{}: {e}", dir.display())))?;
    }
    std::fs::write(&path, text).map_err(|e| Error::Results(format!("{}: {e}", path.display())))?;
    Ok(Some(path))
}

fn draw(dir: &Path, name: &str, ext: &str, draw: impl FnOnce(&Path) -> Result<(), String>) -> Result<Option<PathBuf>, Error> {
    std::fs::create_dir_all(dir).map_err(|e| Error::Results(format!("{}: {e}", dir.display())))?;
    let path = dir.join(format!("{name}.{ext}"));
    draw(&path).map_err(|e| Error::Results(format!("{}: {e}", path.display())))?;
    Ok(Some(path))
}

/// `<dir>/<name>.md`: a table, or a figure's numbers.
pub struct Markdown(pub PathBuf);

impl Report for Markdown {
    fn table(&self, name: &str, table: &Table) -> Result<Option<PathBuf>, Error> {
        write(self.0.join(format!("{name}.md")), &table.markdown)
    }

    fn figure(&self, name: &str, figure: &Figure) -> Result<Option<PathBuf>, Error> {
        write(self.0.join(format!("{name}.md")), &figure.markdown)
    }
}

/// `<dir>/<name>.tex`: a table as a LaTeX tabular.
pub struct Latex(pub PathBuf);

impl Report for Latex {
    fn table(&self, name: &str, table: &Table) -> Result<Option<PathBuf>, Error> {
        write(self.0.join(format!("{name}.tex")), &table.latex)
    }
}

/// `<dir>/<name>.csv`: a table's cells, or a figure's numbers.
pub struct Csv(pub PathBuf);

impl Report for Csv {
    fn table(&self, name: &str, table: &Table) -> Result<Option<PathBuf>, Error> {
        write(self.0.join(format!("{name}.csv")), &table.csv)
    }

    fn figure(&self, name: &str, figure: &Figure) -> Result<Option<PathBuf>, Error> {
        match &figure.csv {
            Some(csv) => write(self.0.join(format!("{name}.csv")), csv),
            None => Ok(None),
        }
    }
}

/// `<dir>/<name>.png`: a figure as a bitmap.
pub struct Png(pub PathBuf);

impl Report for Png {
    fn figure(&self, name: &str, figure: &Figure) -> Result<Option<PathBuf>, Error> {
        draw(&self.0, name, "png", |p| figure.chart.draw_png(p))
    }
}

/// `<dir>/<name>.svg`: a figure as vector graphics.
pub struct Svg(pub PathBuf);

impl Report for Svg {
    fn figure(&self, name: &str, figure: &Figure) -> Result<Option<PathBuf>, Error> {
        draw(&self.0, name, "svg", |p| figure.chart.draw_svg(p))
    }
}

/// Every enabled output, called in turn; the files written, in order.
pub struct Reports {
    outputs: Vec<Box<dyn Report>>,
}

impl Reports {
    pub fn new(outputs: Vec<Box<dyn Report>>) -> Self {
        Self { outputs }
    }

    /// A table's formats: Markdown, LaTeX and CSV in `dir`.
    pub fn tables(dir: &Path) -> Self {
        let d = || dir.to_path_buf();
        Self::new(vec![Box::new(Markdown(d())), Box::new(Latex(d())), Box::new(Csv(d()))])
    }

    /// A figure's formats: PNG, SVG, and its numbers as Markdown and CSV, in `dir`.
    pub fn figures(dir: &Path) -> Self {
        let d = || dir.to_path_buf();
        Self::new(vec![Box::new(Png(d())), Box::new(Svg(d())), Box::new(Markdown(d())), Box::new(Csv(d()))])
    }

    pub fn table(&self, name: &str, table: &Table) -> Result<Vec<PathBuf>, Error> {
        self.outputs.iter().filter_map(|o| o.table(name, table).transpose()).collect()
    }

    pub fn figure(&self, name: &str, figure: &Figure) -> Result<Vec<PathBuf>, Error> {
        self.outputs.iter().filter_map(|o| o.figure(name, figure).transpose()).collect()
    }
}
