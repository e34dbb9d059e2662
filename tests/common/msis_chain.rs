//! A test harness: the scanning-sonar pipeline of *Sonar-based FastSLAM in an Underwater Environment Using Walls as
//! Features* as plain function calls, without the runtime: simulator → SNR → wall candidates →
//! classifier → wall groups → FastSLAM, with the true pose at every beam.
//! `graphs/msis_fastslam.toml` runs the same steps as operators (the same code: each operator's own
//! step function); the tests and `benches/fastslam.rs` drive them directly.

use sonarflow_operators::classify::svm::Model;
use sonarflow_operators::msg::WallObservation;
use sonarflow_operators::msis::chain::beam_snr;
use sonarflow_operators::msis::wall_candidates::{Config as CandidatesConfig, WallCandidates};
use sonarflow_operators::msis::walls::{Config as WallsConfig, Grouper};
use sonarflow_operators::msis::{NOISE_BASE, NOISE_PER_M};
use sonarflow_operators::sim::msis::MsisSim;
use sonarflow_operators::slam::fastslam::{FastSlam, FastSlamConfig};
use sonarflow_operators::slam::fastslam_op::points_of;
use sonarflow_operators::sources::sim_msis::sonar_beam;
use sonarflow_runtime::Timestamp;

/// Which candidates count as walls.
#[derive(Clone, Copy)]
pub enum Labeller<'a> {
    /// The simulator's truth (a candidate within 1 m of the true wall range).
    Truth,
    /// A trained classifier (label 1 is a wall), as `classify.svm`.
    Svm(&'a Model),
}

/// What the chain makes of a simulated run.
#[derive(Clone, Debug)]
pub struct ChainRun {
    /// The wall groups, times in ns since the first beam.
    pub groups: Vec<WallObservation>,
    /// (time ns, true pose north, east, heading rad) at every beam.
    pub truth: Vec<(i64, [f64; 3])>,
}

/// Runs the simulator through the chain with each operator's default parameters.
pub fn chain(sim: &MsisSim, labeller: Labeller) -> ChainRun {
    let mut candidates = WallCandidates::with_config(CandidatesConfig::default());
    let mut grouper = Grouper::new(WallsConfig::default());
    let (mut groups, mut truth) = (Vec::new(), Vec::new());
    for k in 0..sim.beams() {
        let b = sim.beam(k);
        let t = Timestamp((b.time_s * 1e9).round() as i64);
        truth.push((t.0, b.pose));
        let beam = beam_snr(
            &sonar_beam(b, t, sim.sonar.bin_m, false),
            NOISE_BASE,
            NOISE_PER_M,
        );
        let Some(c) = candidates.candidate(&beam) else {
            continue;
        };
        let wall = match labeller {
            Labeller::Truth => c.truth_is_wall == Some(true),
            Labeller::Svm(m) => c.features.is_some_and(|f| m.predict(&f) == 1),
        };
        if wall {
            groups.extend(grouper.push(&c).0);
        }
    }
    groups.extend(grouper.finish().0);
    ChainRun { groups, truth }
}

/// The estimate after every group and its distance to the true position then.
#[derive(Clone, Debug, PartialEq)]
pub struct SlamRun {
    /// (time s, estimated pose, true pose).
    pub estimates: Vec<(f64, [f64; 3], [f64; 3])>,
}

impl SlamRun {
    /// Position error of each estimate, m.
    pub fn errors(&self) -> Vec<f64> {
        self.estimates
            .iter()
            .map(|(_, e, t)| ((e[0] - t[0]).powi(2) + (e[1] - t[1]).powi(2)).sqrt())
            .collect()
    }

    pub fn mean_error_m(&self) -> f64 {
        let e = self.errors();
        e.iter().sum::<f64>() / e.len().max(1) as f64
    }
}

/// Runs FastSLAM over the groups as `slam.fastslam` does, started at the first true pose (the
/// paper starts at its first GPS fix). Returns the filter too, for its map.
pub fn slam(run: &ChainRun, config: FastSlamConfig) -> (SlamRun, FastSlam) {
    let start = run.truth.first().map_or([0.0; 3], |t| t.1);
    let mut f = FastSlam::new(config, start);
    let mut last = run.groups.first().map_or(0, |g| g.time.0);
    let mut estimates = Vec::with_capacity(run.groups.len());
    let mut ti = 0;
    for g in &run.groups {
        f.predict((g.time.0 - last) as f64 * 1e-9);
        last = g.time.0;
        f.observe(&points_of(g));
        while ti + 1 < run.truth.len() && run.truth[ti + 1].0 <= g.time.0 {
            ti += 1;
        }
        estimates.push((g.time.0 as f64 * 1e-9, f.mean_pose().0, run.truth[ti].1));
    }
    (SlamRun { estimates }, f)
}
