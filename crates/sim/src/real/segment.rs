//! Which pixel of a real capture is table, object or background: the label conventions a
//! capture may come with, the support plane, and — where the labels name no table or not every
//! object — a geometric segmentation of what stands on the plane.
//!
//! Every convention is turned into the simulator's (`0` none, `1` table, `2` background,
//! `10 + k` object k), the labels the rendered frames carry:
//!
//! | convention | input labels | objects |
//! |---|---|---|
//! | `mosd` (mOSD / OSD) | 0 none, 1–9 table, `10·id + part` (id ≥ 2) | one per id (its parts together) |
//! | `sim` (the simulator's sets) | 0 none, 1 table, 2 background, 10 + k | k, named from `NAME_gt.json` |
//! | `instance` (a per-pixel instance PNG) | 0 not an instance, v > 0 instance v | one per value; the table and any object the image leaves out found geometrically |
//! | `mask` (a binary mask, e.g. ClearGrasp's) | 0 outside, ≠ 0 inside | one per connected piece of the mask, the rest geometrically |
//! | `none` (unlabelled frames) | — | found geometrically |
//!
//! The geometric part (`instance`, `mask`, `none`): the support plane by RANSAC over the pixels
//! no label claims (planes with the most points within [`plane_tolerance_m`], least-squares
//! refit on their inliers; of the large ones parallel to the largest, the nearest the camera:
//! [`support_plane`]); then the connected pieces of what rises more than [`MIN_HEIGHT_M`] above
//! it (4-neighbours closer than [`link_distance_m`] in space), each an object if it stands over the
//! table (its centroid, dropped onto the plane, inside the convex hull of the table's pixels),
//! is no taller than [`MAX_OBJECT_HEIGHT_M`], no wider than [`MAX_OBJECT_WIDTH_M`], not a sliver
//! (thinner than [`MIN_THICKNESS_M`] and more than 3 times as tall) and has at least
//! [`MIN_OBJECT_PX`] pixels; everything else is background. This is a segmentation by geometry,
//! not a human label: said so in the set's manifest.

use exograsp_core::pca::sym_eigen;
use exograsp_core::rng::Rng;
use exograsp_core::{DepthImage, Intrinsics};

use crate::error::{invalid, SimError};
use crate::geometry::{cross, dot, norm, scale, sub, Vec3};
use crate::scene::{LABEL_BACKGROUND, LABEL_NONE, LABEL_OBJECT0, LABEL_TABLE};

/// Points higher than this above the support plane may be objects, m (above the table's own
/// noise and texture).
pub const MIN_HEIGHT_M: f64 = 0.012;
/// Pieces taller than this are background (a wall, a chair, a person), m.
pub const MAX_OBJECT_HEIGHT_M: f64 = 0.45;
/// Pieces wider than this are background, m.
pub const MAX_OBJECT_WIDTH_M: f64 = 0.6;
/// Pieces with fewer pixels are background (noise, a crumb), px of the capture.
pub const MIN_OBJECT_PX: usize = 150;
/// Pieces thinner than this and more than 3 times as tall are background (slivers), m.
pub const MIN_THICKNESS_M: f64 = 0.015;

/// A label convention of a real capture (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Convention {
    /// mOSD / OSD label images.
    Mosd,
    /// The simulator's label images.
    Sim,
    /// A per-pixel instance image.
    Instance,
    /// A binary mask of (some of) the objects.
    Mask,
    /// A binary mask of every object: what a frame has that its empty scene had not
    /// ([`crate::real::load::background_mask`]). Each connected piece is an object; no other
    /// object is looked for, the other pixels are table or background.
    Foreground,
    /// No labels.
    None,
}

impl Convention {
    /// The command-line name.
    pub fn name(self) -> &'static str {
        match self {
            Convention::Mosd => "mosd",
            Convention::Sim => "sim",
            Convention::Instance => "instance",
            Convention::Mask => "mask",
            Convention::Foreground => "foreground",
            Convention::None => "none",
        }
    }

    /// Whether the labels name the table and every object (no geometric segmentation).
    pub fn complete(self) -> bool {
        matches!(self, Convention::Mosd | Convention::Sim)
    }
}

impl std::str::FromStr for Convention {
    type Err = SimError;
    fn from_str(s: &str) -> Result<Self, SimError> {
        [
            Convention::Mosd,
            Convention::Sim,
            Convention::Instance,
            Convention::Mask,
            Convention::Foreground,
            Convention::None,
        ]
        .into_iter()
        .find(|c| c.name() == s.trim().to_ascii_lowercase())
        .ok_or_else(|| {
            invalid(
                "labels",
                "one of mosd, sim, instance, mask, foreground, none",
                s,
            )
        })
    }
}

/// A capture's pixels in the simulator's convention, with the objects' names.
#[derive(Debug, Clone, PartialEq)]
pub struct Segmented {
    /// Per pixel: 0 none (also wherever depth is 0), 1 table, 2 background, 10 + k object k.
    pub labels: Vec<u16>,
    /// Name of object k.
    pub names: Vec<String>,
    /// Where object k's label came from: `label` (the capture's labels) or `geometry`.
    pub sources: Vec<&'static str>,
    /// Object k's key in the capture's own labels (the mOSD id = label / 10, the simulator's k,
    /// the instance value); `None` for mask pieces and geometric ones.
    pub keys: Vec<Option<u16>>,
    /// The support plane in the capture's camera frame: unit normal towards the camera and
    /// offset, n·p + d = 0 (m).
    pub plane: ([f64; 3], f64),
}

/// The capture's camera-frame point of pixel `i` (m), `None` without depth.
pub(crate) fn pixel_point(depth: &DepthImage, intr: &Intrinsics, i: usize) -> Option<Vec3> {
    let raw = *depth.data.get(i)?;
    if raw == 0 {
        return None;
    }
    let w = depth.width as usize;
    let z = f64::from(raw) * depth.depth_unit_m;
    let (u, v) = ((i % w) as f64, (i / w) as f64);
    Some([(u - intr.cx) * z / intr.fx, (v - intr.cy) * z / intr.fy, z])
}

/// Half-width of the band about a plane that counts as on it at depth `z_m`, m: 6 mm plus 1 % of
/// the depth (structured-light and stereo noise grow with depth; a 1 m table is ±16 mm).
pub fn plane_tolerance_m(z_m: f64) -> f64 {
    0.006 + 0.01 * z_m
}

/// Largest distance between 4-neighbour pixels of one surface at depth `z_m` for a capture
/// of focal length `f_px`, m: 4 pixel spacings, at least 8 mm.
pub fn link_distance_m(z_m: f64, f_px: f64) -> f64 {
    (4.0 * z_m / f_px).max(0.008)
}

/// Converts the capture's label image (`raw`, one value per pixel; ignored for
/// [`Convention::None`]) into the simulator's convention, fits the support plane and segments
/// what the labels leave out. `names` are the objects' names for [`Convention::Sim`] (index k).
pub fn segment(
    depth: &DepthImage,
    intr: &Intrinsics,
    convention: Convention,
    raw: Option<&[u16]>,
    sim_names: &[String],
    prefix: &str,
    rng: &mut Rng,
) -> Result<Segmented, SimError> {
    let n = depth.data.len();
    if let Some(r) = raw {
        if r.len() != n {
            return Err(invalid(
                "labels",
                "a label image of the depth image's size",
                format!("{} labels for {} pixels", r.len(), n),
            ));
        }
    }
    let (mut labels, mut names, mut sources, mut keys) =
        convert(depth, intr, convention, raw, sim_names, prefix)?;
    let table: Vec<usize> = (0..n).filter(|&i| labels[i] == LABEL_TABLE).collect();
    let plane = if table.len() >= 3 {
        fit_plane(depth, intr, &table, rng)?
    } else {
        let free: Vec<usize> = (0..n)
            .filter(|&i| labels[i] != LABEL_NONE && labels[i] < LABEL_OBJECT0)
            .collect();
        support_plane(depth, intr, &free, rng)?
    };
    if convention == Convention::Foreground {
        mark_table(depth, intr, &plane, &mut labels);
    } else if !convention.complete() {
        classify_free(
            depth,
            intr,
            &plane,
            &mut labels,
            &mut names,
            &mut sources,
            prefix,
        );
        keys.resize(names.len(), None);
    }
    Ok(Segmented {
        labels,
        names,
        sources,
        keys,
        plane,
    })
}

type Converted = (Vec<u16>, Vec<String>, Vec<&'static str>, Vec<Option<u16>>);

/// The convention's labels in the simulator's: objects numbered from 0 in order of their input
/// value; pixels without depth are 0 whatever their label.
fn convert(
    depth: &DepthImage,
    intr: &Intrinsics,
    convention: Convention,
    raw: Option<&[u16]>,
    sim_names: &[String],
    prefix: &str,
) -> Result<Converted, SimError> {
    let n = depth.data.len();
    let none = vec![0u16; n];
    let raw = match (convention, raw) {
        (Convention::None, _) => &none[..],
        (_, Some(r)) => r,
        (c, None) => {
            return Err(invalid(
                "labels",
                "a label image for this convention",
                c.name(),
            ))
        }
    };
    // The object key of each pixel (None: not an object) and the other pixels' class.
    let key = |v: u16| -> Option<u16> {
        match convention {
            Convention::Mosd => (v >= 20).then_some(v / 10),
            Convention::Sim => (v >= LABEL_OBJECT0).then(|| v - LABEL_OBJECT0),
            Convention::Instance | Convention::Mask | Convention::Foreground => {
                (v != 0).then_some(v)
            }
            Convention::None => None,
        }
    };
    let other = |v: u16| -> u16 {
        match convention {
            Convention::Mosd if (1..=9).contains(&v) => LABEL_TABLE,
            Convention::Sim if v == LABEL_TABLE => LABEL_TABLE,
            Convention::Mosd | Convention::Sim => LABEL_BACKGROUND,
            // Unlabelled: decided by the plane and the geometric segmentation.
            _ => LABEL_BACKGROUND,
        }
    };
    let mut labels = vec![LABEL_NONE; n];
    if matches!(convention, Convention::Mask | Convention::Foreground) {
        return Ok(mask_pieces(depth, intr, raw, prefix));
    }
    let mut keys: Vec<u16> = raw.iter().filter_map(|&v| key(v)).collect();
    keys.sort_unstable();
    keys.dedup();
    if keys.len() > usize::from(u16::MAX - LABEL_OBJECT0) {
        return Err(invalid("labels", "fewer objects", keys.len()));
    }
    for i in 0..n {
        if depth.data[i] == 0 {
            continue;
        }
        labels[i] = match key(raw[i]) {
            Some(k) => LABEL_OBJECT0 + keys.binary_search(&k).unwrap_or(0) as u16,
            None => other(raw[i]),
        };
    }
    let names = keys
        .iter()
        .map(|&k| match convention {
            Convention::Sim => match sim_names.get(usize::from(k)) {
                Some(name) => format!("{prefix}-{name}"),
                None => format!("{prefix}-{k}"),
            },
            Convention::Mosd => format!("{prefix}-o{k}"),
            _ => format!("{prefix}-i{k}"),
        })
        .collect();
    let sources = vec!["label"; keys.len()];
    let keys = keys.into_iter().map(Some).collect();
    Ok((labels, names, sources, keys))
}

/// The connected pieces of a binary mask (4-neighbours within [`link_distance_m`], at least
/// [`MIN_OBJECT_PX`] pixels) as objects; other pixels with depth are left to the plane.
fn mask_pieces(depth: &DepthImage, intr: &Intrinsics, mask: &[u16], prefix: &str) -> Converted {
    let n = depth.data.len();
    let inside: Vec<bool> = (0..n).map(|i| mask[i] != 0 && depth.data[i] != 0).collect();
    let pieces = components(depth, intr, &inside);
    let mut labels: Vec<u16> = (0..n)
        .map(|i| {
            if depth.data[i] == 0 {
                LABEL_NONE
            } else {
                LABEL_BACKGROUND
            }
        })
        .collect();
    let mut names = Vec::new();
    for piece in pieces.iter().filter(|p| p.len() >= MIN_OBJECT_PX) {
        let l = LABEL_OBJECT0 + names.len() as u16;
        for &i in piece {
            labels[i] = l;
        }
        names.push(format!("{prefix}-m{}", names.len() + 1));
    }
    let sources = vec!["label"; names.len()];
    let keys = vec![None; names.len()];
    (labels, names, sources, keys)
}

/// Connected components of the pixels flagged in `member` (4-neighbours both with depth and
/// closer than [`link_distance_m`]), each as its pixel indices, in order of their first pixel.
pub(crate) fn components(
    depth: &DepthImage,
    intr: &Intrinsics,
    member: &[bool],
) -> Vec<Vec<usize>> {
    let w = depth.width as usize;
    let n = depth.data.len();
    let mut parent: Vec<usize> = (0..n).collect();
    fn find(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    let f = intr.fx.min(intr.fy);
    for i in 0..n {
        if !member[i] {
            continue;
        }
        let Some(p) = pixel_point(depth, intr, i) else {
            continue;
        };
        let link = link_distance_m(p[2], f);
        for j in [i + 1, i + w] {
            if j >= n || !member[j] || (j == i + 1 && j % w == 0) {
                continue;
            }
            if let Some(q) = pixel_point(depth, intr, j) {
                if norm(sub(p, q)) <= link {
                    let (a, b) = (find(&mut parent, i), find(&mut parent, j));
                    if a != b {
                        parent[a.max(b)] = a.min(b);
                    }
                }
            }
        }
    }
    let mut index = vec![usize::MAX; n];
    let mut out: Vec<Vec<usize>> = Vec::new();
    for i in (0..n).filter(|&i| member[i]) {
        let r = find(&mut parent, i);
        if index[r] == usize::MAX {
            index[r] = out.len();
            out.push(Vec::new());
        }
        out[index[r]].push(i);
    }
    out
}

/// RANSAC (seeded, 400 hypotheses over at most 20 000 of the pixels) for the plane with the most
/// pixels within [`plane_tolerance_m`], then a least-squares refit on them; the normal points to
/// the camera.
pub fn fit_plane(
    depth: &DepthImage,
    intr: &Intrinsics,
    pixels: &[usize],
    rng: &mut Rng,
) -> Result<([f64; 3], f64), SimError> {
    let pts: Vec<Vec3> = pixels
        .iter()
        .filter_map(|&i| pixel_point(depth, intr, i))
        .collect();
    if pts.len() < 50 {
        return Err(invalid(
            "table",
            "a support plane: at least 50 table (or unlabelled) pixels with depth",
            pts.len(),
        ));
    }
    let step = pts.len().div_ceil(20_000);
    let sample: Vec<Vec3> = pts.iter().step_by(step).copied().collect();
    let mut best: Option<(usize, [f64; 3], f64)> = None;
    for _ in 0..400 {
        let a = sample[rng.below(sample.len())];
        let b = sample[rng.below(sample.len())];
        let c = sample[rng.below(sample.len())];
        let nrm = cross(sub(b, a), sub(c, a));
        let len = norm(nrm);
        if len < 1e-9 {
            continue;
        }
        let nrm = scale(nrm, 1.0 / len);
        let d = -dot(nrm, a);
        let count = sample
            .iter()
            .filter(|p| (dot(nrm, **p) + d).abs() <= plane_tolerance_m(p[2]))
            .count();
        if best.as_ref().is_none_or(|b| count > b.0) {
            best = Some((count, nrm, d));
        }
    }
    let (_, nrm, d) = best.ok_or_else(|| invalid("table", "a plane through the pixels", "none"))?;
    let inliers: Vec<Vec3> = pts
        .iter()
        .filter(|p| (dot(nrm, **p) + d).abs() <= plane_tolerance_m(p[2]))
        .copied()
        .collect();
    Ok(refit(&inliers).unwrap_or((nrm, d)))
}

/// The support plane among the pixels no label claims: up to [`SUPPORT_CANDIDATES`] planes
/// fitted in turn ([`fit_plane`], each on the pixels the earlier ones leave), of those with at
/// least [`SUPPORT_MIN_SHARE`] of the pixels and a normal within [`SUPPORT_PARALLEL_DEG`] of the
/// first's (a table and the floor below it; not a wall) the one nearest the camera — the table,
/// not the floor it stands on.
fn support_plane(
    depth: &DepthImage,
    intr: &Intrinsics,
    pixels: &[usize],
    rng: &mut Rng,
) -> Result<([f64; 3], f64), SimError> {
    let first = fit_plane(depth, intr, pixels, rng)?;
    let mut best = first;
    let mut left: Vec<usize> = pixels.to_vec();
    let mut plane = first;
    for _ in 1..SUPPORT_CANDIDATES {
        left.retain(|&i| {
            pixel_point(depth, intr, i)
                .is_some_and(|p| (dot(plane.0, p) + plane.1).abs() > plane_tolerance_m(p[2]))
        });
        if left.len() < (SUPPORT_MIN_SHARE * pixels.len() as f64) as usize || left.len() < 50 {
            break;
        }
        let Ok(next) = fit_plane(depth, intr, &left, rng) else {
            break;
        };
        let on = left
            .iter()
            .filter(|&&i| {
                pixel_point(depth, intr, i)
                    .is_some_and(|p| (dot(next.0, p) + next.1).abs() <= plane_tolerance_m(p[2]))
            })
            .count();
        let parallel = dot(next.0, first.0) >= SUPPORT_PARALLEL_DEG.to_radians().cos();
        if parallel && on as f64 >= SUPPORT_MIN_SHARE * pixels.len() as f64 && next.1 < best.1 {
            best = next;
        }
        plane = next;
    }
    Ok(best)
}

/// Planes tried for the support.
pub const SUPPORT_CANDIDATES: usize = 3;
/// A support candidate holds at least this share of the unlabelled pixels.
pub const SUPPORT_MIN_SHARE: f64 = 0.1;
/// A support candidate's normal is within this of the largest plane's, degrees.
pub const SUPPORT_PARALLEL_DEG: f64 = 15.0;

/// Least-squares plane of `pts` (the smallest principal axis), normal towards the origin.
fn refit(pts: &[Vec3]) -> Option<([f64; 3], f64)> {
    if pts.len() < 3 {
        return None;
    }
    let n = pts.len() as f64;
    let mut mean = [0.0; 3];
    for p in pts {
        for k in 0..3 {
            mean[k] += p[k] / n;
        }
    }
    let mut cov = [[0.0; 3]; 3];
    for p in pts {
        let q = sub(*p, mean);
        for r in 0..3 {
            for c in 0..3 {
                cov[r][c] += q[r] * q[c] / n;
            }
        }
    }
    let (_, vectors) = sym_eigen(cov);
    let mut nrm = vectors[2];
    let mut d = -dot(nrm, mean);
    if d < 0.0 {
        nrm = scale(nrm, -1.0);
        d = -d;
    }
    Some((nrm, d))
}

/// Labels the pixels no label claims: on the plane → table ([`mark_table`]); pieces standing on
/// it → objects (appended after the labelled ones); the rest → background.
fn classify_free(
    depth: &DepthImage,
    intr: &Intrinsics,
    plane: &([f64; 3], f64),
    labels: &mut [u16],
    names: &mut Vec<String>,
    sources: &mut Vec<&'static str>,
    prefix: &str,
) {
    let above = mark_table(depth, intr, plane, labels);
    let n = labels.len();
    let (nrm, d) = *plane;
    let height = |p: Vec3| dot(nrm, p) + d;
    let (e1, e2) = plane_axes(nrm);
    let flat = |p: Vec3| [dot(p, e1), dot(p, e2)];
    let table_hull = crate::real::capture::convex_hull(
        (0..n)
            .filter(|&i| labels[i] == LABEL_TABLE)
            .step_by(7)
            .filter_map(|i| pixel_point(depth, intr, i))
            .map(flat)
            .collect(),
    );
    for piece in components(depth, intr, &above) {
        if piece.len() < MIN_OBJECT_PX {
            continue;
        }
        let pts: Vec<Vec3> = piece
            .iter()
            .filter_map(|&i| pixel_point(depth, intr, i))
            .collect();
        let top = pts
            .iter()
            .map(|&p| height(p))
            .fold(f64::NEG_INFINITY, f64::max);
        let (width, thickness) = horizontal_extents(&pts, nrm);
        // A standing sliver thinner than a finger (a wall's or a bin's edge cut off by missing
        // depth) is not an object.
        let sliver = thickness < MIN_THICKNESS_M && top > 3.0 * thickness;
        let m = pts.len() as f64;
        let centroid = pts.iter().fold([0.0; 3], |a, p| {
            [a[0] + p[0] / m, a[1] + p[1] / m, a[2] + p[2] / m]
        });
        let over_table = crate::real::capture::polygon_distance(&table_hull, flat(centroid)) == 0.0;
        let object =
            over_table && !sliver && top <= MAX_OBJECT_HEIGHT_M && width <= MAX_OBJECT_WIDTH_M;
        if !object || names.len() + usize::from(LABEL_OBJECT0) >= usize::from(u16::MAX) {
            continue;
        }
        let l = LABEL_OBJECT0 + names.len() as u16;
        for &i in &piece {
            labels[i] = l;
        }
        names.push(format!("{prefix}-g{}", names.len() + 1));
        sources.push("geometry");
    }
}

/// Labels the unclaimed (background) pixels on the plane as table; returns which of the others
/// stand more than [`MIN_HEIGHT_M`] above it.
fn mark_table(
    depth: &DepthImage,
    intr: &Intrinsics,
    plane: &([f64; 3], f64),
    labels: &mut [u16],
) -> Vec<bool> {
    let n = labels.len();
    let (nrm, d) = *plane;
    let height = |p: Vec3| dot(nrm, p) + d;
    let mut above = vec![false; n];
    for i in 0..n {
        if labels[i] != LABEL_BACKGROUND {
            continue;
        }
        let Some(p) = pixel_point(depth, intr, i) else {
            continue;
        };
        let h = height(p);
        if h.abs() <= plane_tolerance_m(p[2]) {
            labels[i] = LABEL_TABLE;
        } else if h > MIN_HEIGHT_M {
            above[i] = true;
        }
    }
    above
}

/// Two unit vectors spanning the plane of normal `nrm`.
fn plane_axes(nrm: Vec3) -> (Vec3, Vec3) {
    let a = if nrm[0].abs() < 0.9 {
        [1.0, 0.0, 0.0]
    } else {
        [0.0, 1.0, 0.0]
    };
    let e1 = crate::geometry::normalize(cross(nrm, a));
    (e1, cross(nrm, e1))
}

/// The largest and the smallest horizontal spread of `pts` over 16 directions in the plane of
/// normal `nrm` (its width and its thickness), m.
fn horizontal_extents(pts: &[Vec3], nrm: Vec3) -> (f64, f64) {
    let (e1, e2) = plane_axes(nrm);
    (0..16)
        .map(|k| {
            let t = std::f64::consts::PI * k as f64 / 16.0;
            let dir = [
                e1[0] * t.cos() + e2[0] * t.sin(),
                e1[1] * t.cos() + e2[1] * t.sin(),
                e1[2] * t.cos() + e2[2] * t.sin(),
            ];
            let (lo, hi) = pts
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                    let s = dot(*p, dir);
                    (lo.min(s), hi.max(s))
                });
            hi - lo
        })
        .fold((0.0, f64::INFINITY), |(w, t), x| (w.max(x), t.min(x)))
}

#[cfg(test)]
mod tests {
    use super::*;

    const W: usize = 128;
    const H: usize = 96;

    /// A 128×96 camera 0.8 m above a table seen straight down, with a 10 cm box in the middle.
    fn table_with_box() -> (DepthImage, Intrinsics) {
        let intr = Intrinsics {
            width: W as u32,
            height: H as u32,
            fx: 120.0,
            fy: 120.0,
            cx: 63.5,
            cy: 47.5,
        };
        let mut data = vec![800u16; W * H];
        for v in 0..H {
            for u in 0..W {
                let (x, y) = (
                    (u as f64 - 63.5) * 0.7 / 120.0,
                    (v as f64 - 47.5) * 0.7 / 120.0,
                );
                if x.abs() < 0.05 && y.abs() < 0.05 {
                    data[v * W + u] = 700;
                }
            }
        }
        (
            DepthImage::new(W as u32, H as u32, 0.001, data).unwrap(),
            intr,
        )
    }

    #[test]
    fn unlabelled_frames_get_the_table_and_the_box() {
        let (depth, intr) = table_with_box();
        let s = segment(
            &depth,
            &intr,
            Convention::None,
            None,
            &[],
            "t",
            &mut Rng::new(1),
        )
        .unwrap();
        assert_eq!(s.names, ["t-g1"]);
        assert_eq!(s.sources, ["geometry"]);
        let (n, d) = s.plane;
        assert!(
            (n[2] + 1.0).abs() < 1e-6 && (d - 0.8).abs() < 1e-6,
            "{n:?} {d}"
        );
        let boxed = s.labels.iter().filter(|&&l| l == LABEL_OBJECT0).count();
        let table = s.labels.iter().filter(|&&l| l == LABEL_TABLE).count();
        assert!(boxed > 150 && boxed + table == W * H, "{boxed} {table}");
    }

    #[test]
    fn mosd_parts_of_one_object_share_its_label() {
        let (depth, intr) = table_with_box();
        let raw: Vec<u16> = depth
            .data
            .iter()
            .enumerate()
            .map(|(i, &z)| match (z, i % 2) {
                (700, 0) => 30,
                (700, _) => 31,
                _ => 1,
            })
            .collect();
        let s = segment(
            &depth,
            &intr,
            Convention::Mosd,
            Some(&raw),
            &[],
            "m",
            &mut Rng::new(1),
        )
        .unwrap();
        assert_eq!(s.names, ["m-o3"]);
        assert!(s
            .labels
            .iter()
            .all(|&l| l == LABEL_TABLE || l == LABEL_OBJECT0));
    }

    #[test]
    fn a_label_image_of_another_size_is_an_error() {
        let (depth, intr) = table_with_box();
        let e = segment(
            &depth,
            &intr,
            Convention::Mosd,
            Some(&[1, 2]),
            &[],
            "m",
            &mut Rng::new(1),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("labels") && e.contains("size"), "{e}");
        assert!("instances".parse::<Convention>().is_err());
        assert_eq!("MOSD".parse::<Convention>().unwrap(), Convention::Mosd);
    }
}
