//! The precision-recall figure of [`super::detections`]: one curve per detector, recall across,
//! precision up, both 0-1, with a legend naming each curve and its average precision.

use super::detections::PrPoint;
use image::RgbImage;
use plotters::prelude::*;

const COLOURS: [RGBColor; 4] = [
    RGBColor(200, 40, 40),
    RGBColor(40, 90, 200),
    RGBColor(40, 150, 60),
    RGBColor(150, 90, 20),
];

/// `curves`: (label, points); `title` names the test set.
pub fn render(title: &str, curves: &[(String, Vec<PrPoint>)]) -> RgbImage {
    crate::font::register();
    let (w, h) = (720u32, 560u32);
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        let _ = draw(&root, title, curves);
        let _ = root.present();
    }
    RgbImage::from_raw(w, h, buf).expect("the buffer is w × h × 3")
}

fn draw(
    root: &DrawingArea<BitMapBackend, plotters::coord::Shift>,
    title: &str,
    curves: &[(String, Vec<PrPoint>)],
) -> Result<(), Box<dyn std::error::Error>> {
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 20))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(55)
        .build_cartesian_2d(0.0..1.0, 0.0..1.02)?;
    chart
        .configure_mesh()
        .x_desc("recall (fraction of labelled objects found)")
        .y_desc("precision (fraction of detections that are objects)")
        .label_style(("sans-serif", 14))
        .draw()?;
    for (k, (label, pts)) in curves.iter().enumerate() {
        let c = COLOURS[k % COLOURS.len()];
        let mut line: Vec<(f64, f64)> = pts.iter().map(|p| (p.recall, p.precision)).collect();
        line.sort_by(|a, b| a.0.total_cmp(&b.0));
        chart
            .draw_series(LineSeries::new(line, c.stroke_width(2)))?
            .label(label.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .position(SeriesLabelPosition::UpperRight)
        .draw()?;
    Ok(())
}
