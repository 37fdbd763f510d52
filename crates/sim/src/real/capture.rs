//! A real capture back-projected once (eq. 3) into a world frame of its own, as the splats the
//! wrist camera's frames are rendered from, and its objects as the hand and the ground truth
//! need them.
//!
//! World frame: z up along the support plane's normal, the plane at z = 0, the origin below the
//! capture's camera centre, x the capture's viewing direction along the table. Every pixel with
//! depth becomes a point with
//! - a **splat cell**: the parallelogram spanned by its spacings to its right and lower
//!   neighbours on the same surface (4-neighbours within [`segment::link_distance_m`]; where one
//!   is missing, the opposite neighbour's, else the frontal pixel spacing z/f; each between 1 and
//!   [`MAX_SLANT`] times z/f), [`SPLAT_OVERLAP`] times larger so that neighbouring splats close
//!   up ([`Points`]);
//! - a **normal** from the cross product of those spacings, towards the capture's camera (the
//!   splat's plane, and the incidence the sensor model's grazing dropout needs);
//! - its label in the simulator's convention (1 table, 2 background, 10 + k object k).
//!
//! An object is its points plus an occupancy model for the hand: the prism over the convex hull
//! of its footprint on the table, extended away from the capture's camera by half its visible
//! width (at most [`MAX_HIDDEN_DEPTH_M`]; the capture saw its front, a round or square object is as
//! deep as it is wide), from the table up to its highest point.

use exograsp_core::rng::Rng;
use exograsp_core::{DepthImage, Intrinsics};

use crate::error::{invalid, SimError};
use crate::geometry::{add, cross, dot, norm, normalize, scale, sub, Pose, Rot3, Vec3};
use crate::real::segment::{self, link_distance_m, pixel_point, Convention, Segmented};
use crate::scene::{LABEL_BACKGROUND, LABEL_NONE, LABEL_OBJECT0};

/// Splat cells are this much larger than the point spacing (few cracks between neighbours,
/// little bleeding at edges: a silhouette grows by 15 % of a capture pixel).
pub const SPLAT_OVERLAP: f64 = 1.3;
/// A footprint is at most this many frontal pixel spacings (z / f) wide.
pub const MAX_SLANT: f64 = 4.0;
/// How far an object may extend behind what the capture saw, m.
pub const MAX_HIDDEN_DEPTH_M: f64 = 0.10;
/// Objects with fewer points than this are scenery, never approached (a sliver at the image edge).
pub const MIN_TARGET_POINTS: usize = 400;

/// What a capture is, before back-projection.
#[derive(Debug, Clone)]
pub struct CaptureInput {
    /// The set it belongs to (its directory's name, e.g. `mosd_learn`).
    pub set: String,
    /// The frame's name (its depth file's stem without `_depth`, e.g. `learn05`).
    pub name: String,
    /// Depth with its unit.
    pub depth: DepthImage,
    /// The capture's intrinsics.
    pub intrinsics: Intrinsics,
    /// The label convention.
    pub convention: Convention,
    /// The label image (not for [`Convention::None`]).
    pub labels: Option<Vec<u16>>,
    /// Object names of a simulator frame (index k), from its ground truth.
    pub sim_names: Vec<String>,
}

/// The back-projected points, world frame, structure of arrays, sorted by label.
///
/// Point i's splat is the parallelogram `p + a·du + b·dv`, |a|, |b| ≤ ½ · [`SPLAT_OVERLAP`], in its
/// tangent plane, du and dv its spacing to its right and lower neighbours: the capture's pixel
/// cell on the surface. It is stored as the dual vectors `a_dual`, `b_dual` (a = a_dual·(x − p),
/// b = b_dual·(x − p) for x in the plane, scaled so that the splat is |a|, |b| ≤ 1) and the radius
/// of the circle about p that holds it.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Points {
    /// Position, m.
    pub p: Vec<[f32; 3]>,
    /// Unit normal, towards the capture's camera.
    pub n: Vec<[f32; 3]>,
    /// Dual of the splat's first edge, 1/m.
    pub a_dual: Vec<[f32; 3]>,
    /// Dual of the splat's second edge, 1/m.
    pub b_dual: Vec<[f32; 3]>,
    /// Radius of the circle about p holding the splat, m.
    pub radius_m: Vec<f32>,
    /// Half the splat's edges (its corners are p ± edge_u ± edge_v), m.
    pub edge_u: Vec<[f32; 3]>,
    /// Half its other edge, m.
    pub edge_v: Vec<[f32; 3]>,
    /// Label (simulator convention).
    pub label: Vec<u16>,
    /// The points in tiles of [`TILE_PX`]² capture pixels of one label, consecutive, with
    /// bounding spheres (so that a view culls what it cannot see tile by tile).
    pub tiles: Vec<Tile>,
}

/// The coarse points take every this many pixels each way.
pub const COARSE_STEP: usize = 2;

/// Side of a tile of points, capture pixels.
pub const TILE_PX: usize = 16;

/// Consecutive points of one label and one tile of the capture's image.
#[derive(Debug, Clone, PartialEq)]
pub struct Tile {
    /// Its points.
    pub range: std::ops::Range<usize>,
    /// Centre of its bounding sphere, world, m.
    pub centre_m: Vec3,
    /// Radius of the sphere (splats included), m.
    pub radius_m: f64,
}

impl Points {
    /// Number of points.
    pub fn len(&self) -> usize {
        self.p.len()
    }
    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.p.is_empty()
    }
    /// Point `i` as f64.
    pub fn at(&self, i: usize) -> Vec3 {
        let p = self.p[i];
        [f64::from(p[0]), f64::from(p[1]), f64::from(p[2])]
    }
}

/// One object of a capture.
#[derive(Debug, Clone, PartialEq)]
pub struct RealObject {
    /// Name (`FRAME-oID` for mOSD ids, `-iV` instances, `-mN` mask pieces, `-gN` geometric
    /// pieces, or the simulator's object name).
    pub name: String,
    /// Its label, 10 + k.
    pub label: u16,
    /// `label` (the capture's labels) or `geometry` (segmented by [`segment`]).
    pub source: &'static str,
    /// Its key in the capture's own labels (mOSD id, the simulator's k, the instance value).
    pub key: Option<u16>,
    /// Its points: `range` of [`Capture::points`].
    pub range: std::ops::Range<usize>,
    /// Mean of its points, world, m.
    pub centroid_m: Vec3,
    /// Its centre: the centroid of its points on the table, half its height up, world, m.
    pub centre_m: Vec3,
    /// Visible extent: length and width on the table (principal axes of the footprint) and
    /// height of its highest point above the table, m (length ≥ width).
    pub extent_m: [f64; 3],
    /// Footprint of the occupancy prism: convex hull on the table, counter-clockwise, m.
    pub footprint: Vec<[f64; 2]>,
    /// Height of the prism's top, m.
    pub top_m: f64,
    /// Height of the prism's bottom, m: 0 (the table), or the lowest captured point of an object
    /// that stands on another ([`stacked_bottoms`]).
    pub bottom_m: f64,
}

impl RealObject {
    /// Whether the hand may approach it: enough points to be seen.
    pub fn approachable(&self) -> bool {
        self.range.len() >= MIN_TARGET_POINTS
    }

    /// Distance from `q` to the occupancy prism (0 inside), m.
    pub fn prism_distance_m(&self, q: Vec3) -> f64 {
        let dz = if q[2] > self.top_m {
            q[2] - self.top_m
        } else if q[2] < self.bottom_m {
            self.bottom_m - q[2]
        } else {
            0.0
        };
        let dxy = polygon_distance(&self.footprint, [q[0], q[1]]);
        dxy.hypot(dz)
    }

    /// Whether the segment a → b passes through the occupancy prism (Cyrus–Beck clipping
    /// against its side planes, top and the table).
    pub fn blocks(&self, a: Vec3, b: Vec3) -> bool {
        let d = sub(b, a);
        let (mut t0, mut t1) = (0.0f64, 1.0f64);
        let mut clip = |num: f64, den: f64| -> bool {
            // Keep t with num + den·t <= 0.
            if den.abs() < 1e-15 {
                return num <= 0.0;
            }
            let t = -num / den;
            if den > 0.0 {
                t1 = t1.min(t);
            } else {
                t0 = t0.max(t);
            }
            t0 <= t1
        };
        if !clip(a[2] - self.top_m, d[2]) || !clip(self.bottom_m - a[2], -d[2]) {
            return false;
        }
        let n = self.footprint.len();
        for k in 0..n {
            let p = self.footprint[k];
            let q = self.footprint[(k + 1) % n];
            // Outward normal of a counter-clockwise edge.
            let e = [q[1] - p[1], p[0] - q[0]];
            let num = e[0] * (a[0] - p[0]) + e[1] * (a[1] - p[1]);
            let den = e[0] * d[0] + e[1] * d[1];
            if !clip(num, den) {
                return false;
            }
        }
        t0 < t1
    }
}

/// A capture ready to render.
#[derive(Debug, Clone)]
pub struct Capture {
    /// The set it belongs to.
    pub set: String,
    /// The frame's name.
    pub name: String,
    /// The label convention it came with.
    pub convention: Convention,
    /// Its intrinsics.
    pub intrinsics: Intrinsics,
    /// `world_from_camera` of the capture's camera.
    pub world_from_capture: Pose,
    /// The capture's depth per pixel, m (0 = none), for the disocclusion test.
    pub depth_m: Vec<f32>,
    /// The capture's labels per pixel (simulator convention).
    pub labels: Vec<u16>,
    /// Every point with depth.
    pub points: Points,
    /// Every [`COARSE_STEP`]-th pixel's point each way, with cells as large: what a view rendered
    /// at a quarter of the resolution needs (the view test).
    pub coarse: Points,
    /// Its objects, index k = label − 10.
    pub objects: Vec<RealObject>,
    /// The background points (neither table nor object), for the hand's clearance.
    pub background: PointGrid,
}

/// Occupied voxels of [`PointGrid::CELL_M`], for "is any point within r of q".
#[derive(Debug, Clone, Default)]
pub struct PointGrid {
    cells: std::collections::HashSet<[i32; 3]>,
}

impl PointGrid {
    /// Voxel edge, m (the test is exact to within half a voxel diagonal, 8.7 mm).
    pub const CELL_M: f64 = 0.01;

    fn key(q: Vec3) -> [i32; 3] {
        [
            (q[0] / Self::CELL_M).floor() as i32,
            (q[1] / Self::CELL_M).floor() as i32,
            (q[2] / Self::CELL_M).floor() as i32,
        ]
    }

    /// The voxels of the points with `label`.
    pub fn of(points: &Points, label: u16) -> Self {
        let cells = (0..points.len())
            .filter(|&i| points.label[i] == label)
            .map(|i| Self::key(points.at(i)))
            .collect();
        PointGrid { cells }
    }

    /// The grid of a capture's background points.
    pub fn background(cap: &Capture) -> &PointGrid {
        &cap.background
    }

    /// Whether an occupied voxel's centre lies within `r` of `q`.
    pub fn any_within(&self, q: Vec3, r: f64) -> bool {
        if self.cells.is_empty() {
            return false;
        }
        let c = Self::key(q);
        let reach = (r / Self::CELL_M).ceil() as i32 + 1;
        let r2 = r * r;
        for dx in -reach..=reach {
            for dy in -reach..=reach {
                for dz in -reach..=reach {
                    let k = [c[0] + dx, c[1] + dy, c[2] + dz];
                    let centre = [
                        (f64::from(k[0]) + 0.5) * Self::CELL_M - q[0],
                        (f64::from(k[1]) + 0.5) * Self::CELL_M - q[1],
                        (f64::from(k[2]) + 0.5) * Self::CELL_M - q[2],
                    ];
                    if dot(centre, centre) <= r2 && self.cells.contains(&k) {
                        return true;
                    }
                }
            }
        }
        false
    }
}

impl Capture {
    /// Back-projects `input` (the support plane and any geometric segmentation seeded by `seed`).
    pub fn build(input: &CaptureInput, seed: u64) -> Result<Capture, SimError> {
        input.intrinsics.validate()?;
        let (w, h) = (input.depth.width, input.depth.height);
        if (w, h) != (input.intrinsics.width, input.intrinsics.height) {
            return Err(invalid(
                "intrinsics",
                "the depth image's size",
                format!(
                    "{}x{} intrinsics for a {w}x{h} image",
                    input.intrinsics.width, input.intrinsics.height
                ),
            ));
        }
        let mut rng = Rng::new(seed);
        let seg = segment::segment(
            &input.depth,
            &input.intrinsics,
            input.convention,
            input.labels.as_deref(),
            &input.sim_names,
            &input.name,
            &mut rng,
        )?;
        let world_from_capture = world_frame(seg.plane)?;
        let points = back_project(
            &input.depth,
            &input.intrinsics,
            &seg,
            &world_from_capture,
            1,
        );
        let coarse = back_project(
            &input.depth,
            &input.intrinsics,
            &seg,
            &world_from_capture,
            COARSE_STEP,
        );
        let objects = objects(&points, &seg, &world_from_capture);
        let depth_m = input
            .depth
            .data
            .iter()
            .map(|&d| (f64::from(d) * input.depth.depth_unit_m) as f32)
            .collect();
        Ok(Capture {
            set: input.set.clone(),
            name: input.name.clone(),
            convention: input.convention,
            intrinsics: input.intrinsics,
            world_from_capture,
            depth_m,
            labels: seg.labels,
            background: PointGrid::of(&points, LABEL_BACKGROUND),
            points,
            coarse,
            objects,
        })
    }

    /// The object under pixel (u, v) of the capture, or the one whose own label is `label`
    /// (an mOSD label 10·id + part, the simulator's 10 + k, an instance value).
    pub fn object_at(
        &self,
        pixel: Option<(u32, u32)>,
        label: Option<u16>,
    ) -> Result<usize, String> {
        if let Some((u, v)) = pixel {
            let (w, h) = (self.intrinsics.width, self.intrinsics.height);
            if u >= w || v >= h {
                return Err(format!("pixel {u},{v} is outside the {w}x{h} image"));
            }
            let l = self.labels[(v * w + u) as usize];
            return if l >= LABEL_OBJECT0 {
                Ok(usize::from(l - LABEL_OBJECT0))
            } else {
                Err(format!(
                    "pixel {u},{v} is {} in {}, not an object",
                    match l {
                        LABEL_NONE => "without depth",
                        1 => "table",
                        _ => "background",
                    },
                    self.name
                ))
            };
        }
        let Some(raw) = label else {
            return Err("a pixel or a label".into());
        };
        let key = match self.convention {
            Convention::Mosd => raw / 10,
            Convention::Sim => raw.wrapping_sub(LABEL_OBJECT0),
            _ => raw,
        };
        self.objects
            .iter()
            .position(|o| o.key == Some(key))
            .ok_or_else(|| {
                format!(
                    "no object with label {raw} in {} (its objects: {})",
                    self.name,
                    self.objects
                        .iter()
                        .map(|o| o.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            })
    }

    /// The capture's camera centre, world, m.
    pub fn camera_m(&self) -> Vec3 {
        self.world_from_capture.translation_m
    }

    /// The points of object `k`.
    pub fn object_points(&self, k: usize) -> impl Iterator<Item = Vec3> + '_ {
        self.objects[k].range.clone().map(|i| self.points.at(i))
    }

    /// Distance from `q` to the nearest point of object `k` moved by `carried` (world), m.
    pub fn near_surface_m(&self, k: usize, q: Vec3, carried: Option<&Pose>) -> f64 {
        let q = match carried {
            Some(m) => m.inverse().transform_point(q),
            None => q,
        };
        self.object_points(k)
            .map(|p| norm(sub(p, q)))
            .fold(f64::INFINITY, f64::min)
    }

    /// The nearest point of object `k` to `q`, world, m.
    pub fn nearest_point_m(&self, k: usize, q: Vec3) -> Vec3 {
        self.object_points(k)
            .min_by(|a, b| norm(sub(*a, q)).total_cmp(&norm(sub(*b, q))))
            .unwrap_or(self.objects[k].centre_m)
    }
}

/// `world_from_camera` of the capture: z along the plane's normal (towards the camera), the
/// plane at z = 0, the origin below the camera, x the camera's forward direction along the plane.
fn world_frame(plane: ([f64; 3], f64)) -> Result<Pose, SimError> {
    let (n, d) = plane;
    let forward = [0.0, 0.0, 1.0];
    let along = sub(forward, scale(n, dot(forward, n)));
    if norm(along) < 1e-3 {
        // Looking straight down: the image's up is the reference.
        return frame_from(n, d, normalize(sub([0.0, -1.0, 0.0], scale(n, -n[1]))));
    }
    frame_from(n, d, normalize(along))
}

fn frame_from(n: Vec3, d: f64, ex: Vec3) -> Result<Pose, SimError> {
    if d <= 0.0 || !d.is_finite() {
        return Err(invalid(
            "table",
            "a support plane below the camera",
            format!("offset {d} m"),
        ));
    }
    let ez = n;
    let ey = cross(ez, ex);
    // Rows: the world axes in camera coordinates.
    let r = Rot3([ex, ey, ez]);
    let origin = scale(n, -d);
    Ok(Pose {
        rotation: r,
        translation_m: scale(r.apply(origin), -1.0),
    })
}

/// Every pixel with depth as a point (world), with footprint radius and normal, sorted by label.
fn back_project(
    depth: &DepthImage,
    intr: &Intrinsics,
    seg: &Segmented,
    pose: &Pose,
    step: usize,
) -> Points {
    let w = depth.width as usize;
    let n = depth.data.len();
    // The pixel spacing of the grid taken (every `step`-th pixel each way).
    let f = intr.fx.min(intr.fy) / step as f64;
    let at = |i: usize| pixel_point(depth, intr, i);
    // Whether pixel i and its neighbour i + s (the same row when s < w) are one surface.
    let linked = |i: usize, s: usize| -> bool {
        let j = i + s;
        if j >= n || (s < w && j / w != i / w) {
            return false;
        }
        match (at(i), at(j)) {
            (Some(p), Some(q)) => norm(sub(p, q)) <= link_distance_m(p[2], f),
            _ => false,
        }
    };
    let mut order: Vec<usize> = (0..n)
        .filter(|&i| seg.labels[i] != LABEL_NONE && (i % w) % step == 0 && (i / w) % step == 0)
        .collect();
    let tile = TILE_PX * step;
    let tile_key = |i: usize| {
        let (u, v) = (i % w, i / w);
        (seg.labels[i], v / tile, u / tile, v, u)
    };
    order.sort_by_key(|&i| tile_key(i));
    let mut pts = Points::default();
    let mut tile_of: Vec<(u16, usize, usize)> = Vec::with_capacity(order.len());
    for i in order {
        let Some(p) = at(i) else { continue };
        let frontal = p[2] / f;
        let du = tangent(i, step, p, frontal, [1.0, 0.0, 0.0], &at, &linked);
        let dv = tangent(i, step * w, p, frontal, [0.0, 1.0, 0.0], &at, &linked);
        let mut nrm = cross(du, dv);
        if norm(nrm) < 1e-12 {
            nrm = scale(p, -1.0);
        }
        let mut nrm = normalize(nrm);
        if dot(nrm, p) > 0.0 {
            nrm = scale(nrm, -1.0);
        }
        let (a_dual, b_dual) = duals(du, dv, 0.5 * SPLAT_OVERLAP);
        let reach = 0.5 * SPLAT_OVERLAP * (norm(du) + norm(dv));
        let pw = pose.transform_point(p);
        let f32s = |v: Vec3| [v[0] as f32, v[1] as f32, v[2] as f32];
        pts.p.push(f32s(pw));
        pts.n.push(f32s(pose.rotation.apply(nrm)));
        pts.a_dual.push(f32s(pose.rotation.apply(a_dual)));
        pts.b_dual.push(f32s(pose.rotation.apply(b_dual)));
        pts.radius_m.push(reach as f32);
        let h = 0.5 * SPLAT_OVERLAP;
        pts.edge_u.push(f32s(pose.rotation.apply(scale(du, h))));
        pts.edge_v.push(f32s(pose.rotation.apply(scale(dv, h))));
        let key = tile_key(i);
        tile_of.push((key.0, key.1, key.2));
        pts.label.push(seg.labels[i]);
    }
    pts.tiles = tiles(&pts, &tile_of);
    pts
}

/// The runs of points with the same (label, tile), with their bounding spheres.
fn tiles(pts: &Points, tile_of: &[(u16, usize, usize)]) -> Vec<Tile> {
    let mut out = Vec::new();
    let mut start = 0;
    while start < tile_of.len() {
        let mut end = start + 1;
        while end < tile_of.len() && tile_of[end] == tile_of[start] {
            end += 1;
        }
        let m = (end - start) as f64;
        let centre = (start..end).fold([0.0; 3], |a, i| add(a, scale(pts.at(i), 1.0 / m)));
        let radius = (start..end)
            .map(|i| norm(sub(pts.at(i), centre)) + f64::from(pts.radius_m[i]))
            .fold(0.0, f64::max);
        out.push(Tile {
            range: start..end,
            centre_m: centre,
            radius_m: radius,
        });
        start = end;
    }
    out
}

/// The surface's spacing from pixel i to its neighbour `step` away (1: the next column, w: the
/// next row), smoothed over the depth's quantisation: the central difference over 2 neighbours
/// each way where all five pixels are one surface, else over 1 each way, else one-sided, else the
/// frontal spacing along `axis`; its length between 1 and [`MAX_SLANT`] frontal spacings.
fn tangent(
    i: usize,
    step: usize,
    p: Vec3,
    frontal: f64,
    axis: Vec3,
    at: &dyn Fn(usize) -> Option<Vec3>,
    linked: &dyn Fn(usize, usize) -> bool,
) -> Vec3 {
    let back = |k: usize| (i >= k * step).then(|| i - k * step);
    let chain = |from: usize, links: usize| (0..links).all(|l| linked(from + l * step, step));
    let e = if let Some(b2) = back(2).filter(|&b| chain(b, 4)) {
        at(i + 2 * step)
            .zip(at(b2))
            .map(|(q, r)| scale(sub(q, r), 0.25))
    } else if let Some(b1) = back(1).filter(|&b| chain(b, 2)) {
        at(i + step).zip(at(b1)).map(|(q, r)| scale(sub(q, r), 0.5))
    } else if linked(i, step) {
        at(i + step).map(|q| sub(q, p))
    } else if let Some(b1) = back(1).filter(|&b| linked(b, step)) {
        at(b1).map(|r| sub(p, r))
    } else {
        None
    };
    let e = e.unwrap_or(scale(axis, frontal));
    let len = norm(e);
    if len < 1e-12 {
        scale(axis, frontal)
    } else {
        scale(e, len.clamp(frontal, MAX_SLANT * frontal) / len)
    }
}

/// The dual basis of edges `du`, `dv` scaled by 1/`half`: for x = a·du + b·dv,
/// a_dual·x = a / half and b_dual·x = b / half.
fn duals(du: Vec3, dv: Vec3, half: f64) -> (Vec3, Vec3) {
    let (uu, uv, vv) = (dot(du, du), dot(du, dv), dot(dv, dv));
    let det = uu * vv - uv * uv;
    if det <= 1e-6 * uu * vv {
        return (scale(du, 1.0 / (uu * half)), scale(dv, 1.0 / (vv * half)));
    }
    let a = add(scale(du, vv / det), scale(dv, -uv / det));
    let b = add(scale(du, -uv / det), scale(dv, uu / det));
    (scale(a, 1.0 / half), scale(b, 1.0 / half))
}

/// The objects: points, centroid, visible extent, occupancy prism.
fn objects(points: &Points, seg: &Segmented, pose: &Pose) -> Vec<RealObject> {
    let eye = pose.translation_m;
    let objects = (0..seg.names.len())
        .map(|k| {
            let label = LABEL_OBJECT0 + k as u16;
            let start = points.label.partition_point(|&l| l < label);
            let end = points.label.partition_point(|&l| l <= label);
            let pts: Vec<Vec3> = (start..end).map(|i| points.at(i)).collect();
            let (footprint, top_m, extent_m, centroid_m) = occupancy(&pts, eye);
            RealObject {
                name: seg.names[k].clone(),
                label,
                source: seg.sources[k],
                key: seg.keys.get(k).copied().flatten(),
                range: start..end,
                centroid_m,
                centre_m: [centroid_m[0], centroid_m[1], 0.5 * top_m],
                extent_m,
                footprint,
                top_m,
                bottom_m: pts
                    .iter()
                    .map(|p| p[2])
                    .fold(f64::INFINITY, f64::min)
                    .max(0.0),
            }
        })
        .collect::<Vec<_>>();
    stacked_bottoms(objects)
}

/// The objects' prism bottoms: an object whose lowest captured point is more than
/// [`STACK_MIN_HEIGHT_M`] above the table and within [`STACK_GAP_M`] of the top of another object
/// under it (their footprints overlap) stands on that object, and its prism starts at its lowest
/// point; every other object's prism reaches down to the table (its hidden lower part).
fn stacked_bottoms(mut objects: Vec<RealObject>) -> Vec<RealObject> {
    let lows: Vec<f64> = objects.iter().map(|o| o.bottom_m).collect();
    for k in 0..objects.len() {
        let low = lows[k];
        let on_another = low > STACK_MIN_HEIGHT_M
            && objects.iter().enumerate().any(|(j, o)| {
                j != k
                    && o.top_m <= low + STACK_GAP_M
                    && o.top_m >= low - STACK_GAP_M
                    && overlap(&o.footprint, &objects[k].footprint)
            });
        objects[k].bottom_m = if on_another { low } else { 0.0 };
    }
    objects
}

/// An object's lowest point this high above the table may mean it stands on another, m.
pub const STACK_MIN_HEIGHT_M: f64 = 0.03;
/// … when another object's top is within this of it, m.
pub const STACK_GAP_M: f64 = 0.03;

/// Whether two convex footprints overlap: a vertex of one lies inside the other (two edges
/// crossing with no vertex inside either, a cross of thin footprints, is not an object standing
/// on another).
fn overlap(a: &[[f64; 2]], b: &[[f64; 2]]) -> bool {
    if a.len() < 3 || b.len() < 3 {
        return false;
    }
    a.iter().any(|&p| polygon_distance(b, p) == 0.0)
        || b.iter().any(|&p| polygon_distance(a, p) == 0.0)
}

/// Footprint hull (extended behind the visible part), top, visible extent and centroid of an
/// object's points seen from `eye`.
fn occupancy(pts: &[Vec3], eye: Vec3) -> (Vec<[f64; 2]>, f64, [f64; 3], Vec3) {
    if pts.is_empty() {
        return (Vec::new(), 0.0, [0.0; 3], [0.0; 3]);
    }
    let n = pts.len() as f64;
    let centroid = pts.iter().fold([0.0; 3], |s, p| add(s, scale(*p, 1.0 / n)));
    let top = pts.iter().map(|p| p[2]).fold(0.0, f64::max);
    let view = normalize([centroid[0] - eye[0], centroid[1] - eye[1], 0.0]);
    let across = [-view[1], view[0]];
    let (lo, hi) = pts
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            let s = p[0] * across[0] + p[1] * across[1];
            (lo.min(s), hi.max(s))
        });
    let hidden = (0.5 * (hi - lo)).min(MAX_HIDDEN_DEPTH_M);
    let step = pts.len().div_ceil(4000);
    let mut flat: Vec<[f64; 2]> = Vec::with_capacity(2 * pts.len() / step + 2);
    for p in pts.iter().step_by(step) {
        let r = normalize([p[0] - eye[0], p[1] - eye[1], 0.0]);
        flat.push([p[0], p[1]]);
        flat.push([p[0] + hidden * r[0], p[1] + hidden * r[1]]);
    }
    let hull = convex_hull(flat);
    let (length, width) = principal_extents(pts);
    (hull, top, [length, width, top], centroid)
}

/// Length and width of points on the table: their spread along the principal axes of their
/// (x, y) covariance, m.
fn principal_extents(pts: &[Vec3]) -> (f64, f64) {
    let n = pts.len() as f64;
    let (mx, my) = pts
        .iter()
        .fold((0.0, 0.0), |(a, b), p| (a + p[0] / n, b + p[1] / n));
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for p in pts {
        let (x, y) = (p[0] - mx, p[1] - my);
        sxx += x * x;
        sxy += x * y;
        syy += y * y;
    }
    let angle = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let (s, c) = angle.sin_cos();
    let spread = |a: [f64; 2]| {
        let (lo, hi) = pts
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                let t = p[0] * a[0] + p[1] * a[1];
                (lo.min(t), hi.max(t))
            });
        hi - lo
    };
    let (a, b) = (spread([c, s]), spread([-s, c]));
    (a.max(b), a.min(b))
}

/// Convex hull of points (Andrew's monotone chain), counter-clockwise, no collinear points.
pub(crate) fn convex_hull(mut pts: Vec<[f64; 2]>) -> Vec<[f64; 2]> {
    pts.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let turn = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut hull: Vec<[f64; 2]> = Vec::with_capacity(pts.len() + 1);
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &[f64; 2]>> = if pass == 0 {
            Box::new(pts.iter())
        } else {
            Box::new(pts.iter().rev())
        };
        for &p in iter {
            while hull.len() >= start + 2
                && turn(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0
            {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    hull
}

/// Distance from `q` to a convex counter-clockwise polygon (0 inside), m.
pub(crate) fn polygon_distance(poly: &[[f64; 2]], q: [f64; 2]) -> f64 {
    match poly.len() {
        0 => f64::INFINITY,
        1 => (q[0] - poly[0][0]).hypot(q[1] - poly[0][1]),
        n => {
            let mut inside = n >= 3;
            let mut best = f64::INFINITY;
            for k in 0..n {
                let a = poly[k];
                let b = poly[(k + 1) % n];
                let e = [b[0] - a[0], b[1] - a[1]];
                let r = [q[0] - a[0], q[1] - a[1]];
                if e[0] * r[1] - e[1] * r[0] < 0.0 {
                    inside = false;
                }
                let ee = e[0] * e[0] + e[1] * e[1];
                let t = if ee > 0.0 {
                    ((r[0] * e[0] + r[1] * e[1]) / ee).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                best = best.min((r[0] - t * e[0]).hypot(r[1] - t * e[1]));
            }
            if inside {
                0.0
            } else {
                best
            }
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::scene::LABEL_TABLE;

    /// A camera 0.6 m above a table, pitched 45° down, a 10 × 10 × 10 cm box 0.6 m ahead.
    pub(crate) fn synthetic_capture() -> CaptureInput {
        synthetic_boxes(&[([0.6, 0.0], 0.05, 0.05)])
    }

    /// The camera of [`synthetic_capture`] over boxes `(centre xy, half side, half height)`
    /// (world frame: the camera at (0, 0, 0.6) looking along x), labelled 10 + k, named `box`,
    /// `box1`, ….
    pub(crate) fn synthetic_boxes(boxes: &[([f64; 2], f64, f64)]) -> CaptureInput {
        use crate::geometry::{InfinitePlane, Shape, Solid};
        let intr = Intrinsics {
            width: 160,
            height: 120,
            fx: 140.0,
            fy: 140.0,
            cx: 79.5,
            cy: 59.5,
        };
        let pose = Pose::look_at([0.0, 0.0, 0.6], [0.6, 0.0, 0.0], 0.0).unwrap();
        let solids: Vec<Solid> = boxes
            .iter()
            .enumerate()
            .map(|(k, &(c, half, half_h))| Solid {
                shape: Shape::Cuboid {
                    half_extents_m: [half, half, half_h],
                },
                pose: Pose {
                    rotation: Rot3::IDENTITY,
                    translation_m: [c[0], c[1], half_h],
                },
                label: LABEL_OBJECT0 + k as u16,
            })
            .collect();
        let table = InfinitePlane {
            normal: [0.0, 0.0, 1.0],
            offset_m: 0.0,
            label: LABEL_TABLE,
        };
        let f = crate::render::render(&solids, &[table], &pose, &intr);
        let data: Vec<u16> = f
            .depth_m
            .iter()
            .map(|&z| (z * 1000.0).round().min(65535.0) as u16)
            .collect();
        CaptureInput {
            set: "synthetic".into(),
            name: "box".into(),
            depth: DepthImage::new(160, 120, 0.001, data).unwrap(),
            intrinsics: intr,
            convention: Convention::Sim,
            labels: Some(f.label),
            sim_names: (0..boxes.len())
                .map(|k| {
                    if k == 0 {
                        "box".into()
                    } else {
                        format!("box{k}")
                    }
                })
                .collect(),
        }
    }

    #[test]
    fn the_world_frame_puts_the_table_at_zero_and_the_camera_above_it() {
        let cap = Capture::build(&synthetic_capture(), 1).unwrap();
        let eye = cap.camera_m();
        assert!(eye[0].abs() < 1e-9 && eye[1].abs() < 1e-9, "{eye:?}");
        assert!((eye[2] - 0.6).abs() < 0.003, "{eye:?}");
        for i in 0..cap.points.len() {
            if cap.points.label[i] == LABEL_TABLE {
                assert!(cap.points.at(i)[2].abs() < 0.003);
            }
        }
        let o = &cap.objects[0];
        assert_eq!(o.name, "box-box");
        // Its top at 10 cm; the box's front and top seen: 10 cm wide, at least its top deep.
        assert!((o.top_m - 0.1).abs() < 0.005, "{}", o.top_m);
        assert!((o.extent_m[0] - 0.1).abs() < 0.01, "{:?}", o.extent_m);
        // 0.6 m ahead, along x (the centroid of what the capture saw: the front face and the top
        // pull it 2–3 cm towards the camera).
        assert!((o.centre_m[0] - 0.6).abs() < 0.035 && o.centre_m[1].abs() < 0.01);
        assert!(o.prism_distance_m(o.centre_m) == 0.0);
        assert!((o.prism_distance_m([0.6, 0.0, 0.3]) - 0.2).abs() < 0.005);
        assert!(o.blocks([0.3, 0.0, 0.05], [0.9, 0.0, 0.05]));
        assert!(!o.blocks([0.3, 0.0, 0.2], [0.9, 0.0, 0.2]));
        assert!(!o.blocks([0.3, 0.2, 0.05], [0.9, 0.2, 0.05]));
    }

    #[test]
    fn footprints_follow_the_point_spacing() {
        let input = synthetic_capture();
        let cap = Capture::build(&input, 1).unwrap();
        let eye = cap.camera_m();
        let v3 = |a: [f32; 3]| [f64::from(a[0]), f64::from(a[1]), f64::from(a[2])];
        for i in (0..cap.points.len()).step_by(37) {
            let p = cap.points.at(i);
            let frontal = norm(sub(p, eye)) / 140.0;
            let r = f64::from(cap.points.radius_m[i]);
            assert!(r >= 0.5 * frontal && r <= SPLAT_OVERLAP * MAX_SLANT * frontal * 1.1);
            // Normals face the camera, and the duals lie in the tangent plane.
            let n = v3(cap.points.n[i]);
            assert!(dot(n, sub(eye, p)) > 0.0);
            assert!(dot(n, v3(cap.points.a_dual[i])).abs() < 1e-3 * norm(v3(cap.points.a_dual[i])));
        }
        // duals: a·du + b·dv maps back to (a, b) / half.
        let (du, dv) = ([0.002, 0.0, 0.0], [0.001, 0.003, 0.0]);
        let (a, b) = duals(du, dv, 0.5);
        let x = add(scale(du, 0.3), scale(dv, -0.2));
        assert!((dot(a, x) - 0.6).abs() < 1e-9 && (dot(b, x) + 0.4).abs() < 1e-9);
    }

    #[test]
    fn an_object_standing_on_another_has_its_prism_start_on_it() {
        let square = |c: [f64; 2], h: f64| {
            vec![
                [c[0] - h, c[1] - h],
                [c[0] + h, c[1] - h],
                [c[0] + h, c[1] + h],
                [c[0] - h, c[1] + h],
            ]
        };
        let object = |footprint: Vec<[f64; 2]>, low: f64, top: f64| RealObject {
            name: String::new(),
            label: LABEL_OBJECT0,
            source: "label",
            key: None,
            range: 0..0,
            centroid_m: [0.0; 3],
            centre_m: [0.0; 3],
            extent_m: [0.0; 3],
            footprint,
            top_m: top,
            bottom_m: low,
        };
        let objects = stacked_bottoms(vec![
            object(square([0.5, 0.0], 0.1), 0.0, 0.1),
            // On the first: its lowest point at the first's top.
            object(square([0.5, 0.02], 0.05), 0.11, 0.2),
            // Seen only from above, beside the others: its hidden sides reach the table.
            object(square([0.9, 0.0], 0.05), 0.06, 0.08),
        ]);
        assert_eq!(objects[0].bottom_m, 0.0);
        assert_eq!(objects[1].bottom_m, 0.11);
        assert_eq!(objects[2].bottom_m, 0.0);
        // The lower one's line of sight passes under the upper one's prism.
        assert!(!objects[1].blocks([0.2, 0.0, 0.05], [0.5, 0.0, 0.05]));
        assert!(objects[1].blocks([0.2, 0.0, 0.15], [0.5, 0.0, 0.15]));
    }

    #[test]
    fn hulls_and_polygon_distances() {
        let h = convex_hull(vec![
            [0.0, 0.0],
            [1.0, 0.0],
            [1.0, 1.0],
            [0.0, 1.0],
            [0.5, 0.5],
        ]);
        assert_eq!(h.len(), 4);
        assert_eq!(polygon_distance(&h, [0.5, 0.5]), 0.0);
        assert!((polygon_distance(&h, [2.0, 0.5]) - 1.0).abs() < 1e-12);
    }
}
