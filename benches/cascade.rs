//! Speed of the side-scan object cascade (`sss.cascade`, the cascade paper): one side of a
//! waterfall tile (256 pings × 256 pixels, the Iver2 log's 1024 bins averaged by 4) scanned
//! over the whole pyramid (0.5× to 16× the 24 × 14 window, step 1.25, stride 2 px) and
//! grouped. The baseline in the same run is the matched-template detector over the same
//! windows: one correlation per window, the cheapest detector that looks at every window.
//! Reported: windows per second, the ratio to the baseline, and pings per second (both sides)
//! against a 10 Hz side-scan.
//!
//! The cascade is the shipped model (`graphs/models/cascade_sss.json`, trained on the real
//! MILCO and SDVDs images); the tile is synthetic speckle with six echo-and-shadow objects,
//! so how early the model rejects a window is that of this tile, not of every seabed.

use criterion::Criterion;
use sonarflow_operators::cascade::image::Gray;
use sonarflow_operators::cascade::model::ScanParams;
use sonarflow_operators::cascade::op::read_model;
use sonarflow_operators::cascade::template::Template;
use sonarflow_operators::rng::Rng;
use std::hint::black_box;
use std::time::Duration;

#[path = "common/timing.rs"]
mod timing;
use timing::median_time;

/// A 256 × 256 tile of speckle with a few objects, as the synthetic training tiles.
fn tile() -> Gray {
    let mut rng = Rng::new(7);
    let mut img = Gray::new(256, 256);
    for v in &mut img.px {
        *v = (90.0 + 25.0 * rng.normal()).clamp(0.0, 255.0) as f32;
    }
    for k in 0..6 {
        let (x, y) = (30 + 35 * k, 20 + 38 * k);
        for j in y..y + 8 {
            for i in x..x + 15 {
                img.px[j * 256 + i] = if i < x + 3 { 230.0 } else { 15.0 };
            }
        }
    }
    img
}

fn main() {
    let model = read_model(std::path::Path::new("graphs/models/cascade_sss.json"))
        .unwrap_or_else(|e| panic!("the shipped model: {e}"));
    let img = tile();
    let scan = ScanParams::default();
    let template = Template::new(model.window_w, model.window_h);
    let mut c = Criterion::default()
        .configure_from_args()
        .without_plots()
        .measurement_time(Duration::from_secs(5));
    c.bench_function("cascade/scan 256x256", |b| {
        b.iter(|| black_box(model.detect(black_box(&img), &scan)))
    });
    c.bench_function("template/scan 256x256", |b| {
        b.iter(|| black_box(template.scan(black_box(&img), &scan, 0.5)))
    });
    c.final_summary();
    let windows = model.detect(&img, &scan).1.windows as f64;
    let t_cascade = median_time(|| drop(black_box(model.detect(&img, &scan))), 21);
    let t_template = median_time(|| drop(black_box(template.scan(&img, &scan, 0.5))), 21);
    let layers = model.stages.len();
    println!(
        "cascade: {layers} layers, {:.0} windows per side-tile, {:.2} M windows/s; template {:.2} M windows/s",
        windows,
        windows / t_cascade / 1e6,
        windows / t_template / 1e6
    );
    println!(
        "ratio: cascade time / template time = {:.2}",
        t_cascade / t_template
    );
    let pings_per_s = 256.0 / (2.0 * t_cascade);
    println!(
        "ratio: pings per second (both sides) / 10 Hz = {:.0} ({pings_per_s:.0} pings/s)",
        pings_per_s / 10.0
    );
}
