//! Ideal (noise-free) ray casting of a scene into a pinhole camera (eq. 2–3 inverted): for every
//! pixel the depth z along the optical axis of the nearest surface, its label and the cosine of
//! the incidence angle.

use exograsp_core::Intrinsics;

use crate::geometry::{
    cuboid_slab, dot, face_normal, norm, InfinitePlane, Pose, Shape, Solid, Vec3,
};
use crate::scene::LABEL_NONE;

/// The ideal render of one frame (row-major, `width * height` long).
#[derive(Debug, Clone, PartialEq)]
pub struct IdealFrame {
    /// Width, px.
    pub width: u32,
    /// Height, px.
    pub height: u32,
    /// Depth z of the nearest surface along the optical axis, m; 0 where the ray hits nothing.
    pub depth_m: Vec<f64>,
    /// Label of the nearest surface; [`LABEL_NONE`] where nothing is hit.
    pub label: Vec<u16>,
    /// |cos| of the angle between the viewing ray and the surface normal (0 where no hit).
    pub cos_incidence: Vec<f32>,
}

/// A solid prepared for one camera: the ray origin in its local frame, its bounding sphere in
/// the camera frame, and everything else about it that does not depend on the pixel.
struct Prepared {
    shape: Shape,
    /// `local_from_camera` rotation is `rotation`ᵀ; the camera centre in local coordinates.
    origin_local: Vec3,
    /// `camera_from_local` rotation.
    rotation: crate::geometry::Rot3,
    bound_centre: Vec3,
    /// |c|² − r² of the bounding sphere (the constant term of its ray quadratic).
    bound_c: f64,
    /// Whether the shape is a cuboid, tested by [`cuboid_slab`] with the three fields below.
    cuboid: bool,
    /// Cuboid half extents h.
    slab_h: Vec3,
    /// Cuboid slab offsets −h − o per axis.
    slab_lo: Vec3,
    /// Cuboid slab offsets h − o per axis.
    slab_hi: Vec3,
    /// Cuboid face normals in the camera frame (`rotation` applied to [`face_normal`]) and
    /// their norms, per face index of [`cuboid_slab`].
    face_normals_c: [(Vec3, f64); 6],
    label: u16,
    /// Conservative pixel rectangle [u0, u1] × [v0, v1] containing the solid's image.
    rect: [f64; 4],
}

/// Conservative pixel rectangle of the image of a sphere (camera frame, centre `c`, radius `r`):
/// the exact extremes of x/z and y/z over the sphere when it lies in front of the camera, else
/// the whole plane.
fn sphere_rect(c: Vec3, r: f64, intr: &Intrinsics) -> [f64; 4] {
    let everything = [
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
    ];
    let (x, y, z) = (c[0], c[1], c[2]);
    let den = z * z - r * r;
    if z <= r || den <= 1e-12 {
        return everything;
    }
    // Extremes of a/z for a ∈ {x, y}: (a·z ± r·√(a² + z² − r²)) / (z² − r²).
    let ext = |a: f64| {
        let s = r * (a * a + den).sqrt();
        ((a * z - s) / den, (a * z + s) / den)
    };
    let (xl, xh) = ext(x);
    let (yl, yh) = ext(y);
    // One pixel of margin for rounding.
    [
        intr.cx + intr.fx * xl - 1.0,
        intr.cx + intr.fx * xh + 1.0,
        intr.cy + intr.fy * yl - 1.0,
        intr.cy + intr.fy * yh + 1.0,
    ]
}

/// Half extents of a box about the local origin that contains the shape (`None` for a sphere,
/// whose [`sphere_rect`] is already exact).
fn local_box(shape: &Shape) -> Option<Vec3> {
    match *shape {
        Shape::Sphere { .. } => None,
        Shape::Ellipsoid { semi_axes_m } => Some(semi_axes_m),
        Shape::CappedCylinder {
            radius_m,
            half_height_m,
        } => Some([radius_m, radius_m, half_height_m]),
        Shape::Cuboid { half_extents_m } => Some(half_extents_m),
    }
}

/// Conservative pixel rectangle of the image of the box |p_k| ≤ h_k placed by
/// `camera_from_local`: the bounding rectangle of its 8 projected corners (perspective
/// projection maps the box, when entirely in front of the camera, into the convex hull of the
/// corners' images), with one pixel of margin. `None` when a corner is not in front of the camera.
fn box_rect(h: Vec3, camera_from_local: &Pose, intr: &Intrinsics) -> Option<[f64; 4]> {
    let mut r = [
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    ];
    for sx in [-1.0, 1.0] {
        for sy in [-1.0, 1.0] {
            for sz in [-1.0, 1.0] {
                let p = camera_from_local.transform_point([sx * h[0], sy * h[1], sz * h[2]]);
                if p[2].is_nan() || p[2] <= 1e-3 {
                    return None;
                }
                let u = intr.cx + intr.fx * p[0] / p[2];
                let v = intr.cy + intr.fy * p[1] / p[2];
                r = [r[0].min(u), r[1].max(u), r[2].min(v), r[3].max(v)];
            }
        }
    }
    Some([r[0] - 1.0, r[1] + 1.0, r[2] - 1.0, r[3] + 1.0])
}

/// A run of pixels [u0, u1) of one image row whose candidate solids are `first..first + len`
/// of the row's candidate list.
struct Segment {
    u0: usize,
    u1: usize,
    first: usize,
    len: usize,
}

/// Renders `solids` and `planes` (world frame) seen by a camera at `world_from_camera` with
/// intrinsics `intr`. Depth is the z coordinate in the camera frame (the quantity a RealSense
/// depth image stores), not the range along the ray.
///
/// Each solid is tested only by the pixels inside a conservative rectangle of its image (its
/// bounding sphere's, tightened by its bounding box's projected corners). Per image row, the
/// row is cut at the rectangles' edges into segments with a fixed list of candidate solids,
/// so the per-pixel loop runs over exactly the candidates, in scene order.
pub fn render(
    solids: &[Solid],
    planes: &[InfinitePlane],
    world_from_camera: &Pose,
    intr: &Intrinsics,
) -> IdealFrame {
    let camera_from_world = world_from_camera.inverse();
    let prepared: Vec<Prepared> = solids
        .iter()
        .map(|s| {
            let camera_from_local = camera_from_world.compose(&s.pose);
            let local_from_camera = camera_from_local.inverse();
            let r = s.shape.bounding_radius_m();
            let mut rect = sphere_rect(camera_from_local.translation_m, r, intr);
            if let Some(b) = local_box(&s.shape).and_then(|h| box_rect(h, &camera_from_local, intr))
            {
                rect = [
                    rect[0].max(b[0]),
                    rect[1].min(b[1]),
                    rect[2].max(b[2]),
                    rect[3].min(b[3]),
                ];
            }
            let o = local_from_camera.translation_m;
            let (cuboid, h) = match s.shape {
                Shape::Cuboid { half_extents_m } => (true, half_extents_m),
                _ => (false, [0.0; 3]),
            };
            let c = camera_from_local.translation_m;
            Prepared {
                rect,
                shape: s.shape,
                origin_local: o,
                rotation: camera_from_local.rotation,
                bound_centre: c,
                bound_c: dot(c, c) - r * r,
                cuboid,
                slab_h: h,
                slab_lo: [-h[0] - o[0], -h[1] - o[1], -h[2] - o[2]],
                slab_hi: [h[0] - o[0], h[1] - o[1], h[2] - o[2]],
                face_normals_c: std::array::from_fn(|f| {
                    let n = camera_from_local.rotation.apply(face_normal(f));
                    (n, norm(n))
                }),
                label: s.label,
            }
        })
        .collect();
    // Planes in the camera frame: n_c·p = offset − n_w·t_wc.
    let planes_c: Vec<(Vec3, f64, f64, u16)> = planes
        .iter()
        .map(|p| {
            let n_c = camera_from_world.rotation.apply(p.normal);
            let off = p.offset_m - dot(p.normal, world_from_camera.translation_m);
            (n_c, norm(n_c), off, p.label)
        })
        .collect();

    let w = intr.width as usize;
    let n = w * intr.height as usize;
    let mut depth_m = vec![0.0; n];
    let mut label = vec![LABEL_NONE; n];
    let mut cos_incidence = vec![0.0f32; n];
    const T_MIN: f64 = 1e-6;
    // Normalised x of every column.
    let xs: Vec<f64> = (0..intr.width)
        .map(|u| (f64::from(u) - intr.cx) / intr.fx)
        .collect();
    let last_u = (w - 1) as f64;
    // Per row: the candidates' pixel spans [lo, hi], the cut points, the segments and their
    // candidate lists (reused across rows).
    let mut spans: Vec<(usize, usize, usize)> = Vec::with_capacity(prepared.len());
    let mut cuts: Vec<usize> = Vec::with_capacity(2 * prepared.len() + 2);
    let mut segments: Vec<Segment> = Vec::with_capacity(2 * prepared.len() + 1);
    let mut lists: Vec<&Prepared> = Vec::new();
    for v in 0..intr.height {
        let y = (f64::from(v) - intr.cy) / intr.fy;
        let vf = f64::from(v);
        spans.clear();
        for (k, p) in prepared.iter().enumerate() {
            let r = p.rect;
            // The pixels u with r0 ≤ u ≤ r1 (no pixel if a bound is NaN).
            if vf >= r[2] && vf <= r[3] && r[0] <= last_u && r[1] >= 0.0 {
                let lo = if r[0] > 0.0 { r[0].ceil() as usize } else { 0 };
                let hi = if r[1] < last_u {
                    r[1].floor() as usize
                } else {
                    w - 1
                };
                if lo <= hi {
                    spans.push((lo, hi, k));
                }
            }
        }
        cuts.clear();
        cuts.push(0);
        cuts.push(w);
        for &(lo, hi, _) in &spans {
            cuts.push(lo);
            cuts.push(hi + 1);
        }
        cuts.sort_unstable();
        cuts.dedup();
        segments.clear();
        lists.clear();
        for c in cuts.windows(2) {
            let first = lists.len();
            lists.extend(
                spans
                    .iter()
                    .filter(|&&(lo, hi, _)| lo <= c[0] && c[0] <= hi)
                    .map(|&(_, _, k)| &prepared[k]),
            );
            segments.push(Segment {
                u0: c[0],
                u1: c[1],
                first,
                len: lists.len() - first,
            });
        }
        let row = v as usize * w;
        for seg in &segments {
            let candidates = &lists[seg.first..seg.first + seg.len];
            for (u, &x) in (seg.u0..seg.u1).zip(&xs[seg.u0..seg.u1]) {
                let d: Vec3 = [x, y, 1.0];
                let dd = dot(d, d);
                let mut best_t = f64::INFINITY;
                let mut best_label = LABEL_NONE;
                let mut best_normal: Vec3 = [0.0; 3];
                // ‖best_normal‖ when known ahead (cuboid faces, planes), else NaN.
                let mut best_norm = f64::NAN;
                for &p in candidates {
                    // Bounding sphere: origin 0, |t·d − c|² = r².
                    let b = dot(d, p.bound_centre);
                    let disc = b * b - dd * p.bound_c;
                    if disc < 0.0 {
                        continue;
                    }
                    let sq = disc.sqrt();
                    let t_far = (b + sq) / dd;
                    let t_near = (b - sq) / dd;
                    if t_far <= T_MIN || t_near >= best_t {
                        continue;
                    }
                    let d_local = p.rotation.apply_transpose(d);
                    if p.cuboid {
                        let hit = cuboid_slab(
                            &p.origin_local,
                            &p.slab_h,
                            &p.slab_lo,
                            &p.slab_hi,
                            d_local,
                            T_MIN,
                        );
                        if let Some((t, f)) = hit {
                            if t < best_t {
                                best_t = t;
                                best_label = p.label;
                                (best_normal, best_norm) = p.face_normals_c[f];
                            }
                        }
                    } else if let Some((t, n_local)) =
                        p.shape.intersect(p.origin_local, d_local, T_MIN)
                    {
                        if t < best_t {
                            best_t = t;
                            best_label = p.label;
                            best_normal = p.rotation.apply(n_local);
                            best_norm = f64::NAN;
                        }
                    }
                }
                for &(n_c, nn_c, off, l) in &planes_c {
                    let nd = dot(n_c, d);
                    if nd < 0.0 {
                        let t = off / nd;
                        if t > T_MIN && t < best_t {
                            best_t = t;
                            best_label = l;
                            best_normal = n_c;
                            best_norm = nn_c;
                        }
                    }
                }
                if best_t.is_finite() {
                    let i = row + u;
                    depth_m[i] = best_t;
                    label[i] = best_label;
                    let nn = if best_norm.is_nan() {
                        norm(best_normal)
                    } else {
                        best_norm
                    };
                    cos_incidence[i] = if nn > 0.0 {
                        (dot(best_normal, d).abs() / (nn * dd.sqrt())) as f32
                    } else {
                        1.0
                    };
                }
            }
        }
    }
    IdealFrame {
        width: intr.width,
        height: intr.height,
        depth_m,
        label,
        cos_incidence,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Rot3;

    fn camera_at_origin_looking_x() -> Pose {
        // Camera at the origin looking along world +x.
        Pose::look_at([0.0, 0.0, 1.0], [1.0, 0.0, 1.0], 0.0).unwrap()
    }

    /// The pre-culling renderer: every solid tested at every pixel (bounding sphere, then the
    /// shape), in scene order.
    fn render_every_solid(
        solids: &[Solid],
        planes: &[InfinitePlane],
        world_from_camera: &Pose,
        intr: &Intrinsics,
    ) -> IdealFrame {
        let camera_from_world = world_from_camera.inverse();
        let n = intr.width as usize * intr.height as usize;
        let mut f = IdealFrame {
            width: intr.width,
            height: intr.height,
            depth_m: vec![0.0; n],
            label: vec![LABEL_NONE; n],
            cos_incidence: vec![0.0; n],
        };
        for v in 0..intr.height {
            for u in 0..intr.width {
                let d: Vec3 = [
                    (f64::from(u) - intr.cx) / intr.fx,
                    (f64::from(v) - intr.cy) / intr.fy,
                    1.0,
                ];
                let dd = dot(d, d);
                let (mut best_t, mut best_label, mut best_normal) =
                    (f64::INFINITY, LABEL_NONE, [0.0; 3]);
                for s in solids {
                    let camera_from_local = camera_from_world.compose(&s.pose);
                    let c = camera_from_local.translation_m;
                    let r = s.shape.bounding_radius_m();
                    let b = dot(d, c);
                    let disc = b * b - dd * (dot(c, c) - r * r);
                    if disc < 0.0 {
                        continue;
                    }
                    let (t_far, t_near) = ((b + disc.sqrt()) / dd, (b - disc.sqrt()) / dd);
                    if t_far <= 1e-6 || t_near >= best_t {
                        continue;
                    }
                    let o = camera_from_local.inverse().translation_m;
                    let d_local = camera_from_local.rotation.apply_transpose(d);
                    if let Some((t, n_local)) = s.shape.intersect(o, d_local, 1e-6) {
                        if t < best_t {
                            best_t = t;
                            best_label = s.label;
                            best_normal = camera_from_local.rotation.apply(n_local);
                        }
                    }
                }
                for p in planes {
                    let n_c = camera_from_world.rotation.apply(p.normal);
                    let off = p.offset_m - dot(p.normal, world_from_camera.translation_m);
                    let nd = dot(n_c, d);
                    if nd < 0.0 {
                        let t = off / nd;
                        if t > 1e-6 && t < best_t {
                            best_t = t;
                            best_label = p.label;
                            best_normal = n_c;
                        }
                    }
                }
                if best_t.is_finite() {
                    let i = (v * intr.width + u) as usize;
                    f.depth_m[i] = best_t;
                    f.label[i] = best_label;
                    let nn = norm(best_normal);
                    f.cos_incidence[i] = if nn > 0.0 {
                        (dot(best_normal, d).abs() / (nn * dd.sqrt())) as f32
                    } else {
                        1.0
                    };
                }
            }
        }
        f
    }

    #[test]
    fn culling_changes_nothing() {
        // Screen-space culling only skips solids a ray cannot hit: the render equals testing
        // every solid at every pixel, bit for bit, on seeded scenes (with and without a wall).
        let intr = crate::d415_intrinsics(160, 120).unwrap();
        for seed in 0..12u64 {
            let cfg = crate::SceneConfig {
                wall: seed % 2 == 1,
                ..crate::SceneConfig::default()
            };
            let mut rng = exograsp_core::rng::Rng::new(seed);
            let (scene, pose) = crate::generate_scene(&cfg, &mut rng).unwrap();
            let (solids, planes) = (scene.solids(), scene.planes());
            let fast = render(&solids, &planes, &pose, &intr);
            let every = render_every_solid(&solids, &planes, &pose, &intr);
            assert!(
                fast.label.iter().any(|&l| l >= 10),
                "seed {seed}: no object seen"
            );
            assert_eq!(fast.label, every.label, "seed {seed}");
            let bits = |x: &[f64]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&fast.depth_m), bits(&every.depth_m), "seed {seed}");
            assert_eq!(fast.cos_incidence, every.cos_incidence, "seed {seed}");
        }
    }

    #[test]
    fn sphere_on_axis_has_expected_depth_and_extent() {
        // Sphere of radius r at distance d on the optical axis: depth at the centre pixel d − r,
        // image radius f·r/√(d² − r²) (tangent cone), so π·ρ² pixels.
        let intr = Intrinsics {
            width: 641,
            height: 481,
            fx: 600.0,
            fy: 600.0,
            cx: 320.0,
            cy: 240.0,
        };
        for (r, d) in [(0.05, 0.5), (0.0375, 1.0), (0.048, 0.3)] {
            let s = Solid {
                shape: Shape::Sphere { radius_m: r },
                pose: Pose {
                    rotation: Rot3::IDENTITY,
                    translation_m: [d, 0.0, 1.0],
                },
                label: 10,
            };
            let f = render(&[s], &[], &camera_at_origin_looking_x(), &intr);
            let centre = 240 * 641 + 320;
            assert!(
                (f.depth_m[centre] - (d - r)).abs() < 1e-9,
                "{}",
                f.depth_m[centre]
            );
            assert_eq!(f.label[centre], 10);
            let rho = 600.0 * r / (d * d - r * r).sqrt();
            let expected = std::f64::consts::PI * rho * rho;
            let count = f.label.iter().filter(|&&l| l == 10).count() as f64;
            assert!(
                (count - expected).abs() / expected < 0.02,
                "r={r} d={d}: {count} vs {expected}"
            );
            // Horizontal extent of the row through the centre: 2ρ + 1 px (± 1).
            let row: Vec<_> = (0..641).filter(|&u| f.label[240 * 641 + u] == 10).collect();
            let width = row.len() as f64;
            assert!(
                (width - (2.0 * rho + 1.0)).abs() <= 1.5,
                "{width} vs {}",
                2.0 * rho
            );
            // Every sphere pixel has depth within [d − r, d].
            for (i, &l) in f.label.iter().enumerate() {
                if l == 10 {
                    assert!(f.depth_m[i] >= d - r - 1e-9 && f.depth_m[i] <= d + 1e-9);
                } else {
                    assert_eq!(f.depth_m[i], 0.0);
                }
            }
        }
    }

    #[test]
    fn plane_depth_matches_closed_form() {
        // Camera 1 m above the floor looking straight down (tilted 1e-3 rad to define roll):
        // depth z = h / cos(tilt) everywhere within ~1e-6.
        let intr = Intrinsics::d415_640x480();
        let pose = Pose::look_at([0.0, 0.0, 1.0], [1e-3, 0.0, 0.0], 0.0).unwrap();
        let floor = InfinitePlane {
            normal: [0.0, 0.0, 1.0],
            offset_m: 0.0,
            label: 2,
        };
        let f = render(&[], &[floor], &pose, &intr);
        let i = 240 * 640 + 320;
        assert!((f.depth_m[i] - 1.0).abs() < 1e-3);
        assert!(f.label.iter().all(|&l| l == 2));
        assert!(f.cos_incidence[i] > 0.99);
    }

    #[test]
    fn cylinder_and_box_closed_form() {
        let intr = Intrinsics {
            width: 101,
            height: 101,
            fx: 100.0,
            fy: 100.0,
            cx: 50.0,
            cy: 50.0,
        };
        let pose = camera_at_origin_looking_x();
        // Upright cylinder of radius 0.1 at x = 1: centre pixel depth 0.9.
        let cyl = Solid {
            shape: Shape::CappedCylinder {
                radius_m: 0.1,
                half_height_m: 0.2,
            },
            pose: Pose {
                rotation: Rot3::IDENTITY,
                translation_m: [1.0, 0.0, 1.0],
            },
            label: 11,
        };
        let f = render(&[cyl], &[], &pose, &intr);
        assert!((f.depth_m[50 * 101 + 50] - 0.9).abs() < 1e-9);
        // Vertical extent: caps at z = 1 ± 0.2, seen at depth 0.9..1.1 → rows 50 ± 100·0.2/0.9 (near edge).
        let rows = (0..101).filter(|&v| f.label[v * 101 + 50] == 11).count();
        assert!(
            (rows as f64 - (2.0 * 100.0 * 0.2 / 0.9 + 1.0)).abs() <= 1.5,
            "{rows}"
        );
        // Cylinder lying along the view axis: the cap faces the camera, depth 1 − 0.2.
        let lying = Solid {
            pose: Pose {
                rotation: Rot3::about_y(std::f64::consts::FRAC_PI_2),
                translation_m: [1.0, 0.0, 1.0],
            },
            ..cyl
        };
        let f = render(&[lying], &[], &pose, &intr);
        assert!((f.depth_m[50 * 101 + 50] - 0.8).abs() < 1e-9);
        // Box yawed 45° with half extent 0.1: the nearest edge is at 1 − 0.1·√2.
        let b = Solid {
            shape: Shape::Cuboid {
                half_extents_m: [0.1, 0.1, 0.1],
            },
            pose: Pose {
                rotation: Rot3::about_z(std::f64::consts::FRAC_PI_4),
                translation_m: [1.0, 0.0, 1.0],
            },
            label: 12,
        };
        let f = render(&[b], &[], &pose, &intr);
        assert!((f.depth_m[50 * 101 + 50] - (1.0 - 0.1 * 2f64.sqrt())).abs() < 1e-9);
        // Ellipsoid with semi-axis 0.3 along the view direction: depth 0.7.
        let e = Solid {
            shape: Shape::Ellipsoid {
                semi_axes_m: [0.3, 0.1, 0.1],
            },
            pose: Pose {
                rotation: Rot3::IDENTITY,
                translation_m: [1.0, 0.0, 1.0],
            },
            label: 13,
        };
        let f = render(&[e], &[], &pose, &intr);
        assert!((f.depth_m[50 * 101 + 50] - 0.7).abs() < 1e-9);
    }
}
