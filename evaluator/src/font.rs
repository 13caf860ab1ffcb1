//! The set-up every picture shares (the learner's plots, the evaluator's renders): a TrueType
//! font registered with plotters once per process.
//!
//! plotters draws text with `ab_glyph` from a font we register; we look for one on the system
//! (`LNT_FONT`, then DejaVu Sans or Liberation Sans at their usual Debian, Arch and Fedora
//! paths) so the repository carries no font file.

use std::sync::OnceLock;

/// The family name the plots ask plotters for.
pub const FONT: &str = "sans-serif";

const CANDIDATES: [&str; 5] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu-sans-fonts/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
    "/usr/share/fonts/liberation-sans/LiberationSans-Regular.ttf",
];

/// Registers a font for [`FONT`] once per process. The error names what was tried.
pub fn ensure_font() -> Result<(), String> {
    static LOADED: OnceLock<Result<(), String>> = OnceLock::new();
    LOADED
        .get_or_init(|| {
            let env = std::env::var("LNT_FONT").ok();
            let paths: Vec<&str> = env.iter().map(String::as_str).chain(CANDIDATES).collect();
            for path in &paths {
                if let Ok(bytes) = std::fs::read(path) {
                    let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                    if plotters::style::register_font(FONT, plotters::style::FontStyle::Normal, bytes).is_ok()
                    {
                        return Ok(());
                    }
                }
            }
            Err(format!(
                "no TrueType font for the plots (tried {}); install fonts-dejavu-core or set LNT_FONT",
                paths.join(", ")
            ))
        })
        .clone()
}
