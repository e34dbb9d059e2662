//! The paper's Table II and III side by side: map generation of 100, 500 and 1000 simulated
//! swaths at δ_m = 0.1 m with the paper's sonar (single thread), ours against the original
//! probabilistic method (every cell against every swath) and the kNN method, in one run; and
//! how often eq. (3), (5) and (8) are evaluated for 100 swaths.
//!
//! All three map the paper's grid: the swaths' positions plus the sonar's range on every side
//! (for 100 swaths the paper's is "617 · 655 cells with many empty cells"; ours is printed
//! beside it). Ours runs as the `sss.map` operator does, in working arrays kept from one map
//! to the next; the operator itself maps a tighter grid around the swaths' footprints, which
//! is also timed.
//!
//! Like the paper's ("all possible objects preallocated"), the table's runs reuse memory: glibc
//! is told to keep freed blocks (see `keep_freed_memory`); ours is also timed without that.
//!
//! The original method is measured on 100 swaths only: its cost is cells × swaths, and the
//! paper's own figure for 1000 swaths (91 s) would dominate the run.

use criterion::Criterion;
use sonarflow_operators::msg::SidescanPing;
use sonarflow_operators::sim::path::PathConfig;
use sonarflow_operators::sim::sidescan::{SideScanSim, SimConfig};
use sonarflow_operators::simd::Isa;
use sonarflow_operators::sss::blind_zone::remove_blind_zone;
use sonarflow_operators::sss::map::Config as MapConfig;
use sonarflow_operators::sss::mapper::{
    map_batch_in, map_batch_on, EquationCounts, Grid, Method, Workspace,
};
use sonarflow_operators::sss::normalize::{normalize_side, RobustFit};
use std::time::{Duration, Instant};

fn swaths(n: usize) -> Vec<SidescanPing> {
    let cfg = SimConfig {
        path: PathConfig::Waypoints {
            points: vec![[0.0, 0.0], [200.0, 0.0]],
        },
        ..SimConfig::default()
    };
    let mut sim = SideScanSim::new(cfg).expect("scenario");
    (0..n as u64)
        .map(|k| {
            let mut p = sim.ping(k).ping;
            remove_blind_zone(&mut p);
            normalize_side(&mut p.port, 6e-6, &RobustFit::default());
            normalize_side(&mut p.starboard, 6e-6, &RobustFit::default());
            p
        })
        .collect()
}

/// The paper's map area: positions plus range + 1 m on every side.
fn paper_grid(pings: &[&SidescanPing]) -> Grid {
    let range = pings.iter().map(|p| p.range_m).fold(0.0, f64::max);
    Grid::around_positions(pings, MapConfig::default().resolution_m, range + 1.0).expect("grid")
}

/// One map on the paper's grid, in `ws`.
fn map(pings: &[&SidescanPing], method: Method, ws: &mut Workspace) -> EquationCounts {
    let params = MapConfig::default();
    let (_, counts) = map_batch_on(pings, paper_grid(pings), &params, 0, method, ws).expect("map");
    counts
}

fn best_of(k: usize, mut f: impl FnMut()) -> Duration {
    (0..k)
        .map(|_| {
            let t0 = Instant::now();
            f();
            t0.elapsed()
        })
        .min()
        .unwrap_or_default()
}

/// One column of the table: the best time of each variant for `n` swaths.
struct Row {
    n: usize,
    ours: Duration,
    knn: Duration,
    footprint: Duration,
    /// Ours after other memory traffic.
    evicted: Duration,
    /// Ours with the vectorised loops' scalar reference code, and with the chunked loops
    /// built for the baseline instructions only (SSE2 on x86-64).
    scalar: Duration,
    baseline: Duration,
    /// Ours in the rounds of `scalar` and `baseline`.
    ours_again: Duration,
}

/// Writes 64 MB elsewhere, so that no cache private to the core holds the next map's
/// arrays, as in the operator's stream, where other operators run between maps. (This
/// machine's shared last-level cache may still hold some of them.)
fn evict(junk: &mut [u8], round: u8) {
    for x in junk.iter_mut() {
        *x = x.wrapping_add(round);
    }
    std::hint::black_box(junk);
}

fn time(f: impl FnOnce()) -> Duration {
    let t0 = Instant::now();
    f();
    t0.elapsed()
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

/// The paper times map generation "with all possible objects preallocated, as would be in
/// real life implementations". Here each map's output arrays are allocated anew, and glibc
/// hands multi-megabyte blocks back to the kernel when they are freed, so the next map faults
/// them in again (about 1500 page faults for a 100-swath map). This tells glibc to keep freed
/// memory for reuse instead, for every method alike; ours is also timed before it.
fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt is thread-safe and only changes two of the allocator's thresholds.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 1 << 30);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 1 << 30);
    }
}

fn main() {
    let mut c = Criterion::default().configure_from_args();
    let all = swaths(1000);
    let mut ws = Workspace::default();
    let default_alloc: Vec<Duration> = [100usize, 500, 1000]
        .iter()
        .map(|&n| {
            let refs: Vec<&SidescanPing> = all[..n].iter().collect();
            best_of(5, || {
                map(&refs, Method::Proposed, &mut ws);
            })
        })
        .collect();
    keep_freed_memory();
    criterion_rows(&mut c, &all);
    c.final_summary();
    let refs100: Vec<&SidescanPing> = all[..100].iter().collect();
    let t_orig = best_of(1, || {
        map(&refs100, Method::Original, &mut ws);
    });
    let rows = table_rounds(&all, &mut ws);
    print_table2(&rows, &default_alloc, t_orig, &paper_grid(&refs100));
    let ours = map(&refs100, Method::Proposed, &mut ws);
    let orig = map(&refs100, Method::Original, &mut ws);
    println!("\nTable III analogue (100 swaths)     (3)        (5)        (8)");
    println!(
        "original probabilistic     {:>10} {:>10} {:>10}",
        orig.eq3, orig.eq5, orig.eq8
    );
    println!(
        "ours                       {:>10} {:>10} {:>10}",
        ours.eq3, ours.eq5, ours.eq8
    );
}

/// Criterion's own figures for each size, each variant timed on its own.
fn criterion_rows(c: &mut Criterion, all: &[SidescanPing]) {
    let params = MapConfig::default();
    let mut g = c.benchmark_group("sss_map");
    g.sample_size(10);
    g.measurement_time(Duration::from_secs(5));
    for n in [100usize, 500, 1000] {
        let refs: Vec<&SidescanPing> = all[..n].iter().collect();
        let mut ws = Workspace::default();
        g.bench_function(format!("ours_{n}"), |b| {
            b.iter(|| map(&refs, Method::Proposed, &mut ws))
        });
        g.bench_function(format!("knn_{n}"), |b| {
            b.iter(|| map(&refs, Method::Knn, &mut ws))
        });
        g.bench_function(format!("ours_footprint_grid_{n}"), |b| {
            b.iter(|| map_batch_in(&refs, &params, 0, Method::Proposed, &mut ws))
        });
        let mut scalar = Workspace::with_isa(Isa::Scalar);
        g.bench_function(format!("ours_scalar_{n}"), |b| {
            b.iter(|| map(&refs, Method::Proposed, &mut scalar))
        });
    }
    g.finish();
}

/// The table: seven rounds, each mapping 100, 500 and 1000 swaths in turn with every variant
/// (kNN in the first three), so that all sizes meet the same state of this shared machine;
/// each figure is the best of its rounds.
fn table_rounds(all: &[SidescanPing], ws: &mut Workspace) -> Vec<Row> {
    let params = MapConfig::default();
    let mut rows: Vec<Row> = [100usize, 500, 1000]
        .map(|n| Row {
            n,
            ours: Duration::MAX,
            knn: Duration::MAX,
            footprint: Duration::MAX,
            evicted: Duration::MAX,
            scalar: Duration::MAX,
            baseline: Duration::MAX,
            ours_again: Duration::MAX,
        })
        .into();
    let mut junk = vec![0u8; 64 << 20];
    let mut scalar = Workspace::with_isa(Isa::Scalar);
    let mut baseline = Workspace::with_isa(Isa::Baseline);
    let best = |d: &mut Duration, f: &mut dyn FnMut()| *d = (*d).min(time(f));
    for round in 0..7u8 {
        for row in rows.iter_mut() {
            let refs: Vec<&SidescanPing> = all[..row.n].iter().collect();
            best(&mut row.ours, &mut || {
                map(&refs, Method::Proposed, ws);
            });
            if round < 3 {
                best(&mut row.knn, &mut || {
                    map(&refs, Method::Knn, ws);
                });
            }
            best(&mut row.footprint, &mut || {
                map_batch_in(&refs, &params, 0, Method::Proposed, ws);
            });
            evict(&mut junk, round);
            best(&mut row.evicted, &mut || {
                map(&refs, Method::Proposed, ws);
            });
        }
    }
    // The instruction sets in rounds of their own, each in its own workspace, beside ours
    // again, so that their arrays do not evict ours from the caches in the table's rounds.
    for _ in 0..5 {
        for row in rows.iter_mut() {
            let refs: Vec<&SidescanPing> = all[..row.n].iter().collect();
            best(&mut row.scalar, &mut || {
                map(&refs, Method::Proposed, &mut scalar);
            });
            best(&mut row.baseline, &mut || {
                map(&refs, Method::Proposed, &mut baseline);
            });
            best(&mut row.ours_again, &mut || {
                map(&refs, Method::Proposed, ws);
            });
        }
    }
    rows
}

/// Table II beside the paper's, and the ratios the targets are stated in.
fn print_table2(rows: &[Row], default_alloc: &[Duration], t_orig: Duration, g100: &Grid) {
    println!(
        "\nTable II analogue (ms), paper's grid ({} x {} cells for 100 swaths; paper 617 x 655)",
        g100.rows, g100.cols
    );
    println!("                          n=100     n=500    n=1000");
    let line = |name: &str, f: &dyn Fn(&Row) -> Duration| {
        println!(
            "{name:<22} {:>9.1} {:>9.1} {:>9.1}",
            ms(f(&rows[0])),
            ms(f(&rows[1])),
            ms(f(&rows[2]))
        );
    };
    line("kNN [20]", &|r| r.knn);
    println!(
        "original probabilistic {:>9.1}         -         -",
        ms(t_orig)
    );
    line(&format!("ours ({})", Isa::selected()), &|r| r.ours);
    line("ours, footprint grid", &|r| r.footprint);
    line("ours, after 64 MB elsewhere", &|r| r.evicted);
    println!(
        "ours, freed memory to the kernel {:>9.1} {:>9.1} {:>9.1}",
        ms(default_alloc[0]),
        ms(default_alloc[1]),
        ms(default_alloc[2])
    );
    println!("paper, ours (i5)            67.1     322.0     908.0");
    println!("in rounds of their own:");
    line(&format!("ours ({})", Isa::selected()), &|r| r.ours_again);
    line("ours, scalar", &|r| r.scalar);
    line("ours, baseline (SSE2)", &|r| r.baseline);
    let paper = [67.1, 322.0, 908.0];
    for ((r, p), plain) in rows.iter().zip(paper).zip(default_alloc) {
        println!(
            "ratio: paper / ours at n={}: {:.1}x faster (target >= 10); {:.1}x with freed memory returned to the kernel; {:.1}x scalar",
            r.n,
            p / ms(r.ours),
            p / ms(*plain),
            p / ms(r.scalar)
        );
    }
    for r in rows {
        println!(
            "ratio: scalar / {} at n={}: {:.2}; scalar / baseline: {:.2} (rounds of their own)",
            Isa::selected(),
            r.n,
            r.scalar.as_secs_f64() / r.ours_again.as_secs_f64(),
            r.scalar.as_secs_f64() / r.baseline.as_secs_f64()
        );
    }
    let ratio = |f: fn(&Row) -> Duration| f(&rows[2]).as_secs_f64() / f(&rows[0]).as_secs_f64();
    println!(
        "ratio: ours 1000 / ours 100 = {:.2} (target <= 11); {:.2} after 64 MB elsewhere",
        ratio(|r| r.ours),
        ratio(|r| r.evicted)
    );
    println!(
        "ratio: original / ours at n=100 = {:.0}x (target >= 100)",
        t_orig.as_secs_f64() / rows[0].ours.as_secs_f64()
    );
}
