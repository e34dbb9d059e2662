//! The font every figure's text is drawn in: DejaVu Sans, bundled (its licence beside it in
//! `assets/fonts/`), so no system font is needed.

/// Registers the bundled font with plotters once; plotters draws text only with a registered
/// font.
pub fn register() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let font = include_bytes!("../assets/fonts/DejaVuSans.ttf");
        // The bundled file is a valid font; a failure would only lose the text.
        let _ =
            plotters::style::register_font("sans-serif", plotters::style::FontStyle::Normal, font);
    });
}
