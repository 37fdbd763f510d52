//! Small 3-D geometry: vectors, rotations, rigid poses and closed-form ray intersections with the
//! analytic primitives the scenes are made of (sphere, ellipsoid, capped cylinder, oriented box,
//! infinite plane).
//!
//! Frames: the world frame has z up, the floor at z = 0. The camera frame is the RealSense /
//! pinhole one of eq. 2–3: x right, y down, z forward along the optical axis. A pose named
//! `a_from_b` maps coordinates in frame b to frame a.

use serde::Serialize;

/// A 3-vector (metres unless a name says otherwise).
pub type Vec3 = [f64; 3];

/// a + b.
#[inline]
pub fn add(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
/// a − b.
#[inline]
pub fn sub(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
/// s·a.
#[inline]
pub fn scale(a: Vec3, s: f64) -> Vec3 {
    [a[0] * s, a[1] * s, a[2] * s]
}
/// a·b.
#[inline]
pub fn dot(a: Vec3, b: Vec3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
/// a × b.
#[inline]
pub fn cross(a: Vec3, b: Vec3) -> Vec3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
/// ‖a‖₂.
#[inline]
pub fn norm(a: Vec3) -> f64 {
    dot(a, a).sqrt()
}
/// a / ‖a‖ (returns `a` unchanged if it is zero).
#[inline]
pub fn normalize(a: Vec3) -> Vec3 {
    let n = norm(a);
    if n > 0.0 {
        scale(a, 1.0 / n)
    } else {
        a
    }
}

/// A rotation matrix, row-major; its columns are the child frame's axes in the parent frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Rot3(pub [[f64; 3]; 3]);

impl Rot3 {
    /// The identity.
    pub const IDENTITY: Rot3 = Rot3([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]);

    /// The rotation whose columns are `x`, `y`, `z` (must be orthonormal and right-handed).
    pub fn from_columns(x: Vec3, y: Vec3, z: Vec3) -> Self {
        Rot3([[x[0], y[0], z[0]], [x[1], y[1], z[1]], [x[2], y[2], z[2]]])
    }
    /// Rotation by `a` radians about the x axis.
    pub fn about_x(a: f64) -> Self {
        let (s, c) = a.sin_cos();
        Rot3([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    }
    /// Rotation by `a` radians about the y axis.
    pub fn about_y(a: f64) -> Self {
        let (s, c) = a.sin_cos();
        Rot3([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    }
    /// Rotation by `a` radians about the z axis.
    pub fn about_z(a: f64) -> Self {
        let (s, c) = a.sin_cos();
        Rot3([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    }
    /// Column `j` (the child's j-th axis in the parent frame).
    pub fn column(&self, j: usize) -> Vec3 {
        [self.0[0][j], self.0[1][j], self.0[2][j]]
    }
    /// R·v.
    #[inline]
    pub fn apply(&self, v: Vec3) -> Vec3 {
        let m = &self.0;
        [
            m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
            m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
            m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2],
        ]
    }
    /// Rᵀ·v (the inverse rotation).
    #[inline]
    pub fn apply_transpose(&self, v: Vec3) -> Vec3 {
        let m = &self.0;
        [
            m[0][0] * v[0] + m[1][0] * v[1] + m[2][0] * v[2],
            m[0][1] * v[0] + m[1][1] * v[1] + m[2][1] * v[2],
            m[0][2] * v[0] + m[1][2] * v[1] + m[2][2] * v[2],
        ]
    }
    /// Rᵀ.
    pub fn transpose(&self) -> Self {
        let m = &self.0;
        Rot3([
            [m[0][0], m[1][0], m[2][0]],
            [m[0][1], m[1][1], m[2][1]],
            [m[0][2], m[1][2], m[2][2]],
        ])
    }
    /// self · other.
    pub fn mul(&self, other: &Rot3) -> Self {
        let a = &self.0;
        let b = &other.0;
        let mut r = [[0.0; 3]; 3];
        for (i, row) in r.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                *v = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
            }
        }
        Rot3(r)
    }
}

/// A rigid transform `parent_from_child`: p_parent = R·p_child + t.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Pose {
    /// Rotation R (columns: child axes in the parent frame).
    pub rotation: Rot3,
    /// Translation t: the child origin in the parent frame, m.
    pub translation_m: Vec3,
}

impl Pose {
    /// The identity pose.
    pub const IDENTITY: Pose = Pose {
        rotation: Rot3::IDENTITY,
        translation_m: [0.0; 3],
    };

    /// Maps a point from the child frame to the parent frame.
    #[inline]
    pub fn transform_point(&self, p: Vec3) -> Vec3 {
        add(self.rotation.apply(p), self.translation_m)
    }
    /// The inverse transform (`child_from_parent`).
    pub fn inverse(&self) -> Pose {
        let rt = self.rotation.transpose();
        Pose {
            rotation: rt,
            translation_m: scale(rt.apply(self.translation_m), -1.0),
        }
    }
    /// self ∘ other (`a_from_b` ∘ `b_from_c` = `a_from_c`).
    pub fn compose(&self, other: &Pose) -> Pose {
        Pose {
            rotation: self.rotation.mul(&other.rotation),
            translation_m: self.transform_point(other.translation_m),
        }
    }

    /// `world_from_camera` of a camera at `eye_m` looking at `target_m` with world z up, rotated
    /// by `roll_rad` about its optical axis. Camera axes: x right, y down, z forward.
    /// Returns `None` if the view direction is vertical or zero (the roll reference is undefined).
    pub fn look_at(eye_m: Vec3, target_m: Vec3, roll_rad: f64) -> Option<Pose> {
        let forward = sub(target_m, eye_m);
        if norm(forward) < 1e-9 {
            return None;
        }
        let forward = normalize(forward);
        let right = cross(forward, [0.0, 0.0, 1.0]);
        if norm(right) < 1e-6 {
            return None;
        }
        let right = normalize(right);
        let down = cross(forward, right);
        let base = Rot3::from_columns(right, down, forward);
        Some(Pose {
            rotation: base.mul(&Rot3::about_z(roll_rad)),
            translation_m: eye_m,
        })
    }
}

/// An analytic solid in its own local frame (centred at the local origin).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Shape {
    /// Sphere of the given radius.
    Sphere {
        /// Radius, m.
        radius_m: f64,
    },
    /// Axis-aligned ellipsoid x²/a² + y²/b² + z²/c² = 1.
    Ellipsoid {
        /// Semi-axes (a, b, c), m.
        semi_axes_m: Vec3,
    },
    /// Cylinder along local z with flat caps at z = ±half_height.
    CappedCylinder {
        /// Radius, m.
        radius_m: f64,
        /// Half of the height, m.
        half_height_m: f64,
    },
    /// Box with faces at ±half_extents.
    Cuboid {
        /// Half extents along x, y, z, m.
        half_extents_m: Vec3,
    },
}

impl Shape {
    /// Radius of a sphere about the local origin that contains the shape, m.
    pub fn bounding_radius_m(&self) -> f64 {
        match *self {
            Shape::Sphere { radius_m } => radius_m,
            Shape::Ellipsoid { semi_axes_m: a } => a[0].max(a[1]).max(a[2]),
            Shape::CappedCylinder {
                radius_m,
                half_height_m,
            } => radius_m.hypot(half_height_m),
            Shape::Cuboid { half_extents_m: h } => norm(h),
        }
    }

    /// Nearest intersection t > `t_min` of the ray o + t·d (local frame, `d` need not be unit)
    /// with the surface, and the outward surface normal (local frame, not normalised).
    pub fn intersect(&self, o: Vec3, d: Vec3, t_min: f64) -> Option<(f64, Vec3)> {
        match *self {
            Shape::Sphere { radius_m } => {
                let t =
                    quadratic_entry(dot(d, d), dot(o, d), dot(o, o) - radius_m * radius_m, t_min)?;
                Some((t, add(o, scale(d, t))))
            }
            Shape::Ellipsoid { semi_axes_m: s } => {
                // Scale to the unit sphere; t is unchanged.
                let os = [o[0] / s[0], o[1] / s[1], o[2] / s[2]];
                let ds = [d[0] / s[0], d[1] / s[1], d[2] / s[2]];
                let t = quadratic_entry(dot(ds, ds), dot(os, ds), dot(os, os) - 1.0, t_min)?;
                let p = add(o, scale(d, t));
                Some((
                    t,
                    [
                        p[0] / (s[0] * s[0]),
                        p[1] / (s[1] * s[1]),
                        p[2] / (s[2] * s[2]),
                    ],
                ))
            }
            Shape::CappedCylinder {
                radius_m: r,
                half_height_m: h,
            } => {
                let mut best: Option<(f64, Vec3)> = None;
                // Lateral surface.
                let a = d[0] * d[0] + d[1] * d[1];
                if a > 0.0 {
                    let b = o[0] * d[0] + o[1] * d[1];
                    let c = o[0] * o[0] + o[1] * o[1] - r * r;
                    let disc = b * b - a * c;
                    if disc >= 0.0 {
                        let sq = disc.sqrt();
                        for t in [(-b - sq) / a, (-b + sq) / a] {
                            if t > t_min {
                                let z = o[2] + t * d[2];
                                if z.abs() <= h {
                                    best = Some((t, [o[0] + t * d[0], o[1] + t * d[1], 0.0]));
                                    break;
                                }
                            }
                        }
                    }
                }
                // Caps.
                if d[2] != 0.0 {
                    for (zc, n) in [(h, 1.0), (-h, -1.0)] {
                        let t = (zc - o[2]) / d[2];
                        if t > t_min && best.is_none_or(|(bt, _)| t < bt) {
                            let x = o[0] + t * d[0];
                            let y = o[1] + t * d[1];
                            if x * x + y * y <= r * r {
                                best = Some((t, [0.0, 0.0, n]));
                            }
                        }
                    }
                }
                best
            }
            Shape::Cuboid { half_extents_m: h } => {
                let lo_off = [-h[0] - o[0], -h[1] - o[1], -h[2] - o[2]];
                let hi_off = [h[0] - o[0], h[1] - o[1], h[2] - o[2]];
                cuboid_slab(&o, &h, &lo_off, &hi_off, d, t_min).map(|(t, f)| (t, face_normal(f)))
            }
        }
    }
}

/// Nearest intersection t > `t_min` of the ray o + t·d with the box |p_k| ≤ h_k (slab method),
/// and the face it enters (or leaves, from inside) as an index for [`face_normal`]. `lo_off` and `hi_off`
/// are −h − o and h − o per axis: they depend on the ray origin only, so a renderer casting many
/// rays from one camera computes them once per solid.
///
/// Each axis gives the interval between its two slab planes; the ray is inside the box between
/// the largest entry and the smallest exit (the first axis wins ties). The axes are evaluated
/// unrolled and the emptiness of the interval is checked once at the end, which is the same as
/// checking after every axis (entries only grow, exits only shrink).
#[inline(always)]
pub(crate) fn cuboid_slab(
    o: &Vec3,
    h: &Vec3,
    lo_off: &Vec3,
    hi_off: &Vec3,
    d: Vec3,
    t_min: f64,
) -> Option<(f64, usize)> {
    let mut t_near = f64::NEG_INFINITY;
    let mut t_far = f64::INFINITY;
    let mut axis_near = 0usize;
    let mut sign_near = 1.0;
    let mut axis_far = 0usize;
    let mut sign_far = 1.0;
    macro_rules! axis {
        ($k:expr) => {
            if d[$k] == 0.0 {
                if o[$k].abs() > h[$k] {
                    return None;
                }
            } else {
                let inv = 1.0 / d[$k];
                let t1 = lo_off[$k] * inv;
                let t2 = hi_off[$k] * inv;
                let (lo, hi, s_lo) = if t1 < t2 {
                    (t1, t2, -1.0)
                } else {
                    (t2, t1, 1.0)
                };
                if lo > t_near {
                    t_near = lo;
                    axis_near = $k;
                    sign_near = s_lo;
                }
                if hi < t_far {
                    t_far = hi;
                    axis_far = $k;
                    sign_far = -s_lo;
                }
            }
        };
    }
    axis!(0);
    axis!(1);
    axis!(2);
    if t_near > t_far {
        return None;
    }
    if t_near > t_min {
        Some((t_near, face(axis_near, sign_near)))
    } else if t_far > t_min {
        Some((t_far, face(axis_far, sign_far)))
    } else {
        None
    }
}

/// Index 0..6 of the box face with outward normal `sign`·e_axis, as [`cuboid_slab`] returns it:
/// 2·axis + (sign > 0).
#[inline(always)]
fn face(axis: usize, sign: f64) -> usize {
    2 * axis + usize::from(sign > 0.0)
}

/// Outward unit normal (local frame) of box face `face` (see [`cuboid_slab`]).
#[inline]
pub(crate) fn face_normal(face: usize) -> Vec3 {
    let mut n = [0.0; 3];
    n[face / 2] = if face % 2 == 1 { 1.0 } else { -1.0 };
    n
}

/// Smallest root t > t_min of a·t² + 2·b·t + c = 0 (a > 0), if any.
#[inline]
fn quadratic_entry(a: f64, b: f64, c: f64, t_min: f64) -> Option<f64> {
    let disc = b * b - a * c;
    if disc < 0.0 || a <= 0.0 {
        return None;
    }
    let sq = disc.sqrt();
    let t0 = (-b - sq) / a;
    if t0 > t_min {
        return Some(t0);
    }
    let t1 = (-b + sq) / a;
    (t1 > t_min).then_some(t1)
}

/// A shape placed in the world with a pixel label.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Solid {
    /// The shape in its local frame.
    pub shape: Shape,
    /// `world_from_local`.
    pub pose: Pose,
    /// Label written for pixels that see this solid.
    pub label: u16,
}

/// An infinite plane n·p = offset, visible from the side its unit normal points to.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct InfinitePlane {
    /// Unit normal, world frame, pointing to the visible side.
    pub normal: Vec3,
    /// n·p of the plane's points, m.
    pub offset_m: f64,
    /// Label written for pixels that see this plane.
    pub label: u16,
}

#[cfg(test)]
mod tests {
    use super::*;
    use exograsp_core::rng::Rng;

    /// The slab method with the emptiness check after every axis.
    fn slab_axis_by_axis(o: Vec3, d: Vec3, h: Vec3, t_min: f64) -> Option<(f64, Vec3)> {
        let (mut t_near, mut t_far) = (f64::NEG_INFINITY, f64::INFINITY);
        let (mut axis_near, mut sign_near, mut axis_far, mut sign_far) = (0, 1.0, 0, 1.0);
        for k in 0..3 {
            if d[k] == 0.0 {
                if o[k].abs() > h[k] {
                    return None;
                }
                continue;
            }
            let inv = 1.0 / d[k];
            let t1 = (-h[k] - o[k]) * inv;
            let t2 = (h[k] - o[k]) * inv;
            let (lo, hi, s_lo) = if t1 < t2 {
                (t1, t2, -1.0)
            } else {
                (t2, t1, 1.0)
            };
            if lo > t_near {
                (t_near, axis_near, sign_near) = (lo, k, s_lo);
            }
            if hi < t_far {
                (t_far, axis_far, sign_far) = (hi, k, -s_lo);
            }
            if t_near > t_far {
                return None;
            }
        }
        let (t, axis, sign) = if t_near > t_min {
            (t_near, axis_near, sign_near)
        } else if t_far > t_min {
            (t_far, axis_far, sign_far)
        } else {
            return None;
        };
        let mut n = [0.0; 3];
        n[axis] = sign;
        Some((t, n))
    }

    #[test]
    fn cuboid_slab_equals_the_axis_by_axis_slab_method() {
        let mut rng = Rng::new(3);
        let mut r = |s: f64| s * (2.0 * rng.unit_f64() - 1.0);
        let (mut hits, mut misses) = (0, 0);
        for i in 0..200_000 {
            let h = [
                0.01 + r(0.3).abs(),
                0.01 + r(0.3).abs(),
                0.01 + r(0.3).abs(),
            ];
            let o = [r(1.0), r(1.0), r(1.0)];
            // Aim near the box; some directions have zero components, some origins lie inside.
            let mut d = [r(0.4) - o[0], r(0.4) - o[1], r(0.4) - o[2]];
            if i % 7 == 0 {
                d[i % 3] = 0.0;
            }
            let shape = Shape::Cuboid { half_extents_m: h };
            let got = shape.intersect(o, d, 1e-6);
            let want = slab_axis_by_axis(o, d, h, 1e-6);
            match (got, want) {
                (Some((t, n)), Some((t2, n2))) => {
                    assert_eq!(
                        (t.to_bits(), n),
                        (t2.to_bits(), n2),
                        "o {o:?} d {d:?} h {h:?}"
                    );
                    hits += 1;
                }
                (None, None) => misses += 1,
                _ => panic!("o {o:?} d {d:?} h {h:?}: {got:?} vs {want:?}"),
            }
        }
        assert!(
            hits > 10_000 && misses > 10_000,
            "{hits} hits, {misses} misses"
        );
    }
}
