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
use sonarflow_operators::sss::blind_zone::remove_blind_zone;
use sonarflow_operators::sss::map::Config as MapConfig;
use sonarflow_operators::sss::mapper::{
    map_batch_in, map_batch_on, EquationCounts, Grid, Method, Workspace,
};
use sonarflow_operators::sss::normalize::normalize_side;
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
            normalize_side(&mut p.port, 6e-6);
            normalize_side(&mut p.starboard, 6e-6);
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

/// One column of the table: swaths; ours, kNN, ours on the footprint grid, and ours after
/// other memory traffic.
type Row = (usize, Duration, Duration, Duration, Duration);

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
    }
    g.finish();
}

/// The table: seven rounds, each mapping 100, 500 and 1000 swaths in turn with every variant
/// (kNN in the first three), so that all sizes meet the same state of this shared machine;
/// each figure is the best of its rounds.
fn table_rounds(all: &[SidescanPing], ws: &mut Workspace) -> Vec<Row> {
    let params = MapConfig::default();
    let sizes = [100usize, 500, 1000];
    let mut rows: Vec<Row> = sizes
        .map(|n| {
            (
                n,
                Duration::MAX,
                Duration::MAX,
                Duration::MAX,
                Duration::MAX,
            )
        })
        .to_vec();
    let mut junk = vec![0u8; 64 << 20];
    for round in 0..7u8 {
        for (row, &n) in rows.iter_mut().zip(&sizes) {
            let refs: Vec<&SidescanPing> = all[..n].iter().collect();
            row.1 = row.1.min(time(|| {
                map(&refs, Method::Proposed, ws);
            }));
            if round < 3 {
                row.2 = row.2.min(time(|| {
                    map(&refs, Method::Knn, ws);
                }));
            }
            row.3 = row.3.min(time(|| {
                map_batch_in(&refs, &params, 0, Method::Proposed, ws);
            }));
            evict(&mut junk, round);
            row.4 = row.4.min(time(|| {
                map(&refs, Method::Proposed, ws);
            }));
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
    line("kNN [20]", &|r| r.2);
    println!(
        "original probabilistic {:>9.1}         -         -",
        ms(t_orig)
    );
    line("ours", &|r| r.1);
    line("ours, footprint grid", &|r| r.3);
    line("ours, after 64 MB elsewhere", &|r| r.4);
    println!(
        "ours, freed memory to the kernel {:>9.1} {:>9.1} {:>9.1}",
        ms(default_alloc[0]),
        ms(default_alloc[1]),
        ms(default_alloc[2])
    );
    println!("paper, ours (i5)            67.1     322.0     908.0");
    let paper = [67.1, 322.0, 908.0];
    for (((n, ours, ..), p), plain) in rows.iter().zip(paper).zip(default_alloc) {
        println!(
            "ratio: paper / ours at n={n}: {:.1}x faster (target >= 10); {:.1}x with freed memory returned to the kernel",
            p / ms(*ours),
            p / ms(*plain)
        );
    }
    println!(
        "ratio: ours 1000 / ours 100 = {:.2} (target <= 11); {:.2} after 64 MB elsewhere",
        rows[2].1.as_secs_f64() / rows[0].1.as_secs_f64(),
        rows[2].4.as_secs_f64() / rows[0].4.as_secs_f64()
    );
    println!(
        "ratio: original / ours at n=100 = {:.0}x (target >= 100)",
        t_orig.as_secs_f64() / rows[0].1.as_secs_f64()
    );
}
