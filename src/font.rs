//! The font every picture draws its text with (figures, the report page's
//! charts, the clips' overlay): DejaVu Sans, registered with plotters once.

use std::path::PathBuf;
use std::sync::OnceLock;

use plotters::style::FontStyle;

use crate::Error;

/// Where `make assets` puts the font text is drawn with (from the matplotlib wheel).
pub fn font_path() -> PathBuf {
    crate::asset_dir().join("third_party/DejaVuSans.ttf")
}

static FONT: OnceLock<Result<(), String>> = OnceLock::new();

pub fn register_font() -> Result<(), Error> {
    FONT.get_or_init(|| {
        let path = font_path();
        let bytes = std::fs::read(&path).map_err(|e| format!("{}: {e} (run `make assets`)", path.display()))?;
        let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
        plotters::style::register_font("sans-serif", FontStyle::Normal, bytes)
            .map_err(|_| format!("{}: not a usable font", path.display()))
    })
    .clone()
    .map_err(Error::Results)
}

