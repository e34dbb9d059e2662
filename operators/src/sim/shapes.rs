//! Exact geometry of the objects of the FLS + PS scene ([`Shape`]): a ray's first hit with its
//! surface normal (the simulator), and the shape's projections on the seabed (x-y) and on the
//! vertical plane along the track (x-z), which the IoU of eq. 39 compares a cloud with.

use crate::msg::Shape;

/// A ray's hit: distance along the (unit) direction and the outward normal there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    pub t: f64,
    pub normal: [f64; 3],
}

type Plane = ([f64; 3], f64);

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// A convex solid as half-spaces n·p ≤ d: the entering plane of a ray (Cyrus-Beck clipping).
fn hit_convex(planes: &[Plane], o: [f64; 3], u: [f64; 3]) -> Option<Hit> {
    let (mut t0, mut t1) = (0.0f64, f64::INFINITY);
    let mut normal = [0.0; 3];
    for &(n, d) in planes {
        let (nu, no) = (dot(n, u), dot(n, o));
        if nu.abs() < 1e-12 {
            if no > d {
                return None;
            }
            continue;
        }
        let t = (d - no) / nu;
        if nu < 0.0 {
            if t > t0 {
                t0 = t;
                normal = n;
            }
        } else {
            t1 = t1.min(t);
        }
        if t0 > t1 {
            return None;
        }
    }
    let len = dot(normal, normal).sqrt();
    (t0 > 0.0 && len > 0.0).then(|| Hit {
        t: t0,
        normal: normal.map(|v| v / len),
    })
}

/// The smallest root above zero of a t² + 2 b t + c = 0.
fn first_root(a: f64, b: f64, c: f64) -> Option<(f64, f64)> {
    let disc = b * b - a * c;
    if disc < 0.0 || a <= 0.0 {
        return None;
    }
    let s = disc.sqrt();
    Some(((-b - s) / a, (-b + s) / a))
}

impl Shape {
    fn planes(&self) -> Option<Vec<Plane>> {
        match *self {
            Shape::Block { centre, size_m } => {
                let [hx, hy, h] = [size_m[0] / 2.0, size_m[1] / 2.0, size_m[2]];
                Some(vec![
                    ([0.0, 0.0, -1.0], 0.0),
                    ([0.0, 0.0, 1.0], h),
                    ([-1.0, 0.0, 0.0], -(centre[0] - hx)),
                    ([1.0, 0.0, 0.0], centre[0] + hx),
                    ([0.0, -1.0, 0.0], -(centre[1] - hy)),
                    ([0.0, 1.0, 0.0], centre[1] + hy),
                ])
            }
            Shape::Ramp {
                front_x,
                centre_y,
                bottom_width_m: wb,
                top_width_m: wt,
                length_m,
                tilt_deg,
            } => {
                let (s, c) = tilt_deg.to_radians().sin_cos();
                let back = front_x + length_m * c;
                // The half width grows by k per metre along x (shrinks for k < 0).
                let k = (wt - wb) / (2.0 * (back - front_x));
                let tan = s / c;
                Some(vec![
                    ([0.0, 0.0, -1.0], 0.0),
                    ([-tan, 0.0, 1.0], -front_x * tan),
                    ([1.0, 0.0, 0.0], back),
                    ([-k, 1.0, 0.0], centre_y + wb / 2.0 - k * front_x),
                    ([-k, -1.0, 0.0], -centre_y + wb / 2.0 - k * front_x),
                ])
            }
            _ => None,
        }
    }

    /// The first hit of the ray from `o` along the unit vector `u`.
    pub fn hit(&self, o: [f64; 3], u: [f64; 3]) -> Option<Hit> {
        if let Some(planes) = self.planes() {
            return hit_convex(&planes, o, u);
        }
        match *self {
            Shape::Cylinder {
                centre,
                radius_m: r,
                height_m: h,
            } => {
                let (dx, dy) = (o[0] - centre[0], o[1] - centre[1]);
                let mut best: Option<Hit> = None;
                if let Some((t, _)) = first_root(
                    u[0] * u[0] + u[1] * u[1],
                    dx * u[0] + dy * u[1],
                    dx * dx + dy * dy - r * r,
                ) {
                    let z = o[2] + t * u[2];
                    if t > 0.0 && (0.0..=h).contains(&z) {
                        let n = [(dx + t * u[0]) / r, (dy + t * u[1]) / r, 0.0];
                        best = Some(Hit { t, normal: n });
                    }
                }
                if u[2] < 0.0 {
                    let t = (h - o[2]) / u[2];
                    let (x, y) = (dx + t * u[0], dy + t * u[1]);
                    if t > 0.0 && x * x + y * y <= r * r && best.is_none_or(|b| t < b.t) {
                        best = Some(Hit {
                            t,
                            normal: [0.0, 0.0, 1.0],
                        });
                    }
                }
                best
            }
            Shape::Sphere {
                centre,
                radius_m: r,
            } => {
                let d = [o[0] - centre[0], o[1] - centre[1], o[2] - r];
                let (t, _) = first_root(dot(u, u), dot(d, u), dot(d, d) - r * r)?;
                (t > 0.0).then(|| Hit {
                    t,
                    normal: [0, 1, 2].map(|i| (d[i] + t * u[i]) / r),
                })
            }
            _ => None,
        }
    }

    /// Whether (x, y) lies under the shape (its projection on the seabed).
    pub fn covers_xy(&self, x: f64, y: f64) -> bool {
        match *self {
            Shape::Cylinder {
                centre, radius_m, ..
            }
            | Shape::Sphere { centre, radius_m } => {
                (x - centre[0]).hypot(y - centre[1]) <= radius_m
            }
            _ => self.inside([x, y, 1e-9]),
        }
    }

    /// Whether (x, z) lies in the shape's projection on the vertical plane along the track.
    pub fn covers_xz(&self, x: f64, z: f64) -> bool {
        match *self {
            Shape::Block { centre, size_m } => {
                (x - centre[0]).abs() <= size_m[0] / 2.0 && (0.0..=size_m[2]).contains(&z)
            }
            Shape::Cylinder {
                centre,
                radius_m,
                height_m,
            } => (x - centre[0]).abs() <= radius_m && (0.0..=height_m).contains(&z),
            Shape::Sphere { centre, radius_m } => (x - centre[0]).hypot(z - radius_m) <= radius_m,
            Shape::Ramp { centre_y, .. } => self.inside([x, centre_y, z]),
        }
    }

    /// Whether the point is inside the solid.
    pub fn inside(&self, p: [f64; 3]) -> bool {
        if let Some(planes) = self.planes() {
            return planes.iter().all(|&(n, d)| dot(n, p) <= d + 1e-12);
        }
        match *self {
            Shape::Cylinder {
                centre,
                radius_m,
                height_m,
            } => {
                (p[0] - centre[0]).hypot(p[1] - centre[1]) <= radius_m
                    && (0.0..=height_m).contains(&p[2])
            }
            Shape::Sphere { centre, radius_m } => {
                let d = [p[0] - centre[0], p[1] - centre[1], p[2] - radius_m];
                dot(d, d) <= radius_m * radius_m
            }
            _ => false,
        }
    }

    /// The solid's volume, m³. The panel's width changes linearly along x from its foot to
    /// its top edge while its height rises as x tan(tilt): ∫₀ᴸ (w_b + (w_t − w_b) u / L) u tan
    /// du = L² tan (w_b / 6 + w_t / 3), L the panel's length along x.
    pub fn volume(&self) -> f64 {
        use std::f64::consts::PI;
        match *self {
            Shape::Block { size_m, .. } => size_m[0] * size_m[1] * size_m[2],
            Shape::Cylinder {
                radius_m, height_m, ..
            } => PI * radius_m * radius_m * height_m,
            Shape::Sphere { radius_m, .. } => 4.0 / 3.0 * PI * radius_m.powi(3),
            Shape::Ramp {
                bottom_width_m: wb,
                top_width_m: wt,
                length_m,
                tilt_deg,
                ..
            } => {
                let (s, c) = tilt_deg.to_radians().sin_cos();
                let l = length_m * c;
                l * l * (s / c) * (wb / 6.0 + wt / 3.0)
            }
        }
    }

    /// The shape's bounds: [x min, x max, y min, y max, z max].
    pub fn bounds(&self) -> [f64; 5] {
        match *self {
            Shape::Block { centre, size_m } => [
                centre[0] - size_m[0] / 2.0,
                centre[0] + size_m[0] / 2.0,
                centre[1] - size_m[1] / 2.0,
                centre[1] + size_m[1] / 2.0,
                size_m[2],
            ],
            Shape::Cylinder {
                centre,
                radius_m: r,
                height_m,
            } => [
                centre[0] - r,
                centre[0] + r,
                centre[1] - r,
                centre[1] + r,
                height_m,
            ],
            Shape::Sphere {
                centre,
                radius_m: r,
            } => [
                centre[0] - r,
                centre[0] + r,
                centre[1] - r,
                centre[1] + r,
                2.0 * r,
            ],
            Shape::Ramp {
                front_x,
                centre_y,
                bottom_width_m,
                top_width_m,
                length_m,
                tilt_deg,
            } => {
                let (s, c) = tilt_deg.to_radians().sin_cos();
                let w = bottom_width_m.max(top_width_m) / 2.0;
                [
                    front_x,
                    front_x + length_m * c,
                    centre_y - w,
                    centre_y + w,
                    length_m * s,
                ]
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DOWN_FORWARD: [f64; 3] = [
        std::f64::consts::FRAC_1_SQRT_2,
        0.0,
        -std::f64::consts::FRAC_1_SQRT_2,
    ];

    #[test]
    fn rays_hit_each_shape_where_its_surface_is() {
        let block = Shape::Block {
            centre: [3.0, 0.0],
            size_m: [0.2, 0.4, 0.2],
        };
        // Level ray at 0.1 m height meets the front face at x = 2.9.
        let h = block.hit([0.0, 0.0, 0.1], [1.0, 0.0, 0.0]).unwrap();
        assert!((h.t - 2.9).abs() < 1e-12 && h.normal == [-1.0, 0.0, 0.0]);
        // Straight down onto the top.
        let h = block.hit([3.0, 0.0, 2.0], [0.0, 0.0, -1.0]).unwrap();
        assert!((h.t - 1.8).abs() < 1e-12 && h.normal == [0.0, 0.0, 1.0]);
        assert!(block.hit([0.0, 1.0, 0.1], [1.0, 0.0, 0.0]).is_none());

        let cyl = Shape::Cylinder {
            centre: [3.0, 0.0],
            radius_m: 0.15,
            height_m: 0.5,
        };
        let h = cyl.hit([0.0, 0.0, 0.2], [1.0, 0.0, 0.0]).unwrap();
        assert!((h.t - 2.85).abs() < 1e-12 && (h.normal[0] + 1.0).abs() < 1e-12);
        let h = cyl.hit([2.5, 0.0, 1.0], DOWN_FORWARD).unwrap();
        assert!(h.normal == [0.0, 0.0, 1.0], "{h:?}");
        assert!(cyl.hit([0.0, 0.0, 0.6], [1.0, 0.0, 0.0]).is_none());

        let sphere = Shape::Sphere {
            centre: [3.0, 0.0],
            radius_m: 0.2,
        };
        let h = sphere.hit([0.0, 0.0, 0.2], [1.0, 0.0, 0.0]).unwrap();
        assert!((h.t - 2.8).abs() < 1e-12);
        assert!(sphere.inside([3.0, 0.0, 0.39]) && !sphere.inside([3.0, 0.0, 0.41]));

        // A ramp tilted 45°: a level ray at 0.1 m meets its slope at x = front + 0.1.
        let ramp = Shape::Ramp {
            front_x: 3.0,
            centre_y: 0.0,
            bottom_width_m: 0.6,
            top_width_m: 0.3,
            length_m: 0.5,
            tilt_deg: 45.0,
        };
        let h = ramp.hit([0.0, 0.0, 0.1], [1.0, 0.0, 0.0]).unwrap();
        assert!((h.t - 3.1).abs() < 1e-9, "{h:?}");
        assert!(h.normal[0] < 0.0 && h.normal[2] > 0.0);
        // Its trapezoid: 0.3 m wide at the front, 0.15 m at the back.
        assert!(ramp.covers_xy(3.01, 0.29) && !ramp.covers_xy(3.34, 0.2));
        assert!(ramp.covers_xz(3.3, 0.2) && !ramp.covers_xz(3.1, 0.2));
    }

    #[test]
    fn volumes_match_the_solids() {
        // The volume by counting the centres of 5 mm cells inside each solid.
        let shapes = [
            Shape::Block {
                centre: [1.0, 0.5],
                size_m: [0.19, 0.39, 0.19],
            },
            Shape::Cylinder {
                centre: [1.0, 0.0],
                radius_m: 0.15,
                height_m: 0.5,
            },
            Shape::Sphere {
                centre: [1.0, 0.0],
                radius_m: 0.2,
            },
            Shape::Ramp {
                front_x: 1.0,
                centre_y: 0.0,
                bottom_width_m: 0.6,
                top_width_m: 0.3,
                length_m: 0.6,
                tilt_deg: 35.0,
            },
        ];
        let h = 0.005;
        for s in shapes {
            let b = s.bounds();
            let n = |lo: f64, hi: f64| ((hi - lo) / h).ceil() as usize;
            let mut inside = 0usize;
            for i in 0..n(b[0], b[1]) {
                for j in 0..n(b[2], b[3]) {
                    for k in 0..n(0.0, b[4]) {
                        let c = |lo: f64, m: usize| lo + (m as f64 + 0.5) * h;
                        inside += s.inside([c(b[0], i), c(b[2], j), c(0.0, k)]) as usize;
                    }
                }
            }
            let counted = inside as f64 * h * h * h;
            assert!(
                (counted / s.volume() - 1.0).abs() < 0.02,
                "{s:?}: {counted} vs {}",
                s.volume()
            );
        }
    }

    #[test]
    fn projections_match_the_bounds() {
        let shapes = [
            Shape::Block {
                centre: [1.0, 0.5],
                size_m: [0.2, 0.4, 0.3],
            },
            Shape::Cylinder {
                centre: [1.0, 0.5],
                radius_m: 0.2,
                height_m: 0.4,
            },
            Shape::Sphere {
                centre: [1.0, 0.5],
                radius_m: 0.2,
            },
        ];
        for s in &shapes {
            let b = s.bounds();
            assert!(
                s.covers_xy((b[0] + b[1]) / 2.0, (b[2] + b[3]) / 2.0),
                "{s:?}"
            );
            assert!(!s.covers_xy(b[1] + 0.01, (b[2] + b[3]) / 2.0), "{s:?}");
            assert!(s.covers_xz((b[0] + b[1]) / 2.0, b[4] - 0.01), "{s:?}");
            assert!(!s.covers_xz((b[0] + b[1]) / 2.0, b[4] + 0.01), "{s:?}");
        }
    }
}
