//! The objects one by one, as the paper's Fig. 17 shows them: a row per object, and in it the
//! FLS-only cloud and the fused cloud from the side and from above, each cropped to the
//! object with its true outline, at one scale both ways.

use crate::msg::{CloudPoint, ObjectTruth, PointSource, SceneTruth};
use crate::sinks::ply::draw_view;
use image::RgbImage;
use plotters::prelude::*;

/// A panel's size, pixels.
const PANEL: (u32, u32) = (400, 330);

/// The figure of every object of `truth` in the two clouds.
pub fn render(
    truth: &SceneTruth,
    single: &[[f64; 3]],
    fused: &[[f64; 3]],
    title: &str,
) -> RgbImage {
    crate::font::register();
    let rows = truth.objects.len().max(1) as u32;
    let (w, h) = (4 * PANEL.0, rows * PANEL.1 + 40);
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        let (head, body) = root.split_vertically(40);
        let _ = head.draw(&Text::new(
            format!("{title}: each object from the side and from above (black: the truth)"),
            (12, 10),
            ("sans-serif", 20).into_font(),
        ));
        let panels = body.split_evenly((rows as usize, 4));
        for (k, o) in truth.objects.iter().enumerate() {
            let views = [
                (single, "FLS only", true),
                (fused, "fused", true),
                (single, "FLS only", false),
                (fused, "fused", false),
            ];
            for (j, (cloud, which, side)) in views.into_iter().enumerate() {
                let _ = panel(&panels[k * 4 + j], o, cloud, which, side);
            }
        }
        let _ = root.present();
    }
    RgbImage::from_raw(w, h, buf).expect("the buffer is w × h × 3")
}

/// One object in one cloud, from the side (the points across its width) or from above.
fn panel(
    area: &crate::sinks::figure::Area,
    o: &ObjectTruth,
    cloud: &[[f64; 3]],
    which: &str,
    side: bool,
) -> crate::sinks::figure::Drawn {
    let b = o.shape.bounds();
    let x = (b[0] - 0.8, b[1] + 0.3);
    // The panel's vertical extent at the horizontal's scale (the plot area is about 290 by
    // 200 pixels).
    let v_span = (x.1 - x.0) * 200.0 / 290.0;
    let v = if side {
        (-0.05, v_span - 0.05)
    } else {
        let c = (b[2] + b[3]) / 2.0;
        (c - v_span / 2.0, c + v_span / 2.0)
    };
    let points: Vec<CloudPoint> = cloud
        .iter()
        .filter(|p| p[0] >= x.0 && p[0] <= x.1)
        .filter(|p| {
            if side {
                p[1] >= b[2] && p[1] <= b[3]
            } else {
                p[1] >= v.0 && p[1] <= v.1
            }
        })
        .map(|&p| CloudPoint {
            p,
            source: PointSource::Fls,
            object: false,
        })
        .collect();
    let refs: Vec<&CloudPoint> = points.iter().collect();
    let scene = SceneTruth {
        time: sonarflow_runtime::Timestamp(0),
        objects: vec![o.clone()],
        experiment: 0,
        fls_tilt_deg: 0.0,
        fls_spread_deg: 0.0,
        altitude_m: 0.0,
    };
    let view = if side { "side" } else { "above" };
    draw_view(
        area,
        &format!("{}: {which}, {view}", o.name),
        &refs,
        Some(&scene),
        (x, v),
        side,
    )
}
