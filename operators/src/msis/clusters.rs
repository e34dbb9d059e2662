//! `msis.clusters`: pillar candidates of *Underwater feature extraction and pillar mapping*,
//! Section III-C-2: Euclidean cluster extraction (Algorithm 1) on the hits RANSAC left.
//!
//! Algorithm 1 as printed never marks a point processed, so every point would start a
//! cluster of its own and clusters would repeat. Implemented as its intent and as PCL's
//! `EuclideanClusterExtraction`: a point not yet processed seeds a queue, the queue grows by
//! the unprocessed points within `tolerance_m` of its members (radius queries on a k-d tree),
//! each point is marked when queued, and the queue is one cluster. Clusters with fewer than
//! `min_points` or more than `max_points` are dropped (PCL's bounds), their points kept in the
//! buffer.

use super::ransac::candidate;
use crate::msg::{Scan, ScanPoint};
use kiddo::{KdTree, SquaredEuclidean};
use schemars::JsonSchema;
use serde::Deserialize;
use sonarflow_runtime::{check, BuildContext, ConfigError, In, Map, OpError, Out};
use std::collections::HashMap;

/// Parameters of `msis.clusters`.
#[derive(Clone, Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// d_th: the distance within which two hits join a cluster, metres. Default 0.5.
    #[serde(default = "tolerance")]
    pub tolerance_m: f64,
    /// Fewest hits of a cluster. Default 3.
    #[serde(default = "min_points")]
    pub min_points: usize,
    /// Most hits of a cluster. Default 400.
    #[serde(default = "max_points")]
    pub max_points: usize,
}

fn tolerance() -> f64 {
    0.5
}
fn min_points() -> usize {
    3
}
fn max_points() -> usize {
    400
}

impl Default for Config {
    fn default() -> Self {
        serde_json::from_str("{}").expect("every parameter has a default")
    }
}

/// The clusters of `points` as index lists in scan order, and the indices left over.
///
/// Points at exactly the same place share one entry of the tree (a k-d tree's fixed leaves
/// cannot split more than their size of identical points, and a recording can hold any number).
pub fn clusters(points: &[ScanPoint], c: &Config) -> (Vec<Vec<usize>>, Vec<usize>) {
    let mut places: Vec<Vec<usize>> = Vec::new();
    let mut seen: HashMap<(u64, u64), usize> = HashMap::new();
    let mut tree: KdTree<f64, 2> = KdTree::new();
    for (i, p) in points.iter().enumerate() {
        let key = (p.north_m.to_bits(), p.east_m.to_bits());
        match seen.get(&key) {
            Some(&k) => places[k].push(i),
            None => {
                seen.insert(key, places.len());
                tree.add(&[p.north_m, p.east_m], places.len() as u64);
                places.push(vec![i]);
            }
        }
    }
    let r2 = c.tolerance_m * c.tolerance_m;
    let mut processed = vec![false; places.len()];
    let (mut out, mut rest) = (Vec::new(), Vec::new());
    for seed in 0..places.len() {
        if processed[seed] {
            continue;
        }
        processed[seed] = true;
        let mut queue = vec![seed];
        let mut k = 0;
        while k < queue.len() {
            let p = &points[places[queue[k]][0]];
            for n in tree.within_unsorted::<SquaredEuclidean>(&[p.north_m, p.east_m], r2) {
                let j = n.item as usize;
                if !processed[j] {
                    processed[j] = true;
                    queue.push(j);
                }
            }
            k += 1;
        }
        let mut members: Vec<usize> = queue
            .iter()
            .flat_map(|&q| places[q].iter().copied())
            .collect();
        members.sort_unstable();
        if (c.min_points..=c.max_points).contains(&members.len()) {
            out.push(members);
        } else {
            rest.extend(members);
        }
    }
    rest.sort_unstable();
    (out, rest)
}

pub struct Clusters {
    c: Config,
}

impl Map for Clusters {
    const NAME: &'static str = "msis.clusters";
    const SUMMARY: &'static str =
        "Pillar candidates of a scan buffer by Euclidean cluster extraction";
    type Config = Config;
    type In = Scan;
    type Out = Scan;
    const INPUT: In<Scan> = In::new("scans", "scans (after msis.ransac_walls)");
    const OUTPUT: Out<Scan> = Out::new("scans", "the scans with their cluster candidates");

    fn new(c: Config, _: &BuildContext) -> Result<Self, ConfigError> {
        check::positive("tolerance_m", c.tolerance_m)?;
        check::count_in("min_points", c.min_points, 1, 100_000)?;
        check::count_in("max_points", c.max_points, c.min_points, 1_000_000)?;
        Ok(Clusters { c })
    }

    fn map(&mut self, s: &Scan) -> Result<Option<Scan>, OpError> {
        let finite = s
            .points
            .iter()
            .all(|p| p.north_m.is_finite() && p.east_m.is_finite());
        if !finite {
            return Err(OpError::new(
                "msis.clusters: a scan holds a hit whose position is not finite",
            ));
        }
        let (found, rest) = clusters(&s.points, &self.c);
        let mut scan = Scan {
            time: s.time,
            pose: s.pose,
            position_var_m2: s.position_var_m2,
            points: rest.iter().map(|&i| s.points[i].clone()).collect(),
            candidates: s.candidates.clone(),
        };
        scan.candidates.extend(
            found
                .into_iter()
                .map(|idx| candidate(idx.iter().map(|&i| s.points[i].clone()).collect(), false)),
        );
        Ok(Some(scan))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msis::ransac::point;
    use crate::rng::Rng;

    #[test]
    fn blobs_become_clusters_and_strays_stay() {
        let mut rng = Rng::new(9);
        let mut pts = Vec::new();
        let centres = [[0.0, 0.0], [5.0, 1.0], [2.0, 8.0]];
        for c in centres {
            for _ in 0..30 {
                pts.push((c[0] + 0.1 * rng.normal(), c[1] + 0.1 * rng.normal()));
            }
        }
        pts.push((20.0, 20.0));
        pts.push((-20.0, 5.0));
        let points: Vec<ScanPoint> = pts.iter().map(|&(n, e)| point(n, e)).collect();
        let (found, rest) = clusters(&points, &Config::default());
        assert_eq!(found.len(), 3);
        for (k, f) in found.iter().enumerate() {
            assert_eq!(f.len(), 30);
            assert!(f.iter().all(|&i| i / 30 == k), "cluster {k} mixes blobs");
        }
        assert_eq!(rest, [90, 91]);
    }

    #[test]
    fn any_number_of_hits_at_one_place_is_one_cluster_not_a_panic() {
        let mut points: Vec<ScanPoint> = (0..500).map(|_| point(1.0, 1.0)).collect();
        points.push(point(1.2, 1.0));
        let big = Config {
            max_points: 1000,
            ..Config::default()
        };
        let (found, rest) = clusters(&points, &big);
        assert_eq!((found.len(), found[0].len(), rest.len()), (1, 501, 0));
        // Over max_points: left in the buffer, whole.
        let (found, rest) = clusters(&points, &Config::default());
        assert!(found.is_empty() && rest.len() == 501);
    }
}
