//! The submap SLAM's two costly steps against the time a side-scan gives them (a ping every
//! 1/12 s in the simulator, the Iver2 log's rate is similar), and JCBB against the individual
//! compatibility baseline on the same problems:
//!
//! - one EKF update of a submap with 200 landmarks (a 403-dimensional state) by a batch of two
//!   observations (the Joseph form, as `slam.ssj` does it);
//! - one association of 10 observations with a submap of 20 landmarks (the default size) and
//!   of 200, the vehicle's uncertainty common to every prediction.

use criterion::Criterion;
use nalgebra::{DMatrix, DVector};
use sonarflow_operators::slam::jcbb::{self, Observation, Prediction, Problem};
use sonarflow_operators::slam::ssj::ekf_update;
use std::time::Duration;

#[path = "common/timing.rs"]
mod timing;

/// The simulator's ping period, seconds.
static PING_PERIOD_S: f64 = 1.0 / 12.0;

/// A state covariance, the landmarks' predictions and the observations.
type World = (DMatrix<f64>, Vec<Prediction>, Vec<Observation>);

/// A 2-D world of `n` landmarks on a grid 4 m apart: the state's covariance (vehicle 0.5 m σ,
/// landmarks 0.2 m), the predictions of every landmark from the vehicle at the origin, and
/// `m` observations of the first ones shifted by a common 0.6 m (the vehicle's error).
fn world(n: usize, m: usize) -> World {
    let dim = 2 + 2 * n;
    let mut p = DMatrix::identity(dim, dim) * 0.04;
    p[(0, 0)] = 0.25;
    p[(1, 1)] = 0.25;
    let side = (n as f64).sqrt().ceil() as usize;
    let pos = |j: usize| [4.0 * (j % side) as f64, 4.0 * (j / side) as f64];
    let preds = (0..n)
        .map(|j| {
            let mut h = DMatrix::zeros(2, dim);
            for a in 0..2 {
                h[(a, a)] = -1.0;
                h[(a, 2 + 2 * j + a)] = 1.0;
            }
            Prediction {
                h: DVector::from_vec(pos(j).to_vec()),
                jacobian: h,
            }
        })
        .collect();
    let obs = (0..m)
        .map(|k| {
            let [x, y] = pos(k * n / m.max(1));
            Observation {
                z: DVector::from_vec(vec![x + 0.6, y - 0.3]),
                r: DMatrix::identity(2, 2) * 0.01,
            }
        })
        .collect();
    (p, preds, obs)
}

fn problem_of<'a>(
    p: &'a DMatrix<f64>,
    preds: &'a [Prediction],
    obs: &'a [Observation],
) -> Problem<'a> {
    Problem {
        observations: obs,
        predictions: preds,
        covariance: p,
        confidence: 0.95,
    }
}

fn main() {
    let mut c = Criterion::default().without_plots().configure_from_args();
    let mut g = c.benchmark_group("ssj");
    g.sample_size(10);
    g.measurement_time(Duration::from_secs(3));

    // One EKF update: 200 landmarks, two observations.
    let (p200, preds, obs) = world(200, 2);
    let x = DVector::zeros(p200.nrows());
    let mut h = DMatrix::zeros(4, p200.nrows());
    h.view_mut((0, 0), (2, p200.nrows()))
        .copy_from(&preds[0].jacobian);
    h.view_mut((2, 0), (2, p200.nrows()))
        .copy_from(&preds[1].jacobian);
    let nu = DVector::from_vec(vec![obs[0].z[0] - preds[0].h[0], 0.1, 0.2, -0.1]);
    let r = DMatrix::identity(4, 4) * 0.01;
    let update = || {
        let (mut x, mut p) = (x.clone(), p200.clone());
        ekf_update(&mut x, &mut p, &nu, &h, &r);
        p[(0, 0)]
    };
    g.bench_function("ekf_update_200_landmarks", |b| b.iter(update));

    let problems: Vec<(usize, World)> = [20usize, 200].iter().map(|&n| (n, world(n, 10))).collect();
    for (n, (p, preds, obs)) in &problems {
        let problem = problem_of(p, preds, obs);
        g.bench_function(format!("jcbb_10_obs_{n}_landmarks"), |b| {
            b.iter(|| jcbb::jcbb(&problem).expect("jcbb"))
        });
        g.bench_function(format!("individual_10_obs_{n}_landmarks"), |b| {
            b.iter(|| jcbb::individual_compatibility(&problem).expect("ic"))
        });
    }
    g.finish();

    let t_update = timing::median_time(
        || {
            update();
        },
        21,
    );
    println!(
        "EKF update, 200 landmarks: {:.3} ms; ratio: update / ping period = {:.4}",
        t_update * 1e3,
        t_update / PING_PERIOD_S
    );
    for (n, (p, preds, obs)) in &problems {
        let problem = problem_of(p, preds, obs);
        let j = jcbb::jcbb(&problem).expect("jcbb");
        let t_j = timing::median_time(
            || {
                jcbb::jcbb(&problem).expect("jcbb");
            },
            11,
        );
        let t_ic = timing::median_time(
            || {
                jcbb::individual_compatibility(&problem).expect("ic");
            },
            11,
        );
        println!(
            "JCBB, 10 observations, {n} landmarks: {:.3} ms ({} nodes, {} pairings); individual compatibility {:.3} ms",
            t_j * 1e3,
            j.nodes,
            j.pairings(),
            t_ic * 1e3
        );
        println!(
            "ratio: JCBB ({n} landmarks) / ping period = {:.4}; JCBB / individual compatibility = {:.2}",
            t_j / PING_PERIOD_S,
            t_j / t_ic
        );
    }
}
