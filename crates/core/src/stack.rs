//! Step 5d: stacks (not in the paper) — an object standing on another's top face is its own
//! object.
//!
//! Where one object stands on another of the same width or with its base near the lower one's
//! edge, the lower object's top face and the upper object's side meet with little or no
//! concave crease in view (a canister on a can), and separation ([`crate::separate`]) keeps them
//! one cluster. What tells them apart is the lower object's **top face**: a horizontal surface
//! above the table, with part of the cluster rising above it *from within its footprint*.
//!
//! For every cluster, on the organised grid of the decimated image:
//!
//! 1. **Horizontal points.** A point b is on a horizontal face when its four grid neighbours a
//!    chord away (`s` cells, s·(point spacing at b) ≈ `separation.baseline_mm`, as the creases)
//!    are in the cluster and the normal of the two chords' cross product is within
//!    [`MAX_TILT_DEG`] of the support's normal, and b is higher than `separation.foot_mm` above
//!    the support (the table's own band is not a top face).
//! 2. **Top faces.** Connected components of horizontal points over the 8-neighbour grid whose
//!    heights differ by at most the depth noise δ(z) = `noise_mm` · (1 + (z / 1 m)²) between
//!    neighbours, of at least `separation.min_segment_points`; the face's height h_f is the
//!    median of its points'. A face is a top face only when at least [`MIN_OPEN_RIM`] of its
//!    rim falls away from it (its outside neighbours, of any cluster, lower than h_f + δ, or
//!    the support; cells without depth count for neither): a cavity's floor (a tray's, an open box's) has higher surfaces all round.
//! 3. **What stands on a face.** The cluster's points higher than h_f + 2 δ(z) + `foot_mm`
//!    (the upper object's base within its own foot band belongs to the contact, not to it),
//!    connected over the 8-neighbour grid (within the DBSCAN ε in 3-D), are the candidates. A
//!    candidate of at least `min_segment_points` stands on the face when most of its points
//!    (more than half) lie over the face's footprint: inside the convex hull of the face's
//!    points projected on the support plane, grown by the DBSCAN ε (the part of the top face the
//!    upper object hides lies behind it, within the hull's reach). An object beside the lower
//!    one, taller than it, rises from the table, not from within the face: most of it lies
//!    outside. A candidate whose image box encloses the face's is a cavity's wall (a mug's inside bottom is a
//!    horizontal face too) and is left alone.
//! 4. **The cut.** The candidate becomes a cluster of its own; the points between the face and
//!    the candidate (the upper object's foot band) join whichever of the two has a point
//!    nearest in 3-D on the grid (the candidate when they touch it), the rest stays the lower
//!    object. The remainder must keep at least `min_segment_points`.
//!
//! One face per cluster and round; rounds repeat on the new clusters (a can on a tin on a box)
//! up to [`MAX_ROUNDS`]. Cost is linear in the number of clustered points.
//! `separation.stacks = false` (the `paper` preset) skips the step.

use crate::config::SeparationConfig;
use crate::dbscan::NOISE;

/// Largest tilt of a top face from the support plane, degrees: a stacked object stands on a
/// face that is level within the tilt the depth noise gives a chord (≈ 2 δ / baseline: 10° at
/// 1 m) and the small tilt of a lid or a tin's top.
pub const MAX_TILT_DEG: f64 = 20.0;
/// Share of a top face's rim that must fall away from it (step 2): a stacked object hides
/// at most the far part of the lower one's face; a cavity's floor has walls all round.
pub const MIN_OPEN_RIM: f64 = 0.25;
/// Most rounds of cuts.
pub const MAX_ROUNDS: usize = 3;

const EMPTY: u32 = u32::MAX;

/// The step's input: the residual points, their grid cells and heights, the support's normal.
#[derive(Debug, Clone, Copy)]
pub struct StackInput<'a> {
    /// Residual point coordinates, mm.
    pub x: &'a [f32],
    /// y, mm.
    pub y: &'a [f32],
    /// z, mm.
    pub z: &'a [f32],
    /// Grid cell of each point (row · cols + col).
    pub cell: &'a [u32],
    /// Grid size.
    pub cols: u32,
    /// Grid rows.
    pub rows: u32,
    /// Per grid cell: whether it holds a cloud point (residual or support); a cell that does
    /// not has no depth.
    pub occupied: &'a [bool],
    /// Height of each point above the support, mm.
    pub height_mm: &'a [f32],
    /// The support's unit normal (towards the objects).
    pub up: [f32; 3],
    /// Mean focal length, px.
    pub focal_px: f64,
    /// Decimation in effect.
    pub decimation: u32,
    /// DBSCAN ε in effect, mm.
    pub epsilon_mm: f32,
}

/// The stack cut with reusable buffers.
#[derive(Debug, Default, Clone)]
pub struct StackCut {
    labels: Vec<i32>,
    cell_point: Vec<u32>,
    horizontal: Vec<bool>,
    /// Per point: its top face's mark, and its candidate's.
    face: Vec<u32>,
    comp: Vec<u32>,
    /// Points of each cluster (flattened) in this round.
    order: Vec<u32>,
    start: Vec<u32>,
    fill: Vec<u32>,
    /// The face under test and its heights.
    face_pts: Vec<u32>,
    hs: Vec<f32>,
    queue: Vec<u32>,
    members: Vec<u32>,
    hull: Vec<[f32; 2]>,
    pts: Vec<[f32; 2]>,
}

/// Depth noise δ(z) at depth `z_mm`, mm (as the creases use it).
fn noise_at(cfg: &SeparationConfig, z_mm: f32) -> f32 {
    let zm = f64::from(z_mm) / 1000.0;
    (cfg.noise_mm * (1.0 + zm * zm)) as f32
}

/// The crease chord at point `h`, cells: s · (point spacing at h) ≈ `separation.baseline_mm` / 2.
fn chord_cells(input: &StackInput<'_>, cfg: &SeparationConfig, h: usize) -> i64 {
    let spacing = f64::from(input.z[h]) * f64::from(input.decimation) / input.focal_px;
    ((cfg.baseline_mm / (2.0 * spacing)).round() as i64).max(1)
}

/// 2-D cross product of (b − a) and (c − a).
fn cross2(a: [f32; 2], b: [f32; 2], c: [f32; 2]) -> f32 {
    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
}

/// Convex hull (Andrew's monotone chain), counter-clockwise, of `p` (sorted in place).
fn convex_hull(p: &mut [[f32; 2]], hull: &mut Vec<[f32; 2]>) {
    hull.clear();
    p.sort_unstable_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    if p.len() < 3 {
        hull.extend_from_slice(p);
        return;
    }
    for &q in p.iter() {
        while hull.len() >= 2 && cross2(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0 {
            hull.pop();
        }
        hull.push(q);
    }
    let lower = hull.len() + 1;
    for &q in p.iter().rev().skip(1) {
        while hull.len() >= lower && cross2(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0 {
            hull.pop();
        }
        hull.push(q);
    }
    hull.pop();
}

/// Whether `q` lies inside the counter-clockwise convex `hull` grown by `margin`: on the inner
/// side of every edge, each moved out by `margin` (for a hull of fewer than 3 points, within
/// `margin` of one of them).
fn inside_grown(hull: &[[f32; 2]], q: [f32; 2], margin: f32) -> bool {
    if hull.len() < 3 {
        return hull
            .iter()
            .any(|h| (h[0] - q[0]).powi(2) + (h[1] - q[1]).powi(2) <= margin * margin);
    }
    (0..hull.len()).all(|i| {
        let (a, b) = (hull[i], hull[(i + 1) % hull.len()]);
        let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2))
            .sqrt()
            .max(1e-6);
        cross2(a, b, q) / len >= -margin
    })
}

/// The points reached from `seed` over the 8-neighbour grid, in the same cluster, through points
/// not yet marked in `comp` that `keep` accepts (given the point they are reached from), into
/// `members`; each is marked `mark` in `comp`.
#[allow(clippy::too_many_arguments)]
fn flood(
    input: &StackInput<'_>,
    cell_point: &[u32],
    labels: &[i32],
    comp: &mut [u32],
    queue: &mut Vec<u32>,
    members: &mut Vec<u32>,
    seed: usize,
    mark: u32,
    keep: impl Fn(usize, usize) -> bool,
) {
    members.clear();
    queue.clear();
    comp[seed] = mark;
    queue.push(seed as u32);
    while let Some(b) = queue.pop() {
        let b = b as usize;
        members.push(b as u32);
        for (dc, dr) in [
            (1, 0),
            (-1, 0),
            (0, 1),
            (0, -1),
            (1, 1),
            (1, -1),
            (-1, 1),
            (-1, -1),
        ] {
            let Some(c) = neighbour(input, b, dc, dr) else {
                continue;
            };
            let o = cell_point[c];
            if o == EMPTY || comp[o as usize] != EMPTY {
                continue;
            }
            let o = o as usize;
            if labels[o] == labels[b] && keep(b, o) {
                comp[o] = mark;
                queue.push(o as u32);
            }
        }
    }
}

/// The cell `(dc, dr)` cells away from point `h`'s, if inside the grid.
fn neighbour(input: &StackInput<'_>, h: usize, dc: i64, dr: i64) -> Option<usize> {
    let c = input.cell[h];
    let (col, row) = (
        i64::from(c % input.cols) + dc,
        i64::from(c / input.cols) + dr,
    );
    if col < 0 || row < 0 || col >= i64::from(input.cols) || row >= i64::from(input.rows) {
        return None;
    }
    Some((row * i64::from(input.cols) + col) as usize)
}

impl StackCut {
    /// The labels after the cut (valid after [`StackCut::run`]).
    pub fn labels(&self) -> &[i32] {
        &self.labels
    }

    /// Cuts the stacks among the `k` clusters of `labels` (per residual point, [`NOISE`] for
    /// noise); returns the new cluster count.
    pub fn run(
        &mut self,
        input: &StackInput<'_>,
        labels: &[i32],
        k: usize,
        cfg: &SeparationConfig,
    ) -> usize {
        self.labels.clear();
        self.labels.extend_from_slice(labels);
        let n_cells = (input.cols * input.rows) as usize;
        self.cell_point.clear();
        self.cell_point.resize(n_cells, EMPTY);
        for (h, &c) in input.cell.iter().enumerate() {
            self.cell_point[c as usize] = h as u32;
        }
        let mut k = k;
        self.face.clear();
        self.face.resize(self.labels.len(), EMPTY);
        self.comp.clear();
        self.comp.resize(self.labels.len(), EMPTY);
        for _ in 0..MAX_ROUNDS {
            self.mark_horizontal(input, cfg);
            self.group(k);
            let before = k;
            for j in 0..before {
                if let Some(upper) = self.cut_one(input, cfg, j as i32, k as i32) {
                    debug_assert!(upper == k as i32);
                    k += 1;
                }
            }
            if k == before {
                break;
            }
        }
        k
    }

    /// The points of each of the `k` clusters, into `order` / `start`.
    fn group(&mut self, k: usize) {
        self.start.clear();
        self.start.resize(k + 1, 0);
        for &l in &self.labels {
            if l != NOISE {
                self.start[l as usize + 1] += 1;
            }
        }
        for j in 0..k {
            self.start[j + 1] += self.start[j];
        }
        self.order.clear();
        self.order.resize(self.start[k] as usize, 0);
        let mut fill = std::mem::take(&mut self.fill);
        fill.clear();
        fill.extend_from_slice(&self.start[..k]);
        for (h, &l) in self.labels.iter().enumerate() {
            if l != NOISE {
                self.order[fill[l as usize] as usize] = h as u32;
                fill[l as usize] += 1;
            }
        }
        self.fill = fill;
    }

    /// Step 1: the horizontal points of every cluster.
    fn mark_horizontal(&mut self, input: &StackInput<'_>, cfg: &SeparationConfig) {
        let n = self.labels.len();
        self.horizontal.clear();
        self.horizontal.resize(n, false);
        let cos_max = MAX_TILT_DEG.to_radians().cos() as f32;
        let foot = cfg.foot_mm as f32;
        for h in 0..n {
            let l = self.labels[h];
            if l == NOISE || input.height_mm[h] <= foot {
                continue;
            }
            let s = chord_cells(input, cfg, h);
            let mut p = [[0.0f32; 3]; 4];
            let mut ok = true;
            for (q, (dc, dr)) in p.iter_mut().zip([(s, 0), (-s, 0), (0, s), (0, -s)]) {
                match neighbour(input, h, dc, dr).map(|c| self.cell_point[c]) {
                    Some(o) if o != EMPTY && self.labels[o as usize] == l => {
                        let o = o as usize;
                        *q = [input.x[o], input.y[o], input.z[o]];
                    }
                    _ => {
                        ok = false;
                        break;
                    }
                }
            }
            if !ok {
                continue;
            }
            let u = [p[0][0] - p[1][0], p[0][1] - p[1][1], p[0][2] - p[1][2]];
            let v = [p[2][0] - p[3][0], p[2][1] - p[3][1], p[2][2] - p[3][2]];
            let nrm = [
                u[1] * v[2] - u[2] * v[1],
                u[2] * v[0] - u[0] * v[2],
                u[0] * v[1] - u[1] * v[0],
            ];
            let len = (nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2]).sqrt();
            let up = input.up;
            let dot = (nrm[0] * up[0] + nrm[1] * up[1] + nrm[2] * up[2]).abs();
            self.horizontal[h] = len > 0.0 && dot >= cos_max * len;
        }
    }

    /// Steps 2–4 for cluster `j`: the first top face with an object standing on it found, the
    /// object relabelled `new`. Returns `Some(new)` when a cut was made.
    fn cut_one(
        &mut self,
        input: &StackInput<'_>,
        cfg: &SeparationConfig,
        j: i32,
        new: i32,
    ) -> Option<i32> {
        let min_pts = cfg.min_segment_points.max(1);
        let (a, b) = (
            self.start[j as usize] as usize,
            self.start[j as usize + 1] as usize,
        );
        if b - a < 2 * min_pts {
            return None;
        }
        for i in a..b {
            self.face[self.order[i] as usize] = EMPTY;
        }
        let mut mark = 0u32;
        for i in a..b {
            let seed = self.order[i] as usize;
            if !self.horizontal[seed] || self.face[seed] != EMPTY {
                continue;
            }
            // Step 2: one top face.
            let (hgt, z, horiz) = (input.height_mm, input.z, &self.horizontal);
            flood(
                input,
                &self.cell_point,
                &self.labels,
                &mut self.face,
                &mut self.queue,
                &mut self.members,
                seed,
                mark,
                |b, o| horiz[o] && (hgt[o] - hgt[b]).abs() <= noise_at(cfg, z[b]),
            );
            mark += 1;
            if self.members.len() < min_pts {
                continue;
            }
            if let Some(upper) = self.stands_on_face(input, cfg, j) {
                for i in a..b {
                    let h = self.order[i] as usize;
                    if self.comp[h] == upper {
                        self.labels[h] = new;
                    }
                }
                return Some(new);
            }
        }
        None
    }

    /// Step 3–4 for the face in `self.members` (of cluster `j`): the component mark of the
    /// candidate standing on it, with the foot band between them already marked with it, if
    /// one stands on it and the rest of the cluster keeps enough points.
    fn stands_on_face(
        &mut self,
        input: &StackInput<'_>,
        cfg: &SeparationConfig,
        j: i32,
    ) -> Option<u32> {
        let mut face = std::mem::take(&mut self.face_pts);
        face.clear();
        face.extend_from_slice(&self.members);
        let r = self.stands_on(input, cfg, j, &face);
        self.face_pts = face;
        r
    }

    /// [`StackCut::stands_on_face`] of the face `face`.
    fn stands_on(
        &mut self,
        input: &StackInput<'_>,
        cfg: &SeparationConfig,
        j: i32,
        face: &[u32],
    ) -> Option<u32> {
        let (lo, hi) = (
            self.start[j as usize] as usize,
            self.start[j as usize + 1] as usize,
        );
        for i in lo..hi {
            self.comp[self.order[i] as usize] = EMPTY;
        }
        let min_pts = cfg.min_segment_points.max(1);
        let mut hs = std::mem::take(&mut self.hs);
        hs.clear();
        hs.extend(face.iter().map(|&h| input.height_mm[h as usize]));
        let mid = hs.len() / 2;
        let h_face = *hs.select_nth_unstable_by(mid, f32::total_cmp).1;
        self.hs = hs;
        if !self.is_open(input, cfg, j, face, h_face) {
            return None;
        }
        // The face's footprint on the support plane (two axes ⊥ up).
        let up = input.up;
        let e1 = {
            let a = if up[0].abs() < 0.9 {
                [1.0, 0.0, 0.0]
            } else {
                [0.0, 1.0, 0.0]
            };
            let d = a[0] * up[0] + a[1] * up[1] + a[2] * up[2];
            let v = [a[0] - d * up[0], a[1] - d * up[1], a[2] - d * up[2]];
            let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            [v[0] / l, v[1] / l, v[2] / l]
        };
        let e2 = [
            up[1] * e1[2] - up[2] * e1[1],
            up[2] * e1[0] - up[0] * e1[2],
            up[0] * e1[1] - up[1] * e1[0],
        ];
        let proj = |h: usize| {
            let p = [input.x[h], input.y[h], input.z[h]];
            [
                p[0] * e1[0] + p[1] * e1[1] + p[2] * e1[2],
                p[0] * e2[0] + p[1] * e2[1] + p[2] * e2[2],
            ]
        };
        self.pts.clear();
        self.pts.extend(face.iter().map(|&h| proj(h as usize)));
        let mut pts = std::mem::take(&mut self.pts);
        convex_hull(&mut pts, &mut self.hull);
        self.pts = pts;
        let face_box = self.image_box(input, face);
        let eps = input.epsilon_mm;
        let eps2 = eps * eps;
        let foot = cfg.foot_mm as f32;
        let above = |h: usize| input.height_mm[h] > h_face + 2.0 * noise_at(cfg, input.z[h]) + foot;
        let near = |a: usize, b: usize| {
            let d = [
                input.x[a] - input.x[b],
                input.y[a] - input.y[b],
                input.z[a] - input.z[b],
            ];
            d[0] * d[0] + d[1] * d[1] + d[2] * d[2] <= eps2
        };
        let cluster_size = hi - lo;
        let mut mark = 0u32;
        for i in lo..hi {
            let seed = self.order[i] as usize;
            if self.comp[seed] != EMPTY || !above(seed) {
                continue;
            }
            let cand = mark;
            mark += 1;
            flood(
                input,
                &self.cell_point,
                &self.labels,
                &mut self.comp,
                &mut self.queue,
                &mut self.members,
                seed,
                cand,
                |b, o| above(o) && near(b, o),
            );
            let m = self.members.len();
            if m < min_pts || cluster_size - m < min_pts {
                continue;
            }
            let over = self
                .members
                .iter()
                .filter(|&&h| inside_grown(&self.hull, proj(h as usize), eps))
                .count();
            if 2 * over <= m {
                continue;
            }
            let b = self.image_box(input, &self.members);
            let encloses = b[0] <= face_box[0]
                && b[1] <= face_box[1]
                && b[2] >= face_box[2]
                && b[3] >= face_box[3];
            if encloses {
                continue;
            }
            // Step 4: the foot band between face and candidate joins the candidate where it
            // touches it and lies over the face.
            self.queue.clear();
            self.queue.extend_from_slice(&self.members);
            while let Some(b) = self.queue.pop() {
                let b = b as usize;
                for (dc, dr) in [(1, 0), (-1, 0), (0, 1), (0, -1)] {
                    let Some(c) = neighbour(input, b, dc, dr) else {
                        continue;
                    };
                    let o = self.cell_point[c];
                    if o == EMPTY {
                        continue;
                    }
                    let o = o as usize;
                    if self.labels[o] == j
                        && self.comp[o] == EMPTY
                        && input.height_mm[o] > h_face + noise_at(cfg, input.z[o])
                        && near(b, o)
                    {
                        self.comp[o] = cand;
                        self.queue.push(o as u32);
                    }
                }
            }
            let taken = (lo..hi)
                .filter(|&i| self.comp[self.order[i] as usize] == cand)
                .count();
            if cluster_size - taken < min_pts {
                return None;
            }
            return Some(cand);
        }
        None
    }

    /// Whether the face in `face` (marked in `self.face`, height `h_face`) is open: at least
    /// [`MIN_OPEN_RIM`] of its rim's outside neighbours (4-neighbour grid) fall away from it —
    /// lower (in any cluster) or the support — as a top face's do over the object's sides
    /// (cells without depth count for neither). A floor with higher surfaces all round is a cavity's (a tray's, a box's
    /// inside), whichever clusters its walls are in.
    fn is_open(
        &self,
        input: &StackInput<'_>,
        cfg: &SeparationConfig,
        j: i32,
        face: &[u32],
        h_face: f32,
    ) -> bool {
        let mark = self.face[face[0] as usize];
        let (mut up, mut down) = (0usize, 0usize);
        for &b in face {
            let b = b as usize;
            let delta = noise_at(cfg, input.z[b]);
            let reach = 2 * chord_cells(input, cfg, b);
            for (dc, dr) in [(1, 0), (-1, 0), (0, 1), (0, -1)] {
                match self.rim_step(input, j, mark, b, (dc, dr), reach, h_face, delta) {
                    Some(true) => up += 1,
                    Some(false) => down += 1,
                    None => {}
                }
            }
        }
        down > 0 && down as f64 >= MIN_OPEN_RIM * (up + down) as f64
    }

    /// From face point `b` along `(dc, dr)`, the first point off the face's level (more than
    /// 2 `delta` from `h_face`), within `reach` cells: `Some(true)` when it is higher,
    /// `Some(false)` when it is lower or the support; `None` inside the face, at a cell without
    /// depth, or when the surface stays level (a floor running on beside the face).
    #[allow(clippy::too_many_arguments)]
    fn rim_step(
        &self,
        input: &StackInput<'_>,
        j: i32,
        mark: u32,
        b: usize,
        (dc, dr): (i64, i64),
        reach: i64,
        h_face: f32,
        delta: f32,
    ) -> Option<bool> {
        for k in 1..=reach {
            let c = neighbour(input, b, k * dc, k * dr)?;
            let o = self.cell_point[c];
            if o == EMPTY {
                return input.occupied[c].then_some(false);
            }
            let o = o as usize;
            if k == 1 && self.labels[o] == j && self.face[o] == mark {
                return None;
            }
            let dh = input.height_mm[o] - h_face;
            if dh.abs() > 2.0 * delta {
                return Some(dh > 0.0);
            }
        }
        None
    }

    /// Grid box (col0, row0, col1, row1) of points.
    fn image_box(&self, input: &StackInput<'_>, pts: &[u32]) -> [u32; 4] {
        let mut b = [u32::MAX, u32::MAX, 0, 0];
        for &h in pts {
            let c = input.cell[h as usize];
            let (col, row) = (c % input.cols, c / input.cols);
            b = [b[0].min(col), b[1].min(row), b[2].max(col), b[3].max(row)];
        }
        b
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Boxes as a height field: (x0, z0, x1, z1, top) mm; the table is at 0.
    type Boxes = [(f32, f32, f32, f32, f32)];

    /// A scene of boxes seen along (0, −sin 50°, cos 50°) by an orthographic camera, 4 mm per
    /// grid cell; everything above the table is one cluster.
    struct Scene {
        x: Vec<f32>,
        y: Vec<f32>,
        z: Vec<f32>,
        cell: Vec<u32>,
        height: Vec<f32>,
    }

    const COLS: u32 = 64;
    const ROWS: u32 = 64;

    fn scene(boxes: &Boxes) -> Scene {
        let field = |x: f32, z: f32| {
            boxes
                .iter()
                .filter(|b| x >= b.0 && x < b.2 && z >= b.1 && z < b.3)
                .map(|b| b.4)
                .fold(0.0f32, f32::max)
        };
        let th = 50f32.to_radians();
        let d = [0.0, -th.sin(), th.cos()];
        let ey = [0.0, -th.cos(), -th.sin()]; // image rows go down
        let centre = [60.0, 40.0, 60.0];
        let mut s = Scene {
            x: vec![],
            y: vec![],
            z: vec![],
            cell: vec![],
            height: vec![],
        };
        for r in 0..ROWS {
            for c in 0..COLS {
                let (u, v) = (4.0 * (c as f32 - 32.0), 4.0 * (r as f32 - 32.0));
                let o = [
                    centre[0] + u - 600.0 * d[0],
                    centre[1] + v * ey[1] - 600.0 * d[1],
                    centre[2] + v * ey[2] - 600.0 * d[2],
                ];
                let mut t = 0.0f32;
                while t < 1500.0 {
                    let p = [o[0] + t * d[0], o[1] + t * d[1], o[2] + t * d[2]];
                    let top = field(p[0], p[2]);
                    if p[1] <= top {
                        if top > 1.0 {
                            s.x.push(p[0]);
                            s.y.push(p[1]);
                            s.z.push(p[2] + 600.0);
                            s.cell.push(r * COLS + c);
                            s.height.push(p[1]);
                        }
                        break;
                    }
                    t += 0.25;
                }
            }
        }
        s
    }

    /// Clusters after the cut of the scene's one cluster, and the points of each.
    fn cut(s: &Scene, stacks: bool) -> Vec<usize> {
        let input = StackInput {
            x: &s.x,
            y: &s.y,
            z: &s.z,
            cell: &s.cell,
            cols: COLS,
            rows: ROWS,
            occupied: &[true; (COLS * ROWS) as usize],
            height_mm: &s.height,
            up: [0.0, 1.0, 0.0],
            // 4 mm per cell at ~600 mm.
            focal_px: 150.0,
            decimation: 1,
            epsilon_mm: 20.0,
        };
        let labels = vec![0; s.x.len()];
        if !stacks {
            return vec![labels.len()];
        }
        let mut st = StackCut::default();
        let k = st.run(&input, &labels, 1, &SeparationConfig::default());
        (0..k as i32)
            .map(|j| st.labels().iter().filter(|&&l| l == j).count())
            .collect()
    }

    #[test]
    fn a_box_standing_on_a_box_is_its_own_object() {
        // A 40 mm box 50 mm high on a 100 mm box 60 mm high.
        let s = scene(&[
            (10.0, 10.0, 110.0, 110.0, 60.0),
            (40.0, 40.0, 80.0, 80.0, 110.0),
        ]);
        let parts = cut(&s, true);
        assert_eq!(parts.len(), 2, "{parts:?}");
        assert!(parts.iter().all(|&p| p >= 20), "{parts:?}");
        assert_eq!(cut(&s, false).len(), 1);
    }

    #[test]
    fn a_taller_box_beside_a_lower_one_is_not_cut() {
        // The taller box rises from the table beside the lower one's top face, not from it.
        let s = scene(&[
            (10.0, 10.0, 70.0, 110.0, 60.0),
            (70.0, 10.0, 120.0, 110.0, 120.0),
        ]);
        assert_eq!(cut(&s, true).len(), 1);
    }

    #[test]
    fn a_single_box_and_a_cavity_stay_whole() {
        let s = scene(&[(20.0, 20.0, 100.0, 100.0, 80.0)]);
        assert_eq!(cut(&s, true).len(), 1);
        // A tray: a 40 mm floor inside walls up to 90 mm, 8 mm thick.
        let s = scene(&[
            (10.0, 10.0, 110.0, 110.0, 40.0),
            (10.0, 10.0, 18.0, 110.0, 90.0),
            (102.0, 10.0, 110.0, 110.0, 90.0),
            (10.0, 10.0, 110.0, 18.0, 90.0),
            (10.0, 102.0, 110.0, 110.0, 90.0),
        ]);
        assert_eq!(cut(&s, true).len(), 1);
    }

    #[test]
    fn the_hull_and_its_grown_inside() {
        let mut p = vec![
            [0.0, 0.0],
            [10.0, 0.0],
            [10.0, 10.0],
            [0.0, 10.0],
            [5.0, 5.0],
        ];
        let mut h = Vec::new();
        convex_hull(&mut p, &mut h);
        assert_eq!(h.len(), 4);
        assert!(inside_grown(&h, [5.0, 5.0], 0.0));
        assert!(!inside_grown(&h, [12.0, 5.0], 1.0));
        assert!(inside_grown(&h, [12.0, 5.0], 2.5));
        assert!(inside_grown(&[[0.0, 0.0]], [1.0, 1.0], 2.0));
    }
}
