//! Selective Submap Joining EKF-SLAM (SSJ) on point landmarks, the SLAM of the cascade paper
//! (001, Section II: "a sequence of local maps is built running a basic EKF SLAM algorithm …
//! the relative transformation between two consecutive submaps is stored in a relative
//! stochastic global map … loop hypotheses … confirmed by JCBB … two submaps sharing a high
//! number of features are fused and joined … finally the global level is updated").
//!
//! Frames: a local NED plane (x north, y east, heading ψ clockwise from north, radians
//! inside). A pose p ⊕ q composes as (x_p + R(ψ_p) t_q, ψ_p + ψ_q), R(ψ) the rotation from
//! the body (forward, starboard) to (north, east).
//!
//! - **Local maps.** Each submap is an EKF over (vehicle pose, landmarks) in the frame of the
//!   vehicle's pose when the submap began (so the vehicle starts at 0 with zero covariance).
//!   Prediction: the dead-reckoning increment (forward, starboard, Δψ) between two navigation
//!   messages, with noise growing with the distance travelled. Update: landmarks observed as
//!   points in the vehicle frame, z = R(ψ)ᵀ (l − p); associated by JCBB (or individual
//!   compatibility, the baseline) with the submap's landmarks; unpaired observations become
//!   new landmarks. A submap closes when it holds `max_landmarks` landmarks or the vehicle has
//!   travelled `max_distance_m` in it.
//! - **Global level.** The world poses of the submaps' origins, W₀ … W_k, one Gaussian: a
//!   closed submap's final vehicle pose T_k (its relative transformation, with covariance)
//!   gives W_{k+1} = W_k ⊕ T_k. This holds the same information as the chain of relative
//!   transformations the paper stores, in the form a loop update needs.
//! - **Loops.** When a submap closes, every earlier submap (but its predecessor) with a
//!   landmark within `loop_gate_m` (plus three σ of the two origins' relative uncertainty)
//!   of one of its own is a loop hypothesis. JCBB pairs the new submap's landmarks with the
//!   old one's through the relative pose T_ik = W_i⁻¹ ⊕ W_k, whose uncertainty is common to
//!   every pairing (that is what JCBB is for). A hypothesis with at least
//!   `min_loop_pairings` pairings is accepted: an EKF update of the global poses and the old
//!   submap's landmarks with the pairings as measurements.
//! - **Fusing.** Submaps sharing at least `fuse_pairings` landmarks have the pairs fused: one
//!   landmark in the output map (information-weighted). Approximation: the paper's joining
//!   builds one EKF from both submaps; here their states stay apart and only the output map
//!   and the global level are joined.
//!
//! Approximations, stated: the cross-covariance between a closed submap's final pose and its
//! landmarks, and between the global level and the landmarks, is dropped (as in the
//! hierarchical SLAM of Estrada et al. that the paper's global level follows); an observation
//! arrives a few seconds after the vehicle passed the landmark (a map batch), and is taken
//! relative to the current pose with the odometry noise of the distance since added.

use super::jcbb::{self, Observation, Prediction, Problem};
pub use super::pose2::{between, compose, observe};
use super::pose2::{rot, wrap};
use super::ssj_local::LocalMap;
pub use super::ssj_local::{ekf_update, PointObservation};
use crate::msg::{AssociationRecord, Pairing, SubmapInfo};
use nalgebra::{DMatrix, DVector, Matrix2, Matrix3, Vector2, Vector3};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// How observations are paired with landmarks.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Association {
    /// Joint compatibility branch and bound (the paper's).
    #[default]
    Jcbb,
    /// Individual compatibility, nearest neighbour first (the baseline).
    Individual,
}

/// Parameters of the SLAM (units in the names).
#[derive(Clone, Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct SsjConfig {
    /// A submap closes at this many landmarks. Default 20.
    pub max_landmarks: usize,
    /// … or after the vehicle travelled this far in it, metres. Default 150.
    pub max_distance_m: f64,
    /// Odometry noise: σ of the forward and starboard displacement per √metre travelled,
    /// metres. Default 0.03 (set on seeds 1-5 of `graphs/sss_slam.toml`, whose speed noise
    /// alone gives 0.012).
    pub odometry_sigma_m_per_sqrt_m: f64,
    /// σ of the heading change per √metre travelled, degrees. Default 0.2 (set on seeds 1-5
    /// of `graphs/sss_slam.toml`, whose heading walk is 0.16° per √metre at 1.5 m/s).
    pub odometry_sigma_heading_deg_per_sqrt_m: f64,
    /// σ of an observed landmark along the track, metres (the beam's footprint and the
    /// map's cell). Default 1.0.
    pub observation_sigma_along_m: f64,
    /// σ of an observed landmark across the track, metres (the map's cell and the height
    /// from the shadow). Default 0.5.
    pub observation_sigma_across_m: f64,
    /// Association: "jcbb" (default) or "individual".
    pub association: Association,
    /// Confidence of the compatibility gates. Default 0.95.
    pub confidence: f64,
    /// Pairs needed to accept a loop. Default 3.
    pub min_loop_pairings: usize,
    /// Pairs for which two submaps' common landmarks are fused. Default 5.
    pub fuse_pairings: usize,
    /// Loop hypotheses: submaps with landmarks this close (world frame), metres, plus three
    /// σ of the origins' relative position. Default 10.
    pub loop_gate_m: f64,
    /// `slam.ssj` only: the run's summary (submaps, loops, the map's error against `truth`)
    /// as JSON, relative to the graph file. Default none.
    pub json_path: Option<String>,
}

impl Default for SsjConfig {
    fn default() -> Self {
        SsjConfig {
            max_landmarks: 20,
            max_distance_m: 150.0,
            odometry_sigma_m_per_sqrt_m: 0.03,
            odometry_sigma_heading_deg_per_sqrt_m: 0.2,
            observation_sigma_along_m: 1.0,
            observation_sigma_across_m: 0.5,
            association: Association::Jcbb,
            confidence: 0.95,
            min_loop_pairings: 3,
            fuse_pairings: 5,
            loop_gate_m: 10.0,
            json_path: None,
        }
    }
}

impl SsjConfig {
    pub fn check(&self) -> Result<(), sonarflow_runtime::ConfigError> {
        use sonarflow_runtime::check;
        check::count_in("max_landmarks", self.max_landmarks as u64, 2, 500)?;
        check::in_range("max_distance_m", self.max_distance_m, 1.0, 100_000.0)?;
        check::positive(
            "odometry_sigma_m_per_sqrt_m",
            self.odometry_sigma_m_per_sqrt_m,
        )?;
        check::positive(
            "odometry_sigma_heading_deg_per_sqrt_m",
            self.odometry_sigma_heading_deg_per_sqrt_m,
        )?;
        check::positive("observation_sigma_along_m", self.observation_sigma_along_m)?;
        check::positive(
            "observation_sigma_across_m",
            self.observation_sigma_across_m,
        )?;
        check::in_open_range("confidence", self.confidence, 0.0, 1.0)?;
        check::count_in("min_loop_pairings", self.min_loop_pairings as u64, 1, 1000)?;
        check::count_in("fuse_pairings", self.fuse_pairings as u64, 1, 1000)?;
        check::positive("loop_gate_m", self.loop_gate_m)?;
        Ok(())
    }
}

/// A closed submap: its landmarks in its own frame, and its final vehicle pose (the relative
/// transformation to the next submap).
struct Submap {
    landmarks: Vec<Vector2<f64>>,
    cov: DMatrix<f64>,
    ids: Vec<u64>,
    start_time_ns: i64,
    end_time_ns: i64,
}

impl Submap {
    fn landmark_cov(&self, j: usize) -> Matrix2<f64> {
        self.cov.fixed_view::<2, 2>(2 * j, 2 * j).into_owned()
    }
}

/// A landmark's world position and covariance as one submap has it.
type Sighting = (Vector2<f64>, Matrix2<f64>);

/// One landmark of the output map, in the world frame.
#[derive(Clone, Debug, PartialEq)]
pub struct WorldLandmark {
    pub id: u64,
    pub north_m: f64,
    pub east_m: f64,
    /// (north², north·east, east²), m².
    pub cov_m2: [f64; 3],
    /// Submaps it was seen in.
    pub submaps: u32,
}

/// The whole SLAM: the current local map, the closed submaps and the global level.
pub struct Ssj {
    c: SsjConfig,
    local: LocalMap,
    local_start_ns: i64,
    submaps: Vec<Submap>,
    /// World poses of the submaps' origins (3 each: the closed ones and the current one).
    g: DVector<f64>,
    gp: DMatrix<f64>,
    next_id: u64,
    /// Landmark id → the id it was fused into.
    fused_into: std::collections::BTreeMap<u64, u64>,
    records: Vec<AssociationRecord>,
    /// Interpretation-tree nodes of every association so far.
    pub nodes_total: u64,
    /// Loop hypotheses tried, accepted and fused so far.
    loops: (usize, usize, usize),
}

impl Ssj {
    /// A SLAM whose first submap starts at `origin` (north m, east m, heading rad), known.
    pub fn new(c: SsjConfig, origin: Vector3<f64>, time_ns: i64) -> Ssj {
        Ssj {
            c,
            local: LocalMap::new(),
            local_start_ns: time_ns,
            submaps: Vec::new(),
            g: DVector::from_column_slice(origin.as_slice()),
            gp: DMatrix::zeros(3, 3),
            next_id: 0,
            fused_into: Default::default(),
            records: Vec::new(),
            nodes_total: 0,
            loops: (0, 0, 0),
        }
    }

    fn origin(&self, k: usize) -> Vector3<f64> {
        Vector3::new(self.g[3 * k], self.g[3 * k + 1], self.g[3 * k + 2])
    }

    fn current(&self) -> usize {
        self.submaps.len()
    }

    /// The odometry step (forward m, starboard m, Δψ rad) since the last one.
    pub fn predict(&mut self, u: Vector3<f64>) {
        let dist = (u.x * u.x + u.y * u.y).sqrt();
        let s = self.c.odometry_sigma_m_per_sqrt_m;
        let sh = self.c.odometry_sigma_heading_deg_per_sqrt_m.to_radians();
        let q = Matrix3::from_diagonal(&Vector3::new(s * s * dist, s * s * dist, sh * sh * dist));
        self.local.predict(u, q);
    }

    /// The vehicle's world pose and its covariance (3 × 3).
    pub fn pose(&self) -> (Vector3<f64>, Matrix3<f64>) {
        let k = self.current();
        let (w, jw, jl) = compose(self.origin(k), self.local.pose());
        let sw = self.gp.fixed_view::<3, 3>(3 * k, 3 * k).into_owned();
        let sl = self.local.p.fixed_view::<3, 3>(0, 0).into_owned();
        (w, jw * sw * jw.transpose() + jl * sl * jl.transpose())
    }

    /// The observation noise of a landmark seen `along_m` behind the vehicle: the detector's,
    /// plus the odometry's over the distance since it was abeam.
    pub fn observation_noise(&self, along_m: f64) -> Matrix2<f64> {
        let s = self.c.odometry_sigma_m_per_sqrt_m;
        let lag = s * s * along_m.abs();
        Matrix2::new(
            self.c.observation_sigma_along_m.powi(2) + lag,
            0.0,
            0.0,
            self.c.observation_sigma_across_m.powi(2) + lag,
        )
    }

    fn associate(
        &self,
        obs: &[Observation],
        preds: &[Prediction],
        p: &DMatrix<f64>,
    ) -> jcbb::Association {
        let problem = Problem {
            observations: obs,
            predictions: preds,
            covariance: p,
            confidence: self.c.confidence,
        };
        let r = match self.c.association {
            Association::Jcbb => jcbb::jcbb(&problem),
            Association::Individual => jcbb::individual_compatibility(&problem),
        };
        // The dimensions are ours, consistent by construction.
        r.unwrap_or(jcbb::Association {
            pairs: vec![None; obs.len()],
            joint_nis: 0.0,
            nodes: 0,
        })
    }

    /// One batch of detections (observed from the current pose): associated, the map
    /// updated, new landmarks added; the submap closed if it is full. Returns the ids the
    /// detections were given (a landmark's id when paired).
    pub fn observe(&mut self, batch: &[PointObservation], time_ns: i64) -> Vec<u64> {
        if batch.is_empty() {
            return Vec::new();
        }
        let obs: Vec<Observation> = (batch.iter())
            .map(|o| Observation {
                z: DVector::from_column_slice(o.z.as_slice()),
                r: DMatrix::from_column_slice(2, 2, o.r.as_slice()),
            })
            .collect();
        let preds: Vec<Prediction> = (0..self.local.n_landmarks())
            .map(|j| self.local.prediction(j))
            .collect();
        let a = self.associate(&obs, &preds, &self.local.p.clone());
        self.nodes_total += a.nodes;
        let pairs: Vec<(PointObservation, usize)> = (batch.iter().zip(&a.pairs))
            .filter_map(|(o, j)| j.map(|j| (*o, j)))
            .collect();
        self.local.update(&pairs);
        let mut ids = Vec::with_capacity(batch.len());
        let mut record = AssociationRecord {
            kind: "local".into(),
            submap: self.current(),
            other_submap: None,
            observations: batch.len(),
            pairs: Vec::new(),
            joint_nis: a.joint_nis,
            nodes: a.nodes,
            accepted: true,
            fused: false,
        };
        for (o, j) in batch.iter().zip(&a.pairs) {
            match j {
                Some(j) => {
                    let id = self.local.ids[*j];
                    record.pairs.push(Pairing {
                        observation: o.id,
                        landmark: id,
                    });
                    ids.push(id);
                }
                None => {
                    let id = self.next_id;
                    self.next_id += 1;
                    self.local.add(o, id);
                    ids.push(id);
                }
            }
        }
        self.records.push(record);
        if self.local.n_landmarks() >= self.c.max_landmarks {
            self.close(time_ns);
        }
        ids
    }

    /// Closes the current submap when the vehicle has travelled far enough in it.
    pub fn tick(&mut self, time_ns: i64) {
        if self.local.travelled_m >= self.c.max_distance_m {
            self.close(time_ns);
        }
    }

    /// Closes the current submap: stored, the next one's origin appended to the global level
    /// (W_{k+1} = W_k ⊕ T_k), loops searched and closed.
    pub fn close(&mut self, time_ns: i64) {
        let local = std::mem::replace(&mut self.local, LocalMap::new());
        let n = local.n_landmarks();
        let t = local.pose();
        let st = local.p.fixed_view::<3, 3>(0, 0).into_owned();
        let k = self.current();
        let (w, jw, jt) = compose(self.origin(k), t);
        let dim = self.g.len();
        let mut g = DVector::zeros(dim + 3);
        g.rows_mut(0, dim).copy_from(&self.g);
        g.fixed_rows_mut::<3>(dim).copy_from(&w);
        let mut gp = DMatrix::zeros(dim + 3, dim + 3);
        gp.view_mut((0, 0), (dim, dim)).copy_from(&self.gp);
        let rows_k = self.gp.view((3 * k, 0), (3, dim)).into_owned();
        let cross = jw * rows_k; // 3 × dim
        gp.view_mut((dim, 0), (3, dim)).copy_from(&cross);
        gp.view_mut((0, dim), (dim, 3))
            .copy_from(&cross.transpose());
        let skk = self.gp.fixed_view::<3, 3>(3 * k, 3 * k).into_owned();
        let snew = jw * skk * jw.transpose() + jt * st * jt.transpose();
        gp.view_mut((dim, dim), (3, 3)).copy_from(&snew);
        self.g = g;
        self.gp = gp;
        let landmarks = (0..n).map(|j| local.landmark(j)).collect();
        let cov = local.p.view((3, 3), (2 * n, 2 * n)).into_owned();
        self.submaps.push(Submap {
            landmarks,
            cov,
            ids: local.ids,
            start_time_ns: self.local_start_ns,
            end_time_ns: time_ns,
        });
        self.local_start_ns = time_ns;
        if n > 0 {
            self.close_loops(k);
        }
    }

    /// Loop hypotheses for the just-closed submap `k` against every earlier one but its
    /// predecessor; each confirmed by the association and, if accepted, applied.
    fn close_loops(&mut self, k: usize) {
        for i in 0..k.saturating_sub(1) {
            if self.submaps[i].landmarks.is_empty() || !self.overlaps(i, k) {
                continue;
            }
            self.try_loop(i, k);
        }
    }

    /// The relative pose T_ik = W_i⁻¹ ⊕ W_k, its Jacobians and covariance.
    fn relative(
        &self,
        i: usize,
        k: usize,
    ) -> (Vector3<f64>, Matrix3<f64>, Matrix3<f64>, Matrix3<f64>) {
        let (t, ji, jk) = between(self.origin(i), self.origin(k));
        let block = |a: usize, b: usize| self.gp.fixed_view::<3, 3>(3 * a, 3 * b).into_owned();
        let s = ji * block(i, i) * ji.transpose()
            + jk * block(k, k) * jk.transpose()
            + ji * block(i, k) * jk.transpose()
            + jk * block(k, i) * ji.transpose();
        (t, ji, jk, s)
    }

    fn world(&self, s: usize, l: Vector2<f64>) -> Vector2<f64> {
        let o = self.origin(s);
        Vector2::new(o.x, o.y) + rot(o.z) * l
    }

    /// Whether a landmark of `i` lies near one of `k` in the world frame, the gate widened by
    /// three σ of the origins' relative position.
    fn overlaps(&self, i: usize, k: usize) -> bool {
        let (_, _, _, s) = self.relative(i, k);
        let gate = self.c.loop_gate_m + 3.0 * (s[(0, 0)] + s[(1, 1)]).max(0.0).sqrt();
        let a: Vec<Vector2<f64>> = (self.submaps[i].landmarks.iter())
            .map(|l| self.world(i, *l))
            .collect();
        (self.submaps[k].landmarks.iter()).any(|l| {
            let w = self.world(k, *l);
            a.iter().any(|p| (p - w).norm() <= gate)
        })
    }

    /// Submap k's landmarks (observations, in k's frame) against submap i's (features, seen
    /// through T_ik): the state is (T_ik, i's landmarks).
    fn try_loop(&mut self, i: usize, k: usize) {
        let (t, ji, jk, st) = self.relative(i, k);
        let ni = self.submaps[i].landmarks.len();
        let n = 3 + 2 * ni;
        let mut p = DMatrix::zeros(n, n);
        p.fixed_view_mut::<3, 3>(0, 0).copy_from(&st);
        p.view_mut((3, 3), (2 * ni, 2 * ni))
            .copy_from(&self.submaps[i].cov);
        let preds: Vec<Prediction> = (0..ni)
            .map(|j| {
                let (z, jt, jl) = observe(t, self.submaps[i].landmarks[j]);
                let mut h = DMatrix::zeros(2, n);
                h.view_mut((0, 0), (2, 3)).copy_from(&jt);
                h.view_mut((0, 3 + 2 * j), (2, 2)).copy_from(&jl);
                Prediction {
                    h: DVector::from_column_slice(z.as_slice()),
                    jacobian: h,
                }
            })
            .collect();
        let sk = &self.submaps[k];
        let obs: Vec<Observation> = (0..sk.landmarks.len())
            .map(|a| Observation {
                z: DVector::from_column_slice(sk.landmarks[a].as_slice()),
                r: DMatrix::from_column_slice(2, 2, sk.landmark_cov(a).as_slice()),
            })
            .collect();
        let a = self.associate(&obs, &preds, &p);
        self.nodes_total += a.nodes;
        let pairs: Vec<(usize, usize)> = (a.pairs.iter().enumerate())
            .filter_map(|(o, j)| j.map(|j| (o, j)))
            .collect();
        let accepted = pairs.len() >= self.c.min_loop_pairings;
        let fused = accepted && pairs.len() >= self.c.fuse_pairings;
        self.loops.0 += 1;
        self.loops.1 += accepted as usize;
        self.loops.2 += fused as usize;
        self.records.push(AssociationRecord {
            kind: "loop".into(),
            submap: i,
            other_submap: Some(k),
            observations: obs.len(),
            pairs: (pairs.iter())
                .map(|&(o, j)| Pairing {
                    observation: self.submaps[k].ids[o],
                    landmark: self.submaps[i].ids[j],
                })
                .collect(),
            joint_nis: a.joint_nis,
            nodes: a.nodes,
            accepted,
            fused,
        });
        if !accepted {
            return;
        }
        self.loop_update(i, k, &pairs, (ji, jk));
        if fused {
            for &(o, j) in &pairs {
                let (from, into) = (self.submaps[k].ids[o], self.submaps[i].ids[j]);
                let root = self.root(into);
                if self.root(from) != root {
                    self.fused_into.insert(from, root);
                }
            }
        }
    }

    /// The global update of an accepted loop: state (W₀ … W_K, i's landmarks), measurements
    /// k's paired landmarks, h = T_ik(W_i, W_k)⁻¹ ⊕ l_i.
    fn loop_update(
        &mut self,
        i: usize,
        k: usize,
        pairs: &[(usize, usize)],
        (ji, jk): (Matrix3<f64>, Matrix3<f64>),
    ) {
        let gd = self.g.len();
        let ni = self.submaps[i].landmarks.len();
        let n = gd + 2 * ni;
        let mut x = DVector::zeros(n);
        x.rows_mut(0, gd).copy_from(&self.g);
        for (j, l) in self.submaps[i].landmarks.iter().enumerate() {
            x[gd + 2 * j] = l.x;
            x[gd + 2 * j + 1] = l.y;
        }
        let mut p = DMatrix::zeros(n, n);
        p.view_mut((0, 0), (gd, gd)).copy_from(&self.gp);
        p.view_mut((gd, gd), (2 * ni, 2 * ni))
            .copy_from(&self.submaps[i].cov);
        let (t, _, _) = between(self.origin(i), self.origin(k));
        let m = pairs.len();
        let mut nu = DVector::zeros(2 * m);
        let mut h = DMatrix::zeros(2 * m, n);
        let mut r = DMatrix::zeros(2 * m, 2 * m);
        for (a, &(o, j)) in pairs.iter().enumerate() {
            let (z, jt, jl) = observe(t, self.submaps[i].landmarks[j]);
            let zk = self.submaps[k].landmarks[o];
            nu[2 * a] = zk.x - z.x;
            nu[2 * a + 1] = zk.y - z.y;
            // ∂h/∂W_i = ∂h/∂T · ∂T/∂W_i, and the same for W_k.
            let jt3 = jt.fixed_view::<2, 3>(0, 0).into_owned();
            h.view_mut((2 * a, 3 * i), (2, 3)).copy_from(&(jt3 * ji));
            h.view_mut((2 * a, 3 * k), (2, 3)).copy_from(&(jt3 * jk));
            h.view_mut((2 * a, gd + 2 * j), (2, 2)).copy_from(&jl);
            r.view_mut((2 * a, 2 * a), (2, 2))
                .copy_from(&self.submaps[k].landmark_cov(o));
        }
        if !ekf_update(&mut x, &mut p, &nu, &h, &r) {
            return;
        }
        self.g = x.rows(0, gd).into_owned();
        for s in 0..gd / 3 {
            self.g[3 * s + 2] = wrap(self.g[3 * s + 2]);
        }
        self.gp = p.view((0, 0), (gd, gd)).into_owned();
        let sub = &mut self.submaps[i];
        for j in 0..ni {
            sub.landmarks[j] = Vector2::new(x[gd + 2 * j], x[gd + 2 * j + 1]);
        }
        sub.cov = p.view((gd, gd), (2 * ni, 2 * ni)).into_owned();
    }

    fn root(&self, mut id: u64) -> u64 {
        while let Some(&next) = self.fused_into.get(&id) {
            id = next;
        }
        id
    }

    /// The map in the world frame: every submap's landmarks (the current one's too), those
    /// fused into one landmark combined by their information.
    pub fn world_map(&self) -> Vec<WorldLandmark> {
        let mut by_root: std::collections::BTreeMap<u64, Vec<Sighting>> = Default::default();
        let mut add = |s: usize, id: u64, l: Vector2<f64>, c: Matrix2<f64>| {
            let o = self.origin(s);
            let r = rot(o.z);
            let w = Vector2::new(o.x, o.y) + r * l;
            // The origin's position uncertainty is added (its heading's is left out).
            let so = self.gp.fixed_view::<2, 2>(3 * s, 3 * s).into_owned();
            by_root
                .entry(self.root(id))
                .or_default()
                .push((w, r * c * r.transpose() + so));
        };
        for (s, sub) in self.submaps.iter().enumerate() {
            for (j, &l) in sub.landmarks.iter().enumerate() {
                add(s, sub.ids[j], l, sub.landmark_cov(j));
            }
        }
        let cur = self.current();
        for j in 0..self.local.n_landmarks() {
            let c = self
                .local
                .p
                .fixed_view::<2, 2>(3 + 2 * j, 3 + 2 * j)
                .into_owned();
            add(cur, self.local.ids[j], self.local.landmark(j), c);
        }
        (by_root.into_iter())
            .map(|(id, seen)| {
                // Information-weighted mean of the sightings.
                let mut info = Matrix2::zeros();
                let mut v = Vector2::zeros();
                for (w, c) in &seen {
                    let ci = c.try_inverse().unwrap_or_else(Matrix2::identity);
                    info += ci;
                    v += ci * w;
                }
                let cov = info.try_inverse().unwrap_or_else(Matrix2::identity);
                let mean = cov * v;
                WorldLandmark {
                    id,
                    north_m: mean.x,
                    east_m: mean.y,
                    cov_m2: [cov[(0, 0)], cov[(0, 1)], cov[(1, 1)]],
                    submaps: seen.len() as u32,
                }
            })
            .collect()
    }

    /// The submaps so far (the current one last).
    pub fn submaps(&self) -> Vec<SubmapInfo> {
        let o = |k: usize| {
            let w = self.origin(k);
            [w.x, w.y, w.z.to_degrees()]
        };
        let mut out: Vec<SubmapInfo> = (self.submaps.iter().enumerate())
            .map(|(k, s)| SubmapInfo {
                index: k,
                start_time_ns: s.start_time_ns,
                end_time_ns: s.end_time_ns,
                origin: o(k),
                landmarks: s.landmarks.len(),
            })
            .collect();
        out.push(SubmapInfo {
            index: self.current(),
            start_time_ns: self.local_start_ns,
            end_time_ns: self.local_start_ns,
            origin: o(self.current()),
            landmarks: self.local.n_landmarks(),
        });
        out
    }

    /// Loop hypotheses tried, accepted and fused so far.
    pub fn loop_stats(&self) -> (usize, usize, usize) {
        self.loops
    }

    /// The associations made since the last call.
    pub fn take_records(&mut self) -> Vec<AssociationRecord> {
        std::mem::take(&mut self.records)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A square loop with a drifting heading: the vehicle comes back past the landmarks it
    /// saw first, the loop is found and the final error falls below dead reckoning's.
    #[test]
    fn closing_a_loop_pulls_the_pose_back() {
        let (final_slam, final_dr, loops) = square_loop(Association::Jcbb);
        assert!(loops > 0, "no loop accepted");
        assert!(
            final_slam < 0.6 * final_dr,
            "SLAM error {final_slam:.2} m against dead reckoning {final_dr:.2} m"
        );
    }

    /// Drives a 200 m square twice (steps of 2 m, the heading drifting 0.03° a step), landmarks
    /// every 20 m 15 m to starboard; observed exactly (the truth seen from the true pose) when
    /// abeam. Returns the final position error of SLAM and of dead reckoning, and the loops
    /// accepted.
    fn square_loop(association: Association) -> (f64, f64, usize) {
        let c = SsjConfig {
            max_landmarks: 8,
            association,
            ..SsjConfig::default()
        };
        let mut slam = Ssj::new(c, Vector3::zeros(), 0);
        let side = 200.0;
        let mut landmarks = Vec::new();
        for s in 0..4 {
            for k in 1..10 {
                let d = k as f64 * 20.0;
                let psi = s as f64 * std::f64::consts::FRAC_PI_2;
                let corner = match s {
                    0 => Vector2::new(0.0, 0.0),
                    1 => Vector2::new(side, 0.0),
                    2 => Vector2::new(side, side),
                    _ => Vector2::new(0.0, side),
                };
                let along = rot(psi) * Vector2::new(d, 15.0);
                landmarks.push(corner + along);
            }
        }
        let mut truth = Vector3::zeros();
        let mut dr = Vector3::zeros();
        let bias = 0.03f64.to_radians();
        let step = 2.0;
        let mut seen_at = vec![f64::NEG_INFINITY; landmarks.len()];
        let mut t = 0.0;
        let mut loops = 0;
        for lap in 0..2 {
            for s in 0..4 {
                for k in 0..(side / step) as usize {
                    let turn = if k == 0 && (lap + s) > 0 {
                        std::f64::consts::FRAC_PI_2
                    } else {
                        0.0
                    };
                    let u = Vector3::new(step, 0.0, turn);
                    truth = compose(truth, u).0;
                    dr = compose(dr, Vector3::new(step, 0.0, turn + bias)).0;
                    slam.predict(Vector3::new(step, 0.0, turn + bias));
                    t += 1.0;
                    let _ = (s, k);
                    let mut batch = Vec::new();
                    for (id, l) in landmarks.iter().enumerate() {
                        let (z, _, _) = observe(truth, *l);
                        if z.x.abs() < 1.0 && z.y > 0.0 && z.y < 30.0 && t - seen_at[id] > 50.0 {
                            seen_at[id] = t;
                            batch.push(PointObservation {
                                z,
                                r: slam.observation_noise(0.0),
                                id: id as u64,
                            });
                        }
                    }
                    slam.observe(&batch, t as i64);
                    slam.tick(t as i64);
                    loops += (slam.take_records().iter())
                        .filter(|r| r.kind == "loop" && r.accepted)
                        .count();
                }
            }
        }
        let (est, _) = slam.pose();
        let e = |p: Vector3<f64>| ((p.x - truth.x).powi(2) + (p.y - truth.y).powi(2)).sqrt();
        (e(est), e(dr), loops)
    }
}
