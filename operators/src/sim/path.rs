//! Vehicle paths: lawnmower surveys and waypoint lists, followed at constant speed.

use schemars::JsonSchema;
use serde::Deserialize;

/// How the vehicle moves.
#[derive(Clone, Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, tag = "kind", rename_all = "snake_case")]
pub enum PathConfig {
    /// Parallel lines joined by semicircular turns, starting at the origin heading north.
    Lawnmower {
        /// Number of lines. Default 2.
        #[serde(default = "two")]
        lines: usize,
        /// Length of each line, metres. Default 120.
        #[serde(default = "line_length")]
        line_length_m: f64,
        /// Distance between lines, metres (positive: successive lines to the east). Default 50.
        #[serde(default = "spacing")]
        line_spacing_m: f64,
    },
    /// Straight legs between local (north, east) points.
    Waypoints { points: Vec<[f64; 2]> },
}

fn two() -> usize {
    2
}
fn line_length() -> f64 {
    120.0
}
fn spacing() -> f64 {
    50.0
}

impl Default for PathConfig {
    fn default() -> Self {
        PathConfig::Lawnmower {
            lines: 2,
            line_length_m: 120.0,
            line_spacing_m: 50.0,
        }
    }
}

#[derive(Clone, Debug)]
enum Segment {
    Line {
        from: [f64; 2],
        to: [f64; 2],
    },
    /// Semicircle around `center`: bearing from the centre `angle0 + sign * s / radius`;
    /// `sign` +1 turns clockwise (right).
    Arc {
        center: [f64; 2],
        radius: f64,
        angle0: f64,
        sign: f64,
    },
}

impl Segment {
    fn length(&self) -> f64 {
        match self {
            Segment::Line { from, to } => {
                ((to[0] - from[0]).powi(2) + (to[1] - from[1]).powi(2)).sqrt()
            }
            Segment::Arc { radius, .. } => std::f64::consts::PI * radius,
        }
    }

    /// (north, east, heading rad) at distance `s` along the segment.
    fn at(&self, s: f64) -> (f64, f64, f64) {
        match self {
            Segment::Line { from, to } => {
                let len = self.length().max(1e-9);
                let t = s / len;
                let h = (to[1] - from[1]).atan2(to[0] - from[0]);
                (
                    from[0] + t * (to[0] - from[0]),
                    from[1] + t * (to[1] - from[1]),
                    h,
                )
            }
            Segment::Arc {
                center,
                radius,
                angle0,
                sign,
            } => {
                // angle measured as bearing from the centre to the vehicle
                let a = angle0 + sign * s / radius;
                let n = center[0] + radius * a.cos();
                let e = center[1] + radius * a.sin();
                (n, e, a + sign * std::f64::consts::FRAC_PI_2)
            }
        }
    }
}

/// The most survey lines and waypoints, and the largest distance from the origin, metres.
pub const MAX_LINES: usize = 10_000;
pub const MAX_WAYPOINTS: usize = 100_000;
pub const MAX_EXTENT_M: f64 = 100_000.0;

/// A path as segments with their cumulative lengths.
pub struct Path {
    segments: Vec<Segment>,
    total: f64,
}

impl Path {
    pub fn new(cfg: &PathConfig) -> Result<Path, String> {
        let mut segments = Vec::new();
        match cfg {
            PathConfig::Lawnmower {
                lines,
                line_length_m,
                line_spacing_m,
            } => {
                // Finite and bounded: a NaN length or a billion lines would spin or exhaust
                // memory instead of failing.
                if !(1..=MAX_LINES).contains(lines) {
                    return Err(format!("`lines` must lie in [1, {MAX_LINES}], got {lines}"));
                }
                if !(*line_length_m > 0.0 && *line_length_m <= MAX_EXTENT_M) {
                    return Err(format!(
                        "`line_length_m` must lie in (0, {MAX_EXTENT_M}], got {line_length_m}"
                    ));
                }
                if !(*line_spacing_m != 0.0 && line_spacing_m.abs() <= MAX_EXTENT_M) {
                    return Err(format!(
                        "`line_spacing_m` must be non-zero and at most {MAX_EXTENT_M} in size, got {line_spacing_m}"
                    ));
                }
                for k in 0..*lines {
                    let e = k as f64 * line_spacing_m;
                    let (n0, n1) = if k % 2 == 0 {
                        (0.0, *line_length_m)
                    } else {
                        (*line_length_m, 0.0)
                    };
                    segments.push(Segment::Line {
                        from: [n0, e],
                        to: [n1, e],
                    });
                    if k + 1 < *lines {
                        // Semicircle to the next line: the vehicle starts west (or east) of
                        // the centre and turns clockwise after a northbound line going east.
                        let r = line_spacing_m.abs() / 2.0;
                        let side = line_spacing_m.signum();
                        let angle0 = -side * std::f64::consts::FRAC_PI_2;
                        let sign = if k % 2 == 0 { side } else { -side };
                        segments.push(Segment::Arc {
                            center: [n1, e + side * r],
                            radius: r,
                            angle0,
                            sign,
                        });
                    }
                }
            }
            PathConfig::Waypoints { points } => {
                if !(2..=MAX_WAYPOINTS).contains(&points.len()) {
                    return Err(format!(
                        "a waypoint path needs 2 to {MAX_WAYPOINTS} points, got {}",
                        points.len()
                    ));
                }
                if let Some(p) = points
                    .iter()
                    .find(|p| !p.iter().all(|v| v.abs() <= MAX_EXTENT_M))
                {
                    return Err(format!(
                        "waypoints must be finite, within {MAX_EXTENT_M} m of the origin, got {p:?}"
                    ));
                }
                for w in points.windows(2) {
                    segments.push(Segment::Line {
                        from: w[0],
                        to: w[1],
                    });
                }
            }
        }
        let total = segments.iter().map(|s| s.length()).sum();
        Ok(Path { segments, total })
    }

    pub fn length(&self) -> f64 {
        self.total
    }

    /// (north, east, heading rad) at distance `s` from the start (clamped to the end).
    pub fn at(&self, mut s: f64) -> (f64, f64, f64) {
        for seg in &self.segments {
            let l = seg.length();
            if s <= l {
                return seg.at(s);
            }
            s -= l;
        }
        let last = self.segments.last().expect("a path has segments");
        last.at(last.length())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lawnmower_is_continuous_and_turns_around() {
        let p = Path::new(&PathConfig::Lawnmower {
            lines: 3,
            line_length_m: 100.0,
            line_spacing_m: 40.0,
        })
        .unwrap();
        let expected = 300.0 + 2.0 * std::f64::consts::PI * 20.0;
        assert!((p.length() - expected).abs() < 1e-9);
        let mut prev = p.at(0.0);
        let mut s = 0.0;
        while s < p.length() {
            s += 0.5;
            let q = p.at(s);
            let step = ((q.0 - prev.0).powi(2) + (q.1 - prev.1).powi(2)).sqrt();
            assert!(step <= 0.5 + 1e-6, "jump of {step} m at s = {s}");
            prev = q;
        }
        let (n, e, h) = p.at(50.0);
        assert!(
            (n - 50.0).abs() < 1e-9 && e.abs() < 1e-9 && h.abs() < 1e-9,
            "first line north"
        );
        let (n, e, h) = p.at(100.0 + std::f64::consts::PI * 20.0 + 10.0);
        assert!(
            (n - 90.0).abs() < 1e-6 && (e - 40.0).abs() < 1e-6,
            "{n} {e}"
        );
        assert!(
            (h.rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI).abs() < 1e-6,
            "second line south"
        );
    }
}
