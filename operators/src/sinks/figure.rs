//! What the image figures share: the chart layout (title, axes with tick labels, optional
//! right axis), the pixels it takes around the plot area, and the grey key. Drawn with
//! `plotters` in the bundled font (`crate::font`).

use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

pub type Area<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;
pub type Chart<'a, 'b> =
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;
pub type Drawn = Result<(), Box<dyn std::error::Error>>;

/// The layout: a title, 70 pixels of axis labels below and left (and right with `right`).
pub fn layout<'a, 'b>(
    root: &'a Area<'b>,
    title: &str,
    x: (f64, f64),
    y: (f64, f64),
    right: bool,
) -> Result<Chart<'a, 'b>, Box<dyn std::error::Error>> {
    crate::font::register();
    Ok(ChartBuilder::on(root)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(70)
        .y_label_area_size(70)
        .right_y_label_area_size(if right { 70 } else { 0 })
        .build_cartesian_2d(x.0..x.1, y.0..y.1)?)
}

/// Pixels the layout takes around the plot area, (across, down): measured once by laying a
/// chart out on a probe area, so a raster can be given a plot area of exactly its size.
pub fn overhead(right: bool) -> (u32, u32) {
    static WITH: std::sync::OnceLock<(u32, u32)> = std::sync::OnceLock::new();
    static WITHOUT: std::sync::OnceLock<(u32, u32)> = std::sync::OnceLock::new();
    *(if right { &WITH } else { &WITHOUT }).get_or_init(|| {
        let (w, h) = (1000u32, 1000u32);
        let mut buf = vec![255u8; (w * h * 3) as usize];
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        let Ok(chart) = layout(&root, "probe", (-1.0, 1.0), (-1.0, 0.0), right) else {
            return (180, 150);
        };
        let (x, y) = chart.plotting_area().get_pixel_range();
        (w - (x.end - x.start) as u32, h - (y.end - y.start) as u32)
    })
}

/// The grey key at pixel (x, y): a ramp from no echo to the strongest, black marked as no data.
pub fn grey_key(root: &Area, x: i32, y: i32) -> Drawn {
    let font = ("sans-serif", 12).into_font();
    for i in 0..100 {
        let g = (i as f64 * 255.0 / 99.0).round() as u8;
        root.draw(&Rectangle::new(
            [(x + i, y), (x + i + 1, y + 10)],
            RGBColor(g, g, g).filled(),
        ))?;
    }
    root.draw(&Rectangle::new([(x, y), (x + 100, y + 10)], BLACK))?;
    root.draw(&Text::new("weak", (x - 34, y - 1), font.clone()))?;
    root.draw(&Text::new("strong echo", (x + 104, y - 1), font.clone()))?;
    root.draw(&Text::new("(black: no data)", (x, y + 13), font))?;
    Ok(())
}
