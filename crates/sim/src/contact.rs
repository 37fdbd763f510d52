//! Exact distances between the scene's solids, for placing objects in contact: support
//! functions of the analytic primitives and the GJK distance algorithm (Gilbert, Johnson and
//! Keerthi, "A fast procedure for computing the distance between complex objects in
//! three-dimensional space", IEEE J. Robotics and Automation 1988) on their Minkowski difference.
//!
//! Every primitive ([`Shape`]) is convex; an object is the union of its parts (one, or the five
//! spheres of the pear), so the distance between two objects is the smallest distance between a
//! part of one and a part of the other.

use crate::geometry::{add, dot, norm, scale, sub, Pose, Shape, Vec3};

/// The farthest point of `shape` (local frame) in direction `u` (any length; a zero `u` gives
/// some point of the surface): the support function's argmax, max over p of u·p.
pub fn shape_support(shape: &Shape, u: Vec3) -> Vec3 {
    let sgn = |x: f64| if x < 0.0 { -1.0 } else { 1.0 };
    match *shape {
        Shape::Sphere { radius_m } => {
            let n = norm(u);
            if n > 0.0 {
                scale(u, radius_m / n)
            } else {
                [0.0, 0.0, radius_m]
            }
        }
        Shape::Ellipsoid { semi_axes_m: a } => {
            // x = A²u / ‖Au‖ for the ellipsoid {x : ‖A⁻¹x‖ ≤ 1}, A = diag(a).
            let au = [a[0] * u[0], a[1] * u[1], a[2] * u[2]];
            let n = norm(au);
            if n > 0.0 {
                [a[0] * au[0] / n, a[1] * au[1] / n, a[2] * au[2] / n]
            } else {
                [0.0, 0.0, a[2]]
            }
        }
        Shape::CappedCylinder {
            radius_m,
            half_height_m,
        } => {
            let q = u[0].hypot(u[1]);
            let (x, y) = if q > 0.0 {
                (radius_m * u[0] / q, radius_m * u[1] / q)
            } else {
                (0.0, 0.0)
            };
            [x, y, sgn(u[2]) * half_height_m]
        }
        Shape::Cuboid { half_extents_m: h } => {
            [sgn(u[0]) * h[0], sgn(u[1]) * h[1], sgn(u[2]) * h[2]]
        }
    }
}

/// A convex primitive placed in the world (`pose` is `world_from_local`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConvexPart {
    /// The primitive.
    pub shape: Shape,
    /// Where it is.
    pub pose: Pose,
}

impl ConvexPart {
    /// The farthest point of the part in direction `u`, world frame.
    pub fn support(&self, u: Vec3) -> Vec3 {
        let local = self.pose.rotation.apply_transpose(u);
        self.pose.transform_point(shape_support(&self.shape, local))
    }

    /// The part moved by `offset_m`.
    pub fn translated(&self, offset_m: Vec3) -> Self {
        Self {
            shape: self.shape,
            pose: Pose {
                rotation: self.pose.rotation,
                translation_m: add(self.pose.translation_m, offset_m),
            },
        }
    }

    /// max over the part of u·p (u a unit vector): how far the part reaches along `u`.
    pub fn extent_m(&self, u: Vec3) -> f64 {
        dot(u, self.support(u))
    }
}

/// Most GJK iterations; smooth shapes converge to the tolerance in a few dozen.
const GJK_MAX_ITERATIONS: usize = 200;
/// GJK stops when its upper and lower bounds on the distance are this close, m (1 nm).
const GJK_TOLERANCE_M: f64 = 1e-9;

/// The point of the affine hull of `pts` nearest the origin, if its barycentric coordinates are
/// all ≥ 0 (it then lies in their convex hull) and the points are affinely independent.
fn affine_closest(pts: &[Vec3]) -> Option<Vec3> {
    let p0 = pts[0];
    let k = pts.len() - 1;
    if k == 0 {
        return Some(p0);
    }
    let e: Vec<Vec3> = pts[1..].iter().map(|&p| sub(p, p0)).collect();
    // Normal equations G λ = b, G_ij = e_i·e_j, b_i = −e_i·p0 (k ≤ 3), by Gaussian elimination.
    let mut m = [[0.0f64; 4]; 3];
    let mut scale_sq = 0.0f64;
    for i in 0..k {
        for j in 0..k {
            m[i][j] = dot(e[i], e[j]);
        }
        m[i][k] = -dot(e[i], p0);
        scale_sq = scale_sq.max(m[i][i]);
    }
    for col in 0..k {
        let piv = (col..k).max_by(|&a, &b| m[a][col].abs().total_cmp(&m[b][col].abs()))?;
        if m[piv][col].abs() <= 1e-13 * scale_sq.max(f64::MIN_POSITIVE) {
            return None;
        }
        m.swap(col, piv);
        let pivot_row = m[col];
        for (r, row) in m.iter_mut().enumerate().take(k) {
            if r != col {
                let f = row[col] / pivot_row[col];
                for (x, &p) in row.iter_mut().zip(&pivot_row).skip(col).take(k + 1 - col) {
                    *x -= f * p;
                }
            }
        }
    }
    let lambda: Vec<f64> = (0..k).map(|i| m[i][k] / m[i][i]).collect();
    let first = 1.0 - lambda.iter().sum::<f64>();
    const EPS: f64 = -1e-12;
    if first < EPS || lambda.iter().any(|&l| l < EPS) {
        return None;
    }
    Some(
        e.iter()
            .zip(&lambda)
            .fold(p0, |acc, (&ei, &l)| add(acc, scale(ei, l))),
    )
}

/// The point of the convex hull of `simplex` (1–4 points) nearest the origin, and the smallest
/// subset of the points whose hull holds it (brute force over the at most 15 subsets).
fn closest_on_simplex(simplex: &[Vec3]) -> (Vec3, Vec<Vec3>) {
    let n = simplex.len();
    let mut best: Option<(f64, u32, Vec3, usize)> = None;
    for mask in 1usize..(1 << n) {
        let pts: Vec<Vec3> = (0..n)
            .filter(|i| mask & (1 << i) != 0)
            .map(|i| simplex[i])
            .collect();
        if let Some(p) = affine_closest(&pts) {
            let d = dot(p, p);
            let count = mask.count_ones();
            let better = match best {
                None => true,
                Some((bd, bc, _, _)) => d < bd * (1.0 - 1e-12) - 1e-30 || (d <= bd && count < bc),
            };
            if better {
                best = Some((d, count, p, mask));
            }
        }
    }
    match best {
        Some((_, _, p, mask)) => (
            p,
            (0..n)
                .filter(|i| mask & (1 << i) != 0)
                .map(|i| simplex[i])
                .collect(),
        ),
        // Every vertex alone is a valid subset, so this is not reached; keep the last point.
        None => (simplex[n - 1], vec![simplex[n - 1]]),
    }
}

/// Euclidean distance between two convex parts, m (0 when they touch or overlap), by GJK.
pub fn convex_distance_m(a: &ConvexPart, b: &ConvexPart) -> f64 {
    // Support of the Minkowski difference A − B in direction u.
    let support = |u: Vec3| sub(a.support(u), b.support(scale(u, -1.0)));
    // The centres' difference is a point of A − B (every primitive holds its centre).
    let mut v = sub(a.pose.translation_m, b.pose.translation_m);
    if dot(v, v) == 0.0 {
        return 0.0;
    }
    let mut simplex: Vec<Vec3> = Vec::with_capacity(4);
    for _ in 0..GJK_MAX_ITERATIONS {
        let vv = dot(v, v);
        let v_norm = vv.sqrt();
        if v_norm < 1e-12 {
            return 0.0;
        }
        let w = support(scale(v, -1.0));
        // ‖v‖ bounds the distance from above, v·w/‖v‖ from below.
        let lower = dot(v, w) / v_norm;
        if v_norm - lower <= GJK_TOLERANCE_M {
            return v_norm.max(0.0);
        }
        if simplex.iter().any(|&p| norm(sub(p, w)) < 1e-15) {
            return v_norm;
        }
        simplex.push(w);
        let (closest, kept) = closest_on_simplex(&simplex);
        simplex = kept;
        v = closest;
        if simplex.len() == 4 {
            // The origin is inside the tetrahedron: the parts overlap.
            return 0.0;
        }
    }
    norm(v)
}

/// Smallest distance between a part of `a` and a part of `b`, m (0 when they touch or overlap).
pub fn parts_distance_m(a: &[ConvexPart], b: &[ConvexPart]) -> f64 {
    a.iter()
        .flat_map(|pa| b.iter().map(move |pb| convex_distance_m(pa, pb)))
        .fold(f64::INFINITY, f64::min)
}

/// How far the union of `parts` reaches along the unit vector `u`, m.
pub fn parts_extent_m(parts: &[ConvexPart], u: Vec3) -> f64 {
    parts
        .iter()
        .map(|p| p.extent_m(u))
        .fold(f64::NEG_INFINITY, f64::max)
}

/// The offset `t` (m) along the unit vector `u` at which `moving`, translated by t·u, is at
/// distance `gap_m` from `fixed`, found by bisection on [0, `t_far_m`]: `moving` must overlap
/// `fixed` at t = 0 and be farther than `gap_m` at `t_far_m`. The returned offset is on the far
/// side of the bisection, so the distance there is ≥ `gap_m` (within GJK's 1 nm) and exceeds it
/// by at most the bracket's final width (below 1 nm after 60 halvings of a ≤ 1 m bracket).
/// `None` when the bracket does not hold.
pub fn offset_at_gap_m(
    fixed: &[ConvexPart],
    moving: &[ConvexPart],
    u: Vec3,
    gap_m: f64,
    t_far_m: f64,
) -> Option<f64> {
    let f = |t: f64| {
        let moved: Vec<ConvexPart> = moving.iter().map(|p| p.translated(scale(u, t))).collect();
        parts_distance_m(fixed, &moved)
    };
    let (mut lo, mut hi) = (0.0, t_far_m);
    if f(lo) > gap_m || f(hi) <= gap_m {
        return None;
    }
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if f(mid) <= gap_m {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(hi)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Rot3;
    use proptest::prelude::*;

    fn at(shape: Shape, x: f64, y: f64, z: f64) -> ConvexPart {
        ConvexPart {
            shape,
            pose: Pose {
                rotation: Rot3::IDENTITY,
                translation_m: [x, y, z],
            },
        }
    }

    fn sphere(r: f64) -> Shape {
        Shape::Sphere { radius_m: r }
    }

    fn cuboid(hx: f64, hy: f64, hz: f64) -> Shape {
        Shape::Cuboid {
            half_extents_m: [hx, hy, hz],
        }
    }

    /// Distance from a point to an axis-aligned box centred at the origin (closed form).
    fn point_box_distance(p: Vec3, h: Vec3) -> f64 {
        let d: Vec<f64> = (0..3).map(|k| (p[k].abs() - h[k]).max(0.0)).collect();
        (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
    }

    #[test]
    fn supports_reach_the_extents() {
        let e = Shape::Ellipsoid {
            semi_axes_m: [0.1, 0.02, 0.03],
        };
        assert!((shape_support(&e, [1.0, 0.0, 0.0])[0] - 0.1).abs() < 1e-15);
        assert!((shape_support(&e, [0.0, 0.0, -2.0])[2] + 0.03).abs() < 1e-15);
        let c = Shape::CappedCylinder {
            radius_m: 0.04,
            half_height_m: 0.05,
        };
        let s = shape_support(&c, [1.0, 1.0, 1.0]);
        assert!((s[0].hypot(s[1]) - 0.04).abs() < 1e-15 && s[2] == 0.05);
        // A rotated part: a cuboid yawed 90° reaches its y extent along world x.
        let p = ConvexPart {
            shape: cuboid(0.1, 0.02, 0.03),
            pose: Pose {
                rotation: Rot3::about_z(std::f64::consts::FRAC_PI_2),
                translation_m: [1.0, 0.0, 0.0],
            },
        };
        assert!((p.extent_m([1.0, 0.0, 0.0]) - 1.02).abs() < 1e-12);
    }

    #[test]
    fn distances_match_closed_forms() {
        let a = at(sphere(0.05), 0.0, 0.0, 0.0);
        let b = at(sphere(0.03), 0.1, 0.02, 0.0);
        let want = (0.1f64.hypot(0.02)) - 0.08;
        assert!((convex_distance_m(&a, &b) - want).abs() < 1e-9);
        // Overlapping spheres.
        let c = at(sphere(0.03), 0.05, 0.0, 0.0);
        assert_eq!(convex_distance_m(&a, &c), 0.0);
        // Box faces 2 mm apart.
        let p = at(cuboid(0.05, 0.05, 0.05), 0.0, 0.0, 0.0);
        let q = at(cuboid(0.02, 0.1, 0.03), 0.072, 0.01, 0.0);
        assert!((convex_distance_m(&p, &q) - 0.002).abs() < 1e-9);
        // Upright cylinders side by side: centre distance − radii.
        let cyl = |r: f64| Shape::CappedCylinder {
            radius_m: r,
            half_height_m: 0.05,
        };
        let u = at(cyl(0.04), 0.0, 0.0, 0.05);
        let v = at(cyl(0.03), 0.08, 0.0201, 0.06);
        let want = 0.08f64.hypot(0.0201) - 0.07;
        assert!((convex_distance_m(&u, &v) - want).abs() < 1e-9, "{want}");
        // Touching boxes: 0.
        let r = at(cuboid(0.05, 0.05, 0.05), 0.1, 0.0, 0.0);
        assert!(convex_distance_m(&p, &r) < 1e-9);
    }

    #[test]
    fn offset_at_gap_brackets_the_gap() {
        let fixed = [at(sphere(0.05), 0.0, 0.0, 0.05)];
        let moving = [at(sphere(0.03), 0.0, 0.0, 0.03)];
        let u = [0.6, 0.8, 0.0];
        let t = offset_at_gap_m(&fixed, &moving, u, 0.002, 0.5).unwrap();
        // Centres at heights 0.05 and 0.03: distance at offset t is hypot(t, 0.02) − 0.08.
        let want = (0.082f64 * 0.082 - 0.02 * 0.02).sqrt();
        assert!((t - want).abs() < 1e-8, "{t} {want}");
        // No bracket: already farther than the gap at t = 0.
        let far = [at(sphere(0.01), 1.0, 0.0, 0.01)];
        assert!(offset_at_gap_m(&fixed, &far, u, 0.002, 0.5).is_none());
    }

    proptest! {
        /// GJK agrees with the closed forms of sphere–sphere and sphere–box distances.
        #[test]
        fn gjk_matches_closed_forms(
            r1 in 0.005f64..0.2, r2 in 0.005f64..0.2,
            x in -0.5f64..0.5, y in -0.5f64..0.5, z in -0.5f64..0.5,
            hx in 0.005f64..0.2, hy in 0.005f64..0.2, hz in 0.005f64..0.2,
        ) {
            let a = at(sphere(r1), 0.0, 0.0, 0.0);
            let b = at(sphere(r2), x, y, z);
            let want = (norm([x, y, z]) - r1 - r2).max(0.0);
            prop_assert!((convex_distance_m(&a, &b) - want).abs() < 1e-7);
            let bx = at(cuboid(hx, hy, hz), 0.0, 0.0, 0.0);
            let want = (point_box_distance([x, y, z], [hx, hy, hz]) - r2).max(0.0);
            let got = convex_distance_m(&bx, &b);
            // Inside the box's rounded offset the distance is 0 for both.
            prop_assert!((got - want).abs() < 1e-7, "got {} want {}", got, want);
        }
    }
}
