//! Rendering a back-projected capture from a new camera: z-buffered splats scaled with depth,
//! the table continued under what the capture could not see of it, the fingers, and the measure
//! of how much of a view looks through space the capture never saw.
//!
//! **Splats.** Each point is the capture's pixel cell on its surface — the parallelogram of its
//! spacing to its neighbours in its tangent plane, 30 % larger ([`crate::real::capture::Points`]):
//! it covers the pixels whose ray meets that plane inside the cell — its image, up to `f · r / z`
//! pixels across (z its depth in the new camera: a near point covers many pixels, a far one one)
//! — at the depth where the ray meets the plane (within [`MAX_PLANE_OFFSET`] cell radii of the
//! point's own depth); the nearest wins. At least the pixel the point projects to is
//! covered. Splats larger than [`MAX_SPLAT_PX`] pixels in radius are cut to it (a point closer
//! than the sensor's minimum range anyway).
//!
//! **Table fill.** A pixel no splat covers whose ray meets the table plane at a point the capture's
//! camera saw as table, or could not see because an object stood in front of it (or on it), gets
//! the plane's depth: the table goes on under and behind objects, and under the one the hand
//! lifted. Elsewhere (beyond what the capture saw) it stays empty.
//!
//! **Unseen space** ([`unseen_share`]). A ray of the new camera looks through space the capture
//! never saw when a point of it in front of its first surface (from [`UNSEEN_NEAR_M`] to
//! [`UNSEEN_MARGIN_M`] before the surface, or to [`UNSEEN_FAR_M`] if it meets none) lies behind
//! the capture's surface along the capture's ray through it by more than
//! [`capture_tolerance_m`]: something the capture could not see may stand there. Points the
//! capture's image does not cover, or where it had no depth, are unknown, not unseen; points
//! behind the object the hand holds are seen (it has been lifted away). The share is over a grid
//! of rays every [`UNSEEN_STEP_PX`] pixels.

use exograsp_core::Intrinsics;

use crate::geometry::{Pose, Vec3};
use crate::real::capture::Capture;
use crate::render::IdealFrame;
use crate::scene::{LABEL_NONE, LABEL_OBJECT0, LABEL_TABLE};

/// Largest splat radius, px.
pub const MAX_SPLAT_PX: f64 = 48.0;
/// A splat's depth at a pixel stays within this many footprint radii of the point's depth.
pub const MAX_PLANE_OFFSET: f64 = 3.0;
/// Rays are checked for unseen space from this depth on, m (the fingers are nearer).
pub const UNSEEN_NEAR_M: f64 = 0.1;
/// … up to this far before their first surface, m (the surface itself was seen, from elsewhere).
pub const UNSEEN_MARGIN_M: f64 = 0.025;
/// … or up to this depth when they meet no surface, m.
pub const UNSEEN_FAR_M: f64 = 1.5;
/// Grid of the rays checked, px.
pub const UNSEEN_STEP_PX: usize = 8;

/// How far behind the capture's surface a point must be to count as hidden from it, m: 1 cm plus
/// 2 % of the depth (several times a Kinect's or a RealSense's noise at that depth).
pub fn capture_tolerance_m(z_m: f64) -> f64 {
    0.01 + 0.02 * z_m
}

/// The object the hand carries: its index and its world motion.
#[derive(Debug, Clone, Copy)]
pub struct Carried {
    /// Object index k.
    pub object: usize,
    /// World motion applied to its points.
    pub motion: Pose,
}

/// Renders `cap` from `world_from_camera` (splats, then the table fill).
pub fn render(
    cap: &Capture,
    world_from_camera: &Pose,
    intr: &Intrinsics,
    carried: Option<Carried>,
) -> IdealFrame {
    render_points(cap, &cap.points, world_from_camera, intr, carried)
}

/// [`render`] from the capture's coarse points (a quarter as many: for views of a quarter of the
/// resolution).
pub fn render_coarse(
    cap: &Capture,
    world_from_camera: &Pose,
    intr: &Intrinsics,
    carried: Option<Carried>,
) -> IdealFrame {
    render_points(cap, &cap.coarse, world_from_camera, intr, carried)
}

fn render_points(
    cap: &Capture,
    pts: &crate::real::capture::Points,
    world_from_camera: &Pose,
    intr: &Intrinsics,
    carried: Option<Carried>,
) -> IdealFrame {
    let (w, h) = (intr.width as usize, intr.height as usize);
    let mut f = IdealFrame {
        width: intr.width,
        height: intr.height,
        depth_m: vec![f64::INFINITY; w * h],
        label: vec![LABEL_NONE; w * h],
        cos_incidence: vec![0.0; w * h],
    };
    let camera_from_world = world_from_camera.inverse();
    let carried_label = carried.map(|c| cap.objects[c.object].label);
    let camera_from_carried = carried.map(|c| camera_from_world.compose(&c.motion));
    let frustum = Frustum::of(intr);
    for tile in &pts.tiles {
        let m = match (carried_label, &camera_from_carried) {
            (Some(l), Some(m)) if pts.label.get(tile.range.start) == Some(&l) => m,
            _ => &camera_from_world,
        };
        if !frustum.may_see(m.transform_point(tile.centre_m), tile.radius_m) {
            continue;
        }
        let rot = |v: [f32; 3]| {
            m.rotation
                .apply([f64::from(v[0]), f64::from(v[1]), f64::from(v[2])])
        };
        for i in tile.range.clone() {
            let p = m.transform_point(pts.at(i));
            if p[2] <= 1e-3 {
                continue;
            }
            let r = f64::from(pts.radius_m[i]);
            if intr.fx.max(intr.fy) * r < 0.5 * p[2] {
                // Smaller than a pixel: the pixel it falls in, at its own depth.
                point(&mut f, intr, p, || rot(pts.n[i]), pts.label[i]);
                continue;
            }
            let cell = Cell {
                p,
                n: rot(pts.n[i]),
                a: rot(pts.a_dual[i]),
                b: rot(pts.b_dual[i]),
                eu: rot(pts.edge_u[i]),
                ev: rot(pts.edge_v[i]),
                r_m: f64::from(pts.radius_m[i]),
            };
            splat(&mut f, intr, &cell, pts.label[i]);
        }
    }
    fill_cracks(&mut f);
    fill_table(cap, &mut f, world_from_camera, intr, carried);
    for d in &mut f.depth_m {
        if !d.is_finite() {
            *d = 0.0;
        }
    }
    f
}

/// The side planes of the view frustum (unit normals through the camera centre, inside
/// positive).
struct Frustum([Vec3; 4]);

impl Frustum {
    fn of(intr: &Intrinsics) -> Self {
        let unit = |v: Vec3| {
            let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            [v[0] / n, v[1] / n, v[2] / n]
        };
        let (w, h) = (f64::from(intr.width), f64::from(intr.height));
        Frustum([
            unit([intr.fx, 0.0, intr.cx + 0.5]),
            unit([-intr.fx, 0.0, w - 0.5 - intr.cx]),
            unit([0.0, intr.fy, intr.cy + 0.5]),
            unit([0.0, -intr.fy, h - 0.5 - intr.cy]),
        ])
    }

    /// Whether a sphere (camera frame) may have pixels in view.
    fn may_see(&self, c: Vec3, r: f64) -> bool {
        c[2] > -r
            && self
                .0
                .iter()
                .all(|n| n[0] * c[0] + n[1] * c[1] + n[2] * c[2] >= -r)
    }
}

/// One splat in the camera frame: its point, normal, dual edge vectors, half edges and bounding
/// radius (see [`crate::real::capture::Points`]).
struct Cell {
    p: Vec3,
    n: Vec3,
    a: Vec3,
    b: Vec3,
    eu: Vec3,
    ev: Vec3,
    r_m: f64,
}

/// The pixel box [u0, u1] × [v0, v1] (as floats, unclipped) of a splat: its corners' images when
/// they are all in front of the camera, else its bounding circle's.
fn splat_box(intr: &Intrinsics, c: &Cell, u: f64, v: f64) -> [f64; 4] {
    let inv_z = 1.0 / c.p[2];
    let ru = (intr.fx * c.r_m * inv_z).min(MAX_SPLAT_PX);
    let rv = (intr.fy * c.r_m * inv_z).min(MAX_SPLAT_PX);
    let circle = [u - ru, u + ru, v - rv, v + rv];
    if ru < 2.0 && rv < 2.0 {
        // Small: the affine image of the cell (its depth varies by a few per cent across it),
        // with a tenth of a pixel for the perspective.
        let (xp, yp) = (c.p[0] * inv_z, c.p[1] * inv_z);
        let ju = |e: Vec3| (e[0] - xp * e[2]).abs();
        let jv = |e: Vec3| (e[1] - yp * e[2]).abs();
        let hu = intr.fx * inv_z * (ju(c.eu) + ju(c.ev)) * 1.05 + 0.1;
        let hv = intr.fy * inv_z * (jv(c.eu) + jv(c.ev)) * 1.05 + 0.1;
        let (hu, hv) = (hu.min(ru), hv.min(rv));
        return [u - hu, u + hu, v - hv, v + hv];
    }
    let mut b = [
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    ];
    for (su, sv) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
        let q = [
            c.p[0] + su * c.eu[0] + sv * c.ev[0],
            c.p[1] + su * c.eu[1] + sv * c.ev[1],
            c.p[2] + su * c.eu[2] + sv * c.ev[2],
        ];
        if q[2] <= 1e-3 {
            return circle;
        }
        let (qu, qv) = (
            intr.fx * q[0] / q[2] + intr.cx,
            intr.fy * q[1] / q[2] + intr.cy,
        );
        b = [b[0].min(qu), b[1].max(qu), b[2].min(qv), b[3].max(qv)];
    }
    [
        b[0].max(circle[0]),
        b[1].min(circle[1]),
        b[2].max(circle[2]),
        b[3].min(circle[3]),
    ]
}

/// `x.floor()` for |x| < 2⁵³ without the libm call it compiles to on baseline x86-64.
#[inline]
fn fast_floor(x: f64) -> f64 {
    let t = x as i64 as f64;
    if t > x {
        t - 1.0
    } else {
        t
    }
}

/// `x.ceil()`, likewise.
#[inline]
fn fast_ceil(x: f64) -> f64 {
    -fast_floor(-x)
}

/// `(x + 0.5).floor()`: the nearest pixel.
#[inline]
fn fast_round(x: f64) -> f64 {
    fast_floor(x + 0.5)
}

/// A splat smaller than a pixel: its point `p` (camera frame, normal `n()`) in the pixel it falls
/// in.
#[inline]
fn point(f: &mut IdealFrame, intr: &Intrinsics, p: Vec3, n: impl Fn() -> Vec3, label: u16) {
    let u = fast_round(intr.fx * p[0] / p[2] + intr.cx);
    let v = fast_round(intr.fy * p[1] / p[2] + intr.cy);
    if u < 0.0 || v < 0.0 || u >= f64::from(f.width) || v >= f64::from(f.height) {
        return;
    }
    let i = v as usize * f.width as usize + u as usize;
    if p[2] < f.depth_m[i] {
        let n = n();
        let (x, y) = ((u - intr.cx) / intr.fx, (v - intr.cy) / intr.fy);
        f.depth_m[i] = p[2];
        f.label[i] = label;
        f.cos_incidence[i] =
            ((n[0] * x + n[1] * y + n[2]).abs() / (x * x + y * y + 1.0).sqrt()) as f32;
    }
}

/// Draws one splat: the capture's pixel cell about the point in its tangent plane. A pixel is
/// covered when its ray meets the plane inside the cell; the pixel the point projects to always
/// is.
#[inline]
fn splat(f: &mut IdealFrame, intr: &Intrinsics, c: &Cell, label: u16) {
    let (w, h) = (f.width as usize, f.height as usize);
    let (p, n) = (c.p, c.n);
    let inv_z = 1.0 / p[2];
    let u = intr.fx * p[0] * inv_z + intr.cx;
    let v = intr.fy * p[1] * inv_z + intr.cy;
    let bx = splat_box(intr, c, u, v);
    if bx[1] < -0.5 || bx[3] < -0.5 || bx[0] > w as f64 - 0.5 || bx[2] > h as f64 - 0.5 {
        return;
    }
    let (uc, vc) = (fast_round(u), fast_round(v));
    let u0 = fast_ceil(bx[0]).max(0.0).min(uc.max(0.0));
    let u1 = fast_floor(bx[1])
        .min(w as f64 - 1.0)
        .max(uc.min(w as f64 - 1.0));
    let v0 = fast_ceil(bx[2]).max(0.0).min(vc.max(0.0));
    let v1 = fast_floor(bx[3])
        .min(h as f64 - 1.0)
        .max(vc.min(h as f64 - 1.0));
    if u0 > u1 || v0 > v1 {
        return;
    }
    let num = n[0] * p[0] + n[1] * p[1] + n[2] * p[2];
    let (z_lo, z_hi) = (
        p[2] - MAX_PLANE_OFFSET * c.r_m,
        p[2] + MAX_PLANE_OFFSET * c.r_m,
    );
    // a_dual·(t·d − p) = t·(a_dual·d) − a_dual·p.
    let (ap, bp) = (
        c.a[0] * p[0] + c.a[1] * p[1] + c.a[2] * p[2],
        c.b[0] * p[0] + c.b[1] * p[1] + c.b[2] * p[2],
    );
    let (ui_c, vi_c) = (uc as i64, vc as i64);
    for vi in v0 as usize..v1 as usize + 1 {
        let y = (vi as f64 - intr.cy) / intr.fy;
        let row = vi * w;
        let (ny, ay, by) = (n[1] * y + n[2], c.a[1] * y + c.a[2], c.b[1] * y + c.b[2]);
        let yy1 = y * y + 1.0;
        for ui in u0 as usize..u1 as usize + 1 {
            let x = (ui as f64 - intr.cx) / intr.fx;
            let den = n[0] * x + ny;
            let dd2 = x * x + yy1;
            let centre = ui as i64 == ui_c && vi as i64 == vi_c;
            let z = if den * den > 4e-4 * dd2 {
                let t = num / den;
                let a = t * (c.a[0] * x + ay) - ap;
                let b = t * (c.b[0] * x + by) - bp;
                if !centre && (a.abs() > 1.0 || b.abs() > 1.0) {
                    continue;
                }
                t.clamp(z_lo, z_hi)
            } else if centre {
                p[2]
            } else {
                continue;
            };
            let i = row + ui;
            if z < f.depth_m[i] {
                f.depth_m[i] = z;
                f.label[i] = label;
                f.cos_incidence[i] = (den.abs() / dd2.sqrt()) as f32;
            }
        }
    }
}

/// Closes one-pixel cracks between splats: a pixel (empty, or farther by more than
/// [`CRACK_STEP_M`]) between two neighbours of one surface — left and right, or above and below:
/// the same label, depths within [`CRACK_STEP_M`] of each other — takes their mean depth, label
/// and incidence. (Neighbouring splats whose planes the capture's noise tilts apart leave such
/// cracks; the far surface seen through them would be a depth edge no real sensor sees.)
fn fill_cracks(f: &mut IdealFrame) {
    let (w, h) = (f.width as usize, f.height as usize);
    let mut fixes: Vec<(usize, f64, u16, f32)> = Vec::new();
    for v in 1..h.saturating_sub(1) {
        for u in 1..w - 1 {
            let i = v * w + u;
            let z = f.depth_m[i];
            for (a, b) in [(i - 1, i + 1), (i - w, i + w)] {
                let (za, zb) = (f.depth_m[a], f.depth_m[b]);
                if !(za.is_finite() && zb.is_finite()) || f.label[a] != f.label[b] {
                    continue;
                }
                let mean = 0.5 * (za + zb);
                if (za - zb).abs() <= CRACK_STEP_M && z > mean + CRACK_STEP_M {
                    let cos = 0.5 * (f.cos_incidence[a] + f.cos_incidence[b]);
                    fixes.push((i, mean, f.label[a], cos));
                    break;
                }
            }
        }
    }
    for (i, z, l, c) in fixes {
        f.depth_m[i] = z;
        f.label[i] = l;
        f.cos_incidence[i] = c;
    }
}

/// A crack is a pixel this much farther than the surface around it, m.
pub const CRACK_STEP_M: f64 = 0.01;

/// The capture's pixel index, depth (m) and label at world point `q`, when `q` is in front of
/// its camera and inside its image.
fn in_capture(cap: &Capture, capture_from_world: &Pose, q: Vec3) -> Option<(usize, f64, f64, u16)> {
    let c = capture_from_world.transform_point(q);
    if c[2] <= 0.05 {
        return None;
    }
    let intr = &cap.intrinsics;
    let u = fast_round(intr.fx * c[0] / c[2] + intr.cx);
    let v = fast_round(intr.fy * c[1] / c[2] + intr.cy);
    if u < 0.0 || v < 0.0 || u >= f64::from(intr.width) || v >= f64::from(intr.height) {
        return None;
    }
    let i = v as usize * intr.width as usize + u as usize;
    Some((i, c[2], f64::from(cap.depth_m[i]), cap.labels[i]))
}

/// Fills the pixels no splat covered where the table plane is known to continue (see the module
/// documentation).
fn fill_table(
    cap: &Capture,
    f: &mut IdealFrame,
    world_from_camera: &Pose,
    intr: &Intrinsics,
    carried: Option<Carried>,
) {
    let capture_from_world = cap.world_from_capture.inverse();
    let eye = world_from_camera.translation_m;
    let r = &world_from_camera.rotation;
    let carried_label = carried.map(|c| cap.objects[c.object].label);
    let w = intr.width as usize;
    for i in 0..f.depth_m.len() {
        if f.depth_m[i].is_finite() {
            continue;
        }
        let d = [
            ((i % w) as f64 - intr.cx) / intr.fx,
            ((i / w) as f64 - intr.cy) / intr.fy,
            1.0,
        ];
        let dw = r.apply(d);
        if dw[2] >= -1e-9 {
            continue;
        }
        let t = -eye[2] / dw[2];
        if t <= 0.0 {
            continue;
        }
        let q = [eye[0] + t * dw[0], eye[1] + t * dw[1], 0.0];
        let Some((_, zq, zc, lc)) = in_capture(cap, &capture_from_world, q) else {
            continue;
        };
        let known = lc == LABEL_TABLE || lc >= LABEL_OBJECT0 || Some(lc) == carried_label;
        if known && zc > 0.0 && zc <= zq + capture_tolerance_m(zq) {
            f.depth_m[i] = t;
            f.label[i] = LABEL_TABLE;
            let dd = (d[0] * d[0] + d[1] * d[1] + 1.0).sqrt();
            f.cos_incidence[i] = (-dw[2] / dd) as f32;
        }
    }
}

/// What a view shows of space the capture never saw.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct Unseen {
    /// Share of the checked rays that pass through unseen space.
    pub share: f64,
    /// Share of the checked rays whose first surface is `object` that pass through unseen space
    /// (0 when none meets it).
    pub object_share: f64,
    /// Rays that meet `object`.
    pub object_rays: usize,
}

/// The unseen space of a rendered view `ideal` of `cap` from `world_from_camera` (see the module
/// documentation); `object` is the approached one, `carried` the one in the hand.
pub fn unseen_share(
    cap: &Capture,
    ideal: &IdealFrame,
    world_from_camera: &Pose,
    intr: &Intrinsics,
    object: Option<usize>,
    carried: Option<Carried>,
) -> Unseen {
    let capture_from_world = cap.world_from_capture.inverse();
    let eye = world_from_camera.translation_m;
    let r = &world_from_camera.rotation;
    let carried_label = carried.map(|c| cap.objects[c.object].label);
    let object_label = object.map(|k| cap.objects[k].label);
    let (w, h) = (intr.width as usize, intr.height as usize);
    let step = UNSEEN_STEP_PX.min(w.min(h) / 4).max(1);
    let (mut rays, mut unseen, mut on_obj, mut unseen_obj) = (0usize, 0usize, 0usize, 0usize);
    for v in (step / 2..h).step_by(step) {
        for u in (step / 2..w).step_by(step) {
            let i = v * w + u;
            let d = [
                (u as f64 - intr.cx) / intr.fx,
                (v as f64 - intr.cy) / intr.fy,
                1.0,
            ];
            let dw = r.apply(d);
            let z_end = if ideal.depth_m[i] > 0.0 {
                ideal.depth_m[i] - UNSEEN_MARGIN_M
            } else {
                UNSEEN_FAR_M
            };
            let hidden = ray_hidden(cap, &capture_from_world, eye, dw, z_end, carried_label);
            rays += 1;
            unseen += usize::from(hidden);
            if object_label.is_some_and(|l| ideal.label[i] == l) {
                on_obj += 1;
                unseen_obj += usize::from(hidden);
            }
        }
    }
    let share = |a: usize, b: usize| if b == 0 { 0.0 } else { a as f64 / b as f64 };
    Unseen {
        share: share(unseen, rays),
        object_share: share(unseen_obj, on_obj),
        object_rays: on_obj,
    }
}

/// Whether the ray `eye + z · dw` passes, for z in [`UNSEEN_NEAR_M`, `z_end`], behind the
/// capture's surface (steps of 1 cm, 2 cm beyond 0.5 m).
fn ray_hidden(
    cap: &Capture,
    capture_from_world: &Pose,
    eye: Vec3,
    dw: Vec3,
    z_end: f64,
    carried_label: Option<u16>,
) -> bool {
    let mut z = UNSEEN_NEAR_M;
    while z <= z_end {
        let q = [eye[0] + z * dw[0], eye[1] + z * dw[1], eye[2] + z * dw[2]];
        if q[2] < 0.0 {
            // Below the table: the table itself hides it from both cameras.
            break;
        }
        if let Some((_, zq, zc, lc)) = in_capture(cap, capture_from_world, q) {
            if zc > 0.0 && Some(lc) != carried_label && zq > zc + capture_tolerance_m(zc) {
                return true;
            }
        }
        z += if z < 0.5 { 0.01 } else { 0.02 };
    }
    false
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::real::capture::tests::synthetic_capture;
    use crate::sensor::SensorModel;
    use exograsp_core::rng::Rng;

    #[test]
    fn a_capture_rendered_from_its_own_pose_reproduces_its_depth() {
        let input = synthetic_capture();
        let cap = Capture::build(&input, 1).unwrap();
        let intr = input.intrinsics;
        let f = render(&cap, &cap.world_from_capture, &intr, None);
        let mut n = 0;
        for (i, &raw) in input.depth.data.iter().enumerate() {
            if raw == 0 {
                continue;
            }
            let z = f64::from(raw) * 1e-3;
            // The nearest splat at the pixel is its own point (its tangent plane passes through
            // it); neighbours' planes differ by their curvature only.
            assert!(
                (f.depth_m[i] - z).abs() < 1e-3,
                "pixel {i}: {} vs {z}",
                f.depth_m[i]
            );
            assert_eq!(f.label[i], cap.labels[i], "pixel {i}");
            n += 1;
        }
        assert!(n > 10_000);
        // With the D415 model's noise the depths agree within the model's noise.
        let sensor = SensorModel::d415();
        let (depth, _) = sensor.apply(&f, &intr, &mut Rng::new(3)).unwrap();
        let (mut sum2, mut count) = (0.0, 0.0);
        for (i, &raw) in input.depth.data.iter().enumerate() {
            let d = depth.data[i];
            if raw == 0 || d == 0 {
                continue;
            }
            let z = f64::from(raw) * 1e-3;
            let err_mm = f64::from(d) - f64::from(raw);
            let sigma = sensor.depth_rms_mm(z, intr.fx);
            assert!(
                err_mm.abs() <= 6.0 * sigma + 1.0,
                "pixel {i}: {err_mm} mm, σ {sigma}"
            );
            sum2 += err_mm * err_mm / (sigma * sigma + 1.0 / 12.0);
            count += 1.0;
        }
        let rms = (sum2 / count).sqrt();
        assert!(
            rms < 1.3 && count > 9000.0,
            "normalised rms {rms} over {count}"
        );
    }

    /// The committed real captures, back-projected and rendered from their own camera with
    /// their own intrinsics: the depth of every pixel that had depth comes back within the
    /// D415 model's noise at that depth (the splat of the pixel's own point lies in its tangent
    /// plane; a neighbour's differs by the surface's curvature and the capture's own noise),
    /// and the label with it (measured: 99.994–100 % within 3 σ, rms 0.00–0.06 σ).
    #[test]
    fn real_captures_rendered_from_their_own_pose_reproduce_their_depth() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures");
        let sensor = SensorModel::d415();
        for file in [
            "uois_lab_tabletop/image_0000_depth.png",
            "uois_lab_tabletop/image_0006_depth.png",
            "cleargrasp_real_d435/000000130-opaque-depth-img-mm.png",
        ] {
            let input = crate::real::load_captures(&root.join(file), &Default::default())
                .unwrap()
                .remove(0);
            let cap = Capture::build(&input, 1).unwrap();
            let intr = input.intrinsics;
            let f = render(&cap, &cap.world_from_capture, &intr, None);
            let (mut n, mut within, mut labelled, mut sum2) = (0usize, 0usize, 0usize, 0.0);
            for (i, &raw) in input.depth.data.iter().enumerate() {
                if raw == 0 || cap.labels[i] == LABEL_NONE {
                    continue;
                }
                let z = f64::from(raw) * input.depth.depth_unit_m;
                let sigma_m = sensor.depth_rms_mm(z, intr.fx) * 1e-3;
                let err_m = f.depth_m[i] - z;
                n += 1;
                within += usize::from(err_m.abs() <= 3.0 * sigma_m);
                labelled += usize::from(f.label[i] == cap.labels[i]);
                sum2 += (err_m / sigma_m).powi(2).min(100.0);
            }
            let (within, labelled) = (within as f64 / n as f64, labelled as f64 / n as f64);
            let rms = (sum2 / n as f64).sqrt();
            assert!(n > 100_000, "{file}: {n} pixels");
            assert!(
                within > 0.999 && labelled > 0.999 && rms < 0.2,
                "{file}: {within} within 3 σ, {labelled} labelled alike, rms {rms} σ over {n}"
            );
        }
    }

    #[test]
    fn nearer_splats_hide_farther_ones() {
        let input = synthetic_capture();
        let cap = Capture::build(&input, 1).unwrap();
        // From above the box: its top (label 10) covers the table under it.
        let pose = Pose::look_at([0.6, 0.0, 0.5], [0.6001, 0.0, 0.0], 0.0).unwrap();
        let intr = input.intrinsics;
        let f = render(&cap, &pose, &intr, None);
        let centre = 60 * 160 + 80;
        assert_eq!(f.label[centre], LABEL_OBJECT0);
        assert!(
            (f.depth_m[centre] - 0.4).abs() < 0.005,
            "{}",
            f.depth_m[centre]
        );
        // Beside the box, the table at 0.5 m.
        let side = 60 * 160 + 5;
        assert_eq!(f.label[side], LABEL_TABLE);
        assert!((f.depth_m[side] - 0.5).abs() < 0.01, "{}", f.depth_m[side]);
    }

    #[test]
    fn the_own_view_shows_no_unseen_space_and_the_far_side_does() {
        let input = synthetic_capture();
        let cap = Capture::build(&input, 1).unwrap();
        let intr = input.intrinsics;
        let own = render(&cap, &cap.world_from_capture, &intr, None);
        let u = unseen_share(&cap, &own, &cap.world_from_capture, &intr, Some(0), None);
        assert_eq!(u.share, 0.0, "{u:?}");
        // From behind the box, looking back at it: the space behind it was hidden.
        let behind = Pose::look_at([1.0, 0.0, 0.25], [0.6, 0.0, 0.05], 0.0).unwrap();
        let f = render(&cap, &behind, &intr, None);
        let u = unseen_share(&cap, &f, &behind, &intr, Some(0), None);
        assert!(u.share > 0.1, "{u:?}");
    }
}
