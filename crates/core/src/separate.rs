//! Step 5b: object separation by surface geometry (not in the paper) — DBSCAN clusters of
//! touching or stacked objects split along their concave creases.
//!
//! DBSCAN joins everything ε-connected, so two objects that touch (a box against a box, a
//! cereal box standing on another) are one cluster. Where two convex objects meet, their
//! surfaces form a **concave crease** (a valley, seen from the camera): the top face of the lower
//! box meets the front face of the upper one, or the far object's face meets the near one's
//! silhouette. Convex surfaces (a box edge, a cylinder) and flat ones never do. This is the
//! convexity criterion of LCCP (Stein et al., CVPR 2014), applied on the organised point grid
//! of the decimated image instead of on supervoxels:
//!
//! 1. **Creases.** For every clustered point b and each of the four grid directions (row,
//!    column, both diagonals), the points a and c at `s` cells before and after it in the same
//!    cluster — `s` chosen so that s·(point spacing at b's depth) ≈ `separation.baseline_mm` —
//!    form a chord. b is on a concave crease when the chord's midpoint lies nearer the camera
//!    than b (along b's ray) by more than the depth noise δ(z) = `noise_mm` · (1 + (z / 1 m)²)
//!    and the fold angle between b→a and b→c (0° on a straight line) is at least
//!    `separation.concavity_deg`.
//! 2. **Segments.** Connected components of the cluster's non-crease points over the 8-neighbour
//!    grid (points within the DBSCAN ε in 3-D; one empty grid cell — missing depth — may be
//!    stepped over, a crease point may not).
//! 3. A cluster with fewer than two segments of at least `separation.min_segment_points` stays
//!    whole. Otherwise every other point of the cluster (crease points, small segments) joins
//!    the segment that reaches it first over the same grid (breadth first, all segments at
//!    once); points no segment reaches join the segment with the nearest centroid.
//! 4. **Merges back.** A segment that touches no other segment of its cluster (it was cut off by
//!    missing depth, not by a crease) rejoins the nearest one. A segment enclosed by another in
//!    the image (its grid box inside the other's) whose median height above the table is below
//!    the other's is a cavity — a bowl's or a mug's inside, concave all round — and rejoins it.
//!    An object standing on another is higher than it and stays apart.
//! 5. **Bands** (a second pass over the clusters of steps 1–4). A stereo camera smooths a depth
//!    edge into a ramp: where a bottle stands behind a mug, the ramp from the mug's rim to the
//!    bottle's face rises 12–17 mm per grid step, within ε, and DBSCAN joins the two; two
//!    objects side by side touch at their feet. b is on an **occlusion band** when along a grid
//!    direction its neighbours either side, one nearer and one farther, lie within
//!    `separation.occlusion_deg` of its viewing ray (a surface steeper than the sampling is
//!    set for), the points a crease chord away either side differ along the ray by at least
//!    `separation.occlusion_jump_mm`, and within two chords on both sides the surface is not
//!    that steep over a whole chord (the band lies between two surfaces; a face seen edge-on is
//!    steep throughout; missing depth or another cluster ends the search). Points lower than
//!    `separation.foot_mm` above the support plane are the **foot band**. Bands cut like creases
//!    (steps 2–4), but a split stands only between two parts of at least
//!    `separation.band_min_segment_mm2` (each point counting its grid spacing squared) that are
//!    not mostly band; every other part joins one neighbour, a large one before a small one, then
//!    the one it shares the longest boundary with (in rounds, until no small part is left beside
//!    another). A mug's handle in front of its body is cut off by a band and joins back; a lid's
//!    overhang is a steep step without a jump.
//!
//! Cost is linear in the number of clustered points (a few grid look-ups per point).
//! `separation.enabled = false` (the `paper` preset) keeps DBSCAN's clusters;
//! `separation.occlusion_deg = 0` with `separation.foot_mm = 0` skips step 5.

use crate::config::SeparationConfig;

const EMPTY: u32 = u32::MAX;
const UNASSIGNED: u32 = u32::MAX;

/// The four grid directions of the crease and band tests: row, column, both diagonals.
const DIRS: [(i64, i64); 4] = [(1, 0), (0, 1), (1, 1), (1, -1)];

/// The 8 grid neighbours of a cell.
const NEIGHBOURS: [(i64, i64); 8] = [
    (1, 0),
    (-1, 0),
    (0, 1),
    (0, -1),
    (1, 1),
    (-1, -1),
    (1, -1),
    (-1, 1),
];

/// The inputs of one frame's separation: the residual H_t's coordinates with their DBSCAN labels
/// and grid cells.
#[derive(Debug, Clone, Copy)]
pub struct SeparationInput<'a> {
    /// Coordinates of the residual points, mm.
    pub x: &'a [f32],
    /// y, mm.
    pub y: &'a [f32],
    /// z, mm.
    pub z: &'a [f32],
    /// Grid cell (decimation block) of each residual point, `row * cols + col`.
    pub cell: &'a [u32],
    /// Grid size in cells (columns, rows).
    pub cols: u32,
    /// Rows.
    pub rows: u32,
    /// Which cells hold any cloud point at all (residual or not): a cell without is missing depth.
    pub occupied: &'a [bool],
    /// Mean focal length, px, and the decimation (pixels per cell): spacing = z · d / f.
    pub focal_px: f64,
    /// Pixels per grid cell.
    pub decimation: u32,
    /// DBSCAN ε in effect, mm.
    pub epsilon_mm: f32,
    /// Height of each residual point above the support (the plane, or the support surface), mm.
    pub height_mm: &'a [f32],
}

impl SeparationInput<'_> {
    /// Point `h`.
    fn p(&self, h: usize) -> [f32; 3] {
        [self.x[h], self.y[h], self.z[h]]
    }

    /// `q − p` of points `p`, `q`.
    fn sub(&self, q: usize, p: usize) -> [f32; 3] {
        [
            self.x[q] - self.x[p],
            self.y[q] - self.y[p],
            self.z[q] - self.z[p],
        ]
    }

    /// Point spacing per mm of depth: spacing = z · d / f.
    fn spacing_per_mm(&self) -> f64 {
        self.decimation as f64 / self.focal_px
    }

    /// Grid cells of a crease chord's half at point `h`: s · (point spacing at h's depth) ≈
    /// `baseline_mm`, 1 to 16 cells.
    fn chord_cells(&self, h: usize, baseline_mm: f64) -> i64 {
        let spacing_mm = f64::from(self.z[h]) * self.spacing_per_mm();
        ((baseline_mm / spacing_mm).round() as i64).clamp(1, 16)
    }

    /// The unit viewing ray of point `h`.
    fn ray(&self, h: usize) -> [f32; 3] {
        let [bx, by, bz] = self.p(h);
        let inv_r = 1.0 / (bx * bx + by * by + bz * bz).sqrt();
        [bx * inv_r, by * inv_r, bz * inv_r]
    }

    /// Height of point `h` above the support, mm.
    fn height(&self, h: usize) -> f32 {
        self.height_mm[h]
    }

    /// Whether points `a` and `b` are within the DBSCAN ε of each other.
    fn close(&self, a: usize, b: usize) -> bool {
        let eps2 = self.epsilon_mm * self.epsilon_mm;
        let [dx, dy, dz] = self.sub(a, b);
        dx * dx + dy * dy + dz * dz <= eps2
    }
}

fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The decimation grid of a pass: the clustered point in each cell (or [`EMPTY`]), with the
/// point labels it is read with.
#[derive(Clone, Copy)]
struct CellGrid<'a> {
    input: &'a SeparationInput<'a>,
    cell_point: &'a [u32],
    labels: &'a [i32],
    cols: i64,
    rows: i64,
}

impl<'a> CellGrid<'a> {
    fn new(input: &'a SeparationInput<'a>, cell_point: &'a [u32], labels: &'a [i32]) -> Self {
        Self {
            input,
            cell_point,
            labels,
            cols: i64::from(input.cols),
            rows: i64::from(input.rows),
        }
    }

    /// The clustered point in cell (cx, cy), [`EMPTY`] for none or outside the grid.
    fn at(&self, cx: i64, cy: i64) -> u32 {
        if cx < 0 || cy < 0 || cx >= self.cols || cy >= self.rows {
            EMPTY
        } else {
            self.cell_point[(cy * self.cols + cx) as usize]
        }
    }

    /// The cell (column, row) of point `h`.
    fn cell_of(&self, h: usize) -> (i64, i64) {
        let c0 = i64::from(self.input.cell[h]);
        (c0 % self.cols, c0 / self.cols)
    }

    /// The point in cell (cx, cy) when it is in cluster `l`.
    fn in_cluster(&self, cx: i64, cy: i64, l: i32) -> Option<usize> {
        let q = self.at(cx, cy);
        (q != EMPTY && self.labels[q as usize] == l).then_some(q as usize)
    }

    /// Grid neighbours of point h: the 8 adjacent cells and, across one empty cell (no depth),
    /// the cell beyond it; [`EMPTY`] where there is none.
    fn neighbours(&self, h: usize, out: &mut [u32; 8]) {
        let (cx, cy) = self.cell_of(h);
        for (j, (dx, dy)) in NEIGHBOURS.iter().enumerate() {
            let (nx, ny) = (cx + dx, cy + dy);
            let mut q = self.at(nx, ny);
            if q == EMPTY
                && nx >= 0
                && ny >= 0
                && nx < self.cols
                && ny < self.rows
                && !self.input.occupied[(ny * self.cols + nx) as usize]
            {
                q = self.at(nx + dx, ny + dy);
            }
            out[j] = q;
        }
    }
}

/// Step 1's test at one point: whether clustered point `h` lies on a concave crease — along
/// some grid direction the chord between the points `s` cells before and after it (in its
/// cluster) passes in front of it by more than the depth noise δ(z) = `noise_mm` · (1 + (z /
/// 1 m)²) and folds by at least `concavity_deg` (`cos_fold` = cos(180° − concavity_deg)).
fn is_crease(g: &CellGrid<'_>, h: usize, cfg: &SeparationConfig, cos_fold: f32) -> bool {
    let input = g.input;
    let l = g.labels[h];
    let s = input.chord_cells(h, cfg.baseline_mm);
    let zm = f64::from(input.z[h]) / 1000.0;
    let noise = (cfg.noise_mm * (1.0 + zm * zm)) as f32;
    let (cx, cy) = g.cell_of(h);
    let ray = input.ray(h);
    for (dx, dy) in DIRS {
        let (Some(a), Some(c)) = (
            g.in_cluster(cx - s * dx, cy - s * dy, l),
            g.in_cluster(cx + s * dx, cy + s * dy, l),
        ) else {
            continue;
        };
        let va = input.sub(a, h);
        let vc = input.sub(c, h);
        // Midpoint minus b, along the ray: negative = the chord passes in front of b.
        let along =
            0.5 * ((va[0] + vc[0]) * ray[0] + (va[1] + vc[1]) * ray[1] + (va[2] + vc[2]) * ray[2]);
        if along > -noise {
            continue;
        }
        let na = dot(va, va).sqrt();
        let nc = dot(vc, vc).sqrt();
        let cos = dot(va, vc) / (na * nc).max(1e-6);
        if cos >= cos_fold {
            return true;
        }
    }
    false
}

/// Step 1: the concave creases of every clustered point (`crease`, one flag per point).
fn mark_creases(g: &CellGrid<'_>, cfg: &SeparationConfig, crease: &mut [bool]) {
    let cos_fold = (std::f64::consts::PI - cfg.concavity_deg.to_radians()).cos() as f32;
    for (h, c) in crease.iter_mut().enumerate() {
        if g.labels[h] >= 0 && is_crease(g, h, cfg, cos_fold) {
            *c = true;
        }
    }
}

/// `separation.dilate`: every crease widened by one grid cell (8-neighbours in the same
/// cluster), so that the cut also closes where the valley bends round an object's corner.
/// `dilated` is scratch; `crease` holds the result.
fn dilate_creases(g: &CellGrid<'_>, crease: &mut Vec<bool>, dilated: &mut Vec<bool>) {
    dilated.clear();
    dilated.extend_from_slice(crease);
    for h in 0..crease.len() {
        if !crease[h] {
            continue;
        }
        let (cx, cy) = g.cell_of(h);
        for dy in -1..=1 {
            for dx in -1..=1 {
                let q = g.at(cx + dx, cy + dy);
                if q != EMPTY && g.labels[q as usize] == g.labels[h] {
                    dilated[q as usize] = true;
                }
            }
        }
    }
    std::mem::swap(crease, dilated);
}

/// Whether point `h` lies on a surface within `occlusion_deg` of its viewing ray along
/// (dx, dy): its neighbours either side, one nearer and one farther, both within that angle
/// (`cos2_occ` = cos²) of the ray.
fn steep_at(g: &CellGrid<'_>, h: usize, ray: [f32; 3], dir: (i64, i64), cos2_occ: f32) -> bool {
    let input = g.input;
    let (cx, cy) = g.cell_of(h);
    let l = g.labels[h];
    let (dx, dy) = dir;
    let (Some(a), Some(c)) = (
        g.in_cluster(cx - dx, cy - dy, l),
        g.in_cluster(cx + dx, cy + dy, l),
    ) else {
        return false;
    };
    let va = input.sub(a, h);
    let vc = input.sub(c, h);
    let ra = dot(va, ray);
    let rc = dot(vc, ray);
    let na2 = dot(va, va);
    let nc2 = dot(vc, vc);
    ra * rc < 0.0 && ra * ra >= cos2_occ * na2 && rc * rc >= cos2_occ * nc2
}

/// Whether, within 2s cells of point `h` along (dx, dy), a surface is not steep over a whole
/// chord (s cells on): the edge at `h` lies before another surface. Missing depth or another
/// cluster ends the search.
fn surface_beyond(
    g: &CellGrid<'_>,
    h: usize,
    ray: [f32; 3],
    dir: (i64, i64),
    s: i64,
    cos_occ: f32,
) -> bool {
    let input = g.input;
    let (cx, cy) = g.cell_of(h);
    let l = g.labels[h];
    let (dx, dy) = dir;
    for t in 1..=2 * s {
        let (Some(q), Some(r)) = (
            g.in_cluster(cx + t * dx, cy + t * dy, l),
            g.in_cluster(cx + (t + s) * dx, cy + (t + s) * dy, l),
        ) else {
            return false;
        };
        let v = input.sub(r, q);
        let along = dot(v, ray);
        let norm = dot(v, v).sqrt();
        if along.abs() < cos_occ * norm {
            return true;
        }
    }
    false
}

/// Step 5's occlusion test at one point: along some grid direction `h` is steep
/// ([`steep_at`]), the points a crease chord away either side differ along the ray by at least
/// `occlusion_jump_mm`, and there is a surface beyond on both sides ([`surface_beyond`]).
fn on_occlusion_band(g: &CellGrid<'_>, h: usize, cfg: &SeparationConfig) -> bool {
    let input = g.input;
    let cos_occ = cfg.occlusion_deg.to_radians().cos() as f32;
    let cos2_occ = cos_occ * cos_occ;
    let l = g.labels[h];
    let (cx, cy) = g.cell_of(h);
    let s = input.chord_cells(h, cfg.baseline_mm);
    let ray = input.ray(h);
    for (dx, dy) in DIRS {
        if !steep_at(g, h, ray, (dx, dy), cos2_occ) {
            continue;
        }
        // The depth edge: the surfaces s cells either side differ by a jump.
        let (Some(a), Some(c)) = (
            g.in_cluster(cx - s * dx, cy - s * dy, l),
            g.in_cluster(cx + s * dx, cy + s * dy, l),
        ) else {
            continue;
        };
        let jump = dot(input.sub(a, c), ray);
        if f64::from(jump.abs()) < cfg.occlusion_jump_mm {
            continue;
        }
        if surface_beyond(g, h, ray, (dx, dy), s, cos_occ)
            && surface_beyond(g, h, ray, (-dx, -dy), s, cos_occ)
        {
            return true;
        }
    }
    false
}

/// Step 5's bands (the second pass): points lower than `foot_mm` above the support plane (the
/// foot band) and points on an occlusion band ([`on_occlusion_band`]) are cut like creases.
fn mark_bands(g: &CellGrid<'_>, cfg: &SeparationConfig, crease: &mut [bool]) {
    for h in 0..crease.len() {
        if g.labels[h] < 0 || crease[h] {
            continue;
        }
        if cfg.foot_mm > 0.0 && g.input.height(h) < cfg.foot_mm as f32 {
            crease[h] = true;
            continue;
        }
        if cfg.occlusion_deg <= 0.0 {
            continue;
        }
        if on_occlusion_band(g, h, cfg) {
            crease[h] = true;
        }
    }
}

/// Union-find root of `a` (path halving).
fn find(p: &mut [u32], mut a: u32) -> u32 {
    while p[a as usize] != a {
        p[a as usize] = p[p[a as usize] as usize];
        a = p[a as usize];
    }
    a
}

/// Joins the sets of `a` and `b` (the lower root stays the root); whether they were apart.
fn union(p: &mut [u32], a: u32, b: u32) -> bool {
    let (ra, rb) = (find(p, a), find(p, b));
    if ra != rb {
        p[ra.max(rb) as usize] = ra.min(rb);
    }
    ra != rb
}

/// Whether grid box `inner` (`[c_min, r_min, c_max, r_max]`) lies inside `outer`.
fn inside(inner: &[u32; 4], outer: &[u32; 4]) -> bool {
    inner[0] >= outer[0] && inner[1] >= outer[1] && inner[2] <= outer[2] && inner[3] <= outer[3]
}

/// The segments of a pass and what steps 3–4 know of each.
#[derive(Debug, Default, Clone)]
struct Segments {
    /// Segment of each point ([`UNASSIGNED`]: crease point, or not yet reached).
    of_point: Vec<u32>,
    /// Per segment: its DBSCAN (or first-pass) cluster, its size when found (step 2).
    cluster: Vec<u32>,
    size: Vec<u32>,
    /// Per segment after growing back (step 3): points, coordinate sums, grid box, area (mm²,
    /// each point its spacing squared), band points.
    count: Vec<u32>,
    sum: Vec<[f64; 3]>,
    grid_box: Vec<[u32; 4]>,
    area_mm2: Vec<f64>,
    band: Vec<u32>,
    /// Median height above the plane (step 4), with its scratch.
    height: Vec<f32>,
    heights: Vec<f32>,
    height_start: Vec<u32>,
    fill: Vec<u32>,
    /// Large segments per cluster (step 3): a cluster with two or more splits.
    large_per_cluster: Vec<u32>,
}

impl Segments {
    fn len(&self) -> usize {
        self.cluster.len()
    }

    /// Whether cluster `l` (≥ 0) has at least two large segments.
    fn split(&self, l: i32) -> bool {
        l >= 0 && self.large_per_cluster[l as usize] >= 2
    }

    fn centroid(&self, s: usize) -> [f64; 3] {
        let c = f64::from(self.count[s].max(1));
        [self.sum[s][0] / c, self.sum[s][1] / c, self.sum[s][2] / c]
    }

    /// The segment of cluster `l` (other than `skip`) whose centroid is nearest `p`.
    fn nearest(&self, l: u32, p: [f64; 3], skip: usize) -> u32 {
        let mut best = (f64::INFINITY, UNASSIGNED);
        for s in 0..self.len() {
            if s == skip || self.cluster[s] != l || self.count[s] == 0 {
                continue;
            }
            let c = self.centroid(s);
            let d = (c[0] - p[0]).powi(2) + (c[1] - p[1]).powi(2) + (c[2] - p[2]).powi(2);
            if d < best.0 {
                best = (d, s as u32);
            }
        }
        best.1
    }

    /// Step 2: connected components of the non-crease points of each cluster over the grid
    /// ([`CellGrid::neighbours`], points within ε), depth first from each point in index order.
    fn build(&mut self, g: &CellGrid<'_>, crease: &[bool], stack: &mut Vec<u32>) {
        let labels = g.labels;
        let n = labels.len();
        self.of_point.clear();
        self.of_point.resize(n, UNASSIGNED);
        self.cluster.clear();
        self.size.clear();
        let mut nb = [EMPTY; 8];
        for h0 in 0..n {
            if labels[h0] < 0 || crease[h0] || self.of_point[h0] != UNASSIGNED {
                continue;
            }
            let s = self.cluster.len() as u32;
            self.cluster.push(labels[h0] as u32);
            let mut size = 1u32;
            self.of_point[h0] = s;
            stack.clear();
            stack.push(h0 as u32);
            while let Some(q) = stack.pop() {
                let q = q as usize;
                g.neighbours(q, &mut nb);
                for &b in &nb {
                    if b == EMPTY {
                        continue;
                    }
                    let b = b as usize;
                    if labels[b] == labels[q]
                        && !crease[b]
                        && self.of_point[b] == UNASSIGNED
                        && g.input.close(q, b)
                    {
                        self.of_point[b] = s;
                        size += 1;
                        stack.push(b as u32);
                    }
                }
            }
            self.size.push(size);
        }
    }

    /// Step 3: counts the segments of at least `min_seg` points per cluster (`k` clusters);
    /// whether any cluster has two or more (and so splits).
    fn count_large(&mut self, k: usize, min_seg: u32) -> bool {
        self.large_per_cluster.clear();
        self.large_per_cluster.resize(k, 0);
        for (s, &c) in self.cluster.iter().enumerate() {
            if self.size[s] >= min_seg {
                self.large_per_cluster[c as usize] += 1;
            }
        }
        self.large_per_cluster.iter().any(|&m| m >= 2)
    }

    /// Step 3: in the clusters that split, every point not in a large segment (crease points,
    /// small segments) joins the segment that reaches it first over the grid, breadth first
    /// from every large segment at once. (`queue` and `next` swap each step: both get room for
    /// every point, so that neither grows in a later frame.)
    fn grow_back(
        &mut self,
        g: &CellGrid<'_>,
        min_seg: u32,
        queue: &mut Vec<u32>,
        next: &mut Vec<u32>,
    ) {
        let labels = g.labels;
        let n = labels.len();
        for h in 0..n {
            if !self.split(labels[h]) {
                continue;
            }
            let s = self.of_point[h];
            if s == UNASSIGNED || self.size[s as usize] < min_seg {
                self.of_point[h] = UNASSIGNED;
            }
        }
        queue.clear();
        next.clear();
        queue.reserve(n);
        next.reserve(n);
        for h in 0..n {
            if self.split(labels[h]) && self.of_point[h] != UNASSIGNED {
                queue.push(h as u32);
            }
        }
        let mut nb = [EMPTY; 8];
        while !queue.is_empty() {
            next.clear();
            for &q in queue.iter() {
                let q = q as usize;
                g.neighbours(q, &mut nb);
                for &b in &nb {
                    if b == EMPTY {
                        continue;
                    }
                    let b = b as usize;
                    if labels[b] == labels[q]
                        && self.of_point[b] == UNASSIGNED
                        && g.input.close(q, b)
                    {
                        self.of_point[b] = self.of_point[q];
                        next.push(b as u32);
                    }
                }
            }
            std::mem::swap(queue, next);
        }
    }

    /// Points, sums, grid boxes, areas and band points of the segments of the clusters that
    /// split (after [`Segments::grow_back`]).
    fn tally(&mut self, g: &CellGrid<'_>, crease: &[bool]) {
        let input = g.input;
        let m = self.len();
        self.sum.clear();
        self.sum.resize(m, [0.0; 3]);
        self.grid_box.clear();
        self.grid_box.resize(m, [u32::MAX, u32::MAX, 0, 0]);
        self.area_mm2.clear();
        self.area_mm2.resize(m, 0.0);
        self.band.clear();
        self.band.resize(m, 0);
        self.count.clear();
        self.count.resize(m, 0);
        let spacing_per_mm = input.spacing_per_mm();
        for h in 0..g.labels.len() {
            let s = self.of_point[h];
            if !self.split(g.labels[h]) || s == UNASSIGNED {
                continue;
            }
            let s = s as usize;
            let e = &mut self.sum[s];
            e[0] += f64::from(input.x[h]);
            e[1] += f64::from(input.y[h]);
            e[2] += f64::from(input.z[h]);
            self.count[s] += 1;
            self.area_mm2[s] += (f64::from(input.z[h]) * spacing_per_mm).powi(2);
            self.band[s] += u32::from(crease[h]);
            let c = input.cell[h];
            let (cx, cy) = (c % input.cols, c / input.cols);
            let b = &mut self.grid_box[s];
            b[0] = b[0].min(cx);
            b[1] = b[1].min(cy);
            b[2] = b[2].max(cx);
            b[3] = b[3].max(cy);
        }
    }

    /// Step 3: points of a splitting cluster that no segment reached join the segment with the
    /// nearest centroid.
    fn assign_unreached(&mut self, g: &CellGrid<'_>) {
        for h in 0..g.labels.len() {
            let l = g.labels[h];
            if self.split(l) && self.of_point[h] == UNASSIGNED {
                let p = g.input.p(h).map(f64::from);
                self.of_point[h] = self.nearest(l as u32, p, usize::MAX);
            }
        }
    }

    /// Step 4: the median height above the plane of every segment with points (one pass over
    /// the points, grouped by segment).
    fn median_heights(&mut self, g: &CellGrid<'_>) {
        let m = self.len();
        self.height.clear();
        self.height.resize(m, 0.0);
        self.height_start.clear();
        self.height_start.resize(m + 1, 0);
        let n = g.labels.len();
        let in_large = |seg: &Self, h: usize| {
            let sg = seg.of_point[h];
            (g.labels[h] >= 0 && sg != UNASSIGNED && seg.count[sg as usize] > 0)
                .then_some(sg as usize)
        };
        for h in 0..n {
            if let Some(sg) = in_large(self, h) {
                self.height_start[sg + 1] += 1;
            }
        }
        for sg in 0..m {
            self.height_start[sg + 1] += self.height_start[sg];
        }
        self.heights.clear();
        self.heights.resize(self.height_start[m] as usize, 0.0);
        self.fill.clear();
        self.fill.extend_from_slice(&self.height_start[..m]);
        for h in 0..n {
            if let Some(sg) = in_large(self, h) {
                self.heights[self.fill[sg] as usize] = g.input.height(h);
                self.fill[sg] += 1;
            }
        }
        for sg in 0..m {
            let (a, b) = (
                self.height_start[sg] as usize,
                self.height_start[sg + 1] as usize,
            );
            if a == b {
                continue;
            }
            let part = &mut self.heights[a..b];
            let mid = part.len() / 2;
            let (_, med, _) = part.select_nth_unstable_by(mid, |p, q| p.total_cmp(q));
            self.height[sg] = *med;
        }
    }
}

/// Step 4's merges: which segments join (a union-find over the segments) and the boundaries
/// they are judged on.
#[derive(Debug, Default, Clone)]
struct Merges {
    /// Union-find parent of each segment.
    parent: Vec<u32>,
    /// Every boundary link between two segments (grid neighbours within ε), sorted; `touch`
    /// the distinct pairs.
    links: Vec<(u32, u32)>,
    touch: Vec<(u32, u32)>,
    // Scratch of the band merges, per root.
    root_area: Vec<f64>,
    root_band: Vec<(u32, u32)>,
    root_links: Vec<(u32, u32, u32)>,
    best: Vec<(u32, u32, u32)>,
}

impl Merges {
    /// The boundary links between the segments of the splitting clusters, and the touching
    /// pairs; every segment its own set.
    fn link(&mut self, g: &CellGrid<'_>, segs: &Segments) {
        self.links.clear();
        let mut nb = [EMPTY; 8];
        for h in 0..g.labels.len() {
            let l = g.labels[h];
            if !segs.split(l) {
                continue;
            }
            g.neighbours(h, &mut nb);
            for &b in &nb {
                if b == EMPTY {
                    continue;
                }
                let b = b as usize;
                let (sa, sb) = (segs.of_point[h], segs.of_point[b]);
                if g.labels[b] == l && sa != sb && g.input.close(h, b) {
                    self.links.push((sa.min(sb), sa.max(sb)));
                }
            }
        }
        self.links.sort_unstable();
        self.touch.clear();
        self.touch.extend_from_slice(&self.links);
        self.touch.dedup();
        self.parent.clear();
        self.parent.extend(0..segs.len() as u32);
    }

    /// A segment enclosed by another in the image (its grid box inside the other's) whose
    /// median height above the table is below the other's is a cavity (a bowl's or a mug's
    /// inside) and rejoins it.
    fn cavities(&mut self, segs: &Segments) {
        for &(a, b) in &self.touch {
            let (a, b) = (a as usize, b as usize);
            let (ba, bb) = (&segs.grid_box[a], &segs.grid_box[b]);
            let cavity = (inside(ba, bb) && segs.height[a] < segs.height[b])
                || (inside(bb, ba) && segs.height[b] < segs.height[a]);
            if cavity {
                union(&mut self.parent, a as u32, b as u32);
            }
        }
    }

    /// The second pass's rule: a split the bands make stands only between two large parts
    /// (at least `band_min_segment_mm2`), neither of them mostly band. In rounds over the
    /// merged parts (union-find roots), until none is left small beside another part, every
    /// small part joins one neighbour — only one, so that a small part never bridges two large
    /// ones —, a large one before a small one, then the one it shares the longest boundary with.
    fn small_parts(&mut self, segs: &Segments, min_area_mm2: f64) {
        let m = segs.len();
        for _round in 0..4 {
            self.root_area.clear();
            self.root_area.resize(m, 0.0);
            self.root_band.clear();
            self.root_band.resize(m, (0, 0));
            for sg in 0..m {
                if segs.count[sg] > 0 {
                    let r = find(&mut self.parent, sg as u32) as usize;
                    self.root_area[r] += segs.area_mm2[sg];
                    self.root_band[r].0 += segs.band[sg];
                    self.root_band[r].1 += segs.count[sg];
                }
            }
            let (root_area, root_band) = (&self.root_area, &self.root_band);
            let small = |r: u32| {
                let r = r as usize;
                root_area[r] < min_area_mm2 || 2 * root_band[r].0 >= root_band[r].1
            };
            // Boundary links between roots.
            self.root_links.clear();
            for run in self.links.chunk_by(|p, q| p == q) {
                let (ra, rb) = (
                    find(&mut self.parent, run[0].0),
                    find(&mut self.parent, run[0].1),
                );
                if ra != rb {
                    self.root_links
                        .push((ra.min(rb), ra.max(rb), run.len() as u32));
                }
            }
            self.root_links.sort_unstable();
            self.best.clear();
            self.best.resize(m, (0, 0, UNASSIGNED));
            for run in self.root_links.chunk_by(|p, q| (p.0, p.1) == (q.0, q.1)) {
                let (ra, rb) = (run[0].0, run[0].1);
                let total: u32 = run.iter().map(|l| l.2).sum();
                for (r, t) in [(ra, rb), (rb, ra)] {
                    let key = (u32::from(!small(t)), total);
                    let best = &mut self.best[r as usize];
                    if small(r) && key > (best.0, best.1) {
                        *best = (key.0, key.1, t);
                    }
                }
            }
            let mut merged = false;
            for r in 0..m {
                let t = self.best[r].2;
                if t != UNASSIGNED {
                    merged |= union(&mut self.parent, r as u32, t);
                }
            }
            if !merged {
                break;
            }
        }
    }

    /// A segment that touches no other segment of its cluster (cut off by missing depth, not
    /// by a crease) rejoins the nearest one.
    fn isolated(&mut self, segs: &Segments) {
        for s in 0..segs.len() {
            let l = segs.cluster[s];
            if segs.count[s] == 0 || segs.large_per_cluster[l as usize] < 2 {
                continue;
            }
            let touches = self
                .touch
                .iter()
                .any(|&(a, b)| a as usize == s || b as usize == s);
            if !touches {
                let t = segs.nearest(l, segs.centroid(s), s);
                if t != UNASSIGNED {
                    union(&mut self.parent, s as u32, t);
                }
            }
        }
    }
}

/// Separation with reusable buffers.
#[derive(Debug, Default, Clone)]
pub struct Separator {
    cell_point: Vec<u32>,
    crease: Vec<bool>,
    dilated: Vec<bool>,
    queue: Vec<u32>,
    next: Vec<u32>,
    labels: Vec<i32>,
    segs: Segments,
    merges: Merges,
    seg_final: Vec<u32>,
    first: Vec<i32>,
    final_of: Vec<u32>,
    split: Vec<bool>,
    per_cluster_count: Vec<u32>,
    /// Number of crease and band points of the last frame (a point cut in both passes counts
    /// twice).
    pub crease_points: usize,
    /// Number of DBSCAN clusters split in the last frame.
    pub clusters_split: usize,
}

impl Separator {
    /// The labels after separation (same length as the input; `NOISE` stays noise), valid after
    /// [`Separator::run`].
    pub fn labels(&self) -> &[i32] {
        &self.labels
    }

    /// Splits the DBSCAN `labels` (K clusters) of `input`; returns the new cluster count. Cluster
    /// ids are renumbered 0, 1, … in order of each cluster's lowest point index.
    pub fn run(
        &mut self,
        input: &SeparationInput<'_>,
        labels: &[i32],
        k: usize,
        cfg: &SeparationConfig,
    ) -> usize {
        let k1 = self.pass(input, labels, k, cfg, false);
        if cfg.occlusion_deg <= 0.0 && cfg.foot_mm <= 0.0 {
            return k1;
        }
        // Second pass: the bands split the first pass's clusters further.
        let creases = self.crease_points;
        let mut first = std::mem::take(&mut self.first);
        first.clear();
        first.extend_from_slice(&self.labels);
        let k2 = self.pass(input, &first, k1, cfg, true);
        self.first = first;
        self.crease_points += creases;
        self.count_split_clusters(labels, k);
        k2
    }

    /// `clusters_split`: the DBSCAN clusters (`labels`, `k`) that ended in more than one cluster.
    fn count_split_clusters(&mut self, labels: &[i32], k: usize) {
        self.final_of.clear();
        self.final_of.resize(k, UNASSIGNED);
        self.split.clear();
        self.split.resize(k, false);
        for (&l, &f) in labels.iter().zip(&self.labels) {
            if l >= 0 {
                let seen = &mut self.final_of[l as usize];
                if *seen == UNASSIGNED {
                    *seen = f as u32;
                } else if *seen != f as u32 {
                    self.split[l as usize] = true;
                }
            }
        }
        self.clusters_split = self.split.iter().filter(|&&c| c).count();
    }

    /// The clustered point of each grid cell (the second pass clusters the same points as the
    /// first: its grid is the first's).
    fn index_cells(&mut self, input: &SeparationInput<'_>, labels: &[i32]) {
        self.cell_point.clear();
        self.cell_point
            .resize(input.cols as usize * input.rows as usize, EMPTY);
        for (h, &l) in labels.iter().enumerate() {
            if l >= 0 {
                self.cell_point[input.cell[h] as usize] = h as u32;
            }
        }
    }

    /// One pass of separation: with `bands` false the concave creases cut (steps 1–4), with
    /// `bands` true the occlusion and foot bands, whose splits stand only between large parts.
    fn pass(
        &mut self,
        input: &SeparationInput<'_>,
        labels: &[i32],
        k: usize,
        cfg: &SeparationConfig,
        bands: bool,
    ) -> usize {
        let n = labels.len();
        self.labels.clear();
        self.labels.extend_from_slice(labels);
        self.crease_points = 0;
        self.clusters_split = 0;
        if k == 0 || n == 0 {
            return k;
        }
        if !bands {
            self.index_cells(input, labels);
        }
        let g = CellGrid::new(input, &self.cell_point, labels);
        self.crease.clear();
        self.crease.resize(n, false);
        if bands {
            mark_bands(&g, cfg, &mut self.crease);
        } else {
            mark_creases(&g, cfg, &mut self.crease);
            if cfg.dilate {
                dilate_creases(&g, &mut self.crease, &mut self.dilated);
            }
        }
        self.crease_points = self.crease.iter().filter(|&&c| c).count();
        if self.crease_points == 0 {
            return k;
        }
        // 2. Segments; 3. clusters with at least two large segments split, the rest stay whole.
        self.segs.build(&g, &self.crease, &mut self.queue);
        let min_seg = cfg.min_segment_points as u32;
        if !self.segs.count_large(k, min_seg) {
            return k;
        }
        self.segs
            .grow_back(&g, min_seg, &mut self.queue, &mut self.next);
        self.segs.tally(&g, &self.crease);
        self.segs.assign_unreached(&g);
        // 4. Merges back.
        self.merges.link(&g, &self.segs);
        self.segs.median_heights(&g);
        self.merges.cavities(&self.segs);
        if bands {
            self.merges
                .small_parts(&self.segs, cfg.band_min_segment_mm2);
        }
        self.merges.isolated(&self.segs);
        self.relabel(labels, k)
    }

    /// The new labels: unsplit clusters keep one id, split ones one per merged segment; ids in
    /// order of the lowest point index. Returns the cluster count.
    fn relabel(&mut self, labels: &[i32], k: usize) -> usize {
        let m = self.segs.len();
        self.seg_final.clear();
        self.seg_final.resize(m + k, UNASSIGNED);
        let mut next_id = 0u32;
        self.per_cluster_count.clear();
        self.per_cluster_count.resize(k, 0);
        for (h, &l) in labels.iter().enumerate() {
            if l < 0 {
                continue;
            }
            let key = if self.segs.split(l) {
                find(&mut self.merges.parent, self.segs.of_point[h]) as usize
            } else {
                m + l as usize
            };
            if self.seg_final[key] == UNASSIGNED {
                self.seg_final[key] = next_id;
                next_id += 1;
                self.per_cluster_count[l as usize] += 1;
            }
            self.labels[h] = self.seg_final[key] as i32;
        }
        self.clusters_split = self.per_cluster_count.iter().filter(|&&c| c > 1).count();
        next_id as usize
    }
}

/// Each step on small hand-made grids (one point per cell, seen from a camera looking along +z:
/// focal 100 px, decimation 1, so a cell spans z / 100 mm and a 20 mm chord 4 cells at 500 mm).
#[cfg(test)]
mod steps {
    use super::*;

    /// A grid of `cols` × `rows` cells; `f(col, row)` gives a cell's depth (mm) and label, or
    /// `None` for missing depth.
    struct Surface {
        x: Vec<f32>,
        y: Vec<f32>,
        z: Vec<f32>,
        cell: Vec<u32>,
        occupied: Vec<bool>,
        labels: Vec<i32>,
        cols: u32,
        rows: u32,
        cell_point: Vec<u32>,
        height: Vec<f32>,
    }

    fn surface(cols: u32, rows: u32, f: impl Fn(i64, i64) -> Option<(f32, i32)>) -> Surface {
        let mut s = Surface {
            x: vec![],
            y: vec![],
            z: vec![],
            cell: vec![],
            occupied: vec![false; (cols * rows) as usize],
            labels: vec![],
            cols,
            rows,
            cell_point: vec![EMPTY; (cols * rows) as usize],
            height: vec![],
        };
        for r in 0..rows {
            for c in 0..cols {
                let Some((z, l)) = f(i64::from(c), i64::from(r)) else {
                    continue;
                };
                let id = r * cols + c;
                s.occupied[id as usize] = true;
                if l >= 0 {
                    s.cell_point[id as usize] = s.x.len() as u32;
                }
                s.x.push((c as f32 - cols as f32 / 2.0) * z / 100.0);
                s.y.push((r as f32 - rows as f32 / 2.0) * z / 100.0);
                s.z.push(z);
                s.cell.push(id);
                s.labels.push(l);
            }
        }
        s.set_plane([0.0, -1.0, 0.0], 100.0);
        s
    }

    impl Surface {
        /// Heights above the plane n · p + d = 0 (by default y = 100 mm: height = 100 − y).
        fn set_plane(&mut self, n: [f32; 3], d: f32) {
            self.height = (0..self.x.len())
                .map(|h| n[0] * self.x[h] + n[1] * self.y[h] + n[2] * self.z[h] + d)
                .collect();
        }

        fn input(&self) -> SeparationInput<'_> {
            SeparationInput {
                x: &self.x,
                y: &self.y,
                z: &self.z,
                cell: &self.cell,
                cols: self.cols,
                rows: self.rows,
                occupied: &self.occupied,
                focal_px: 100.0,
                decimation: 1,
                epsilon_mm: 20.0,
                height_mm: &self.height,
            }
        }

        fn point_at(&self, c: u32, r: u32) -> usize {
            self.cell
                .iter()
                .position(|&q| q == r * self.cols + c)
                .unwrap()
        }
    }

    fn creases(s: &Surface, cfg: &SeparationConfig) -> Vec<bool> {
        let input = s.input();
        let g = CellGrid::new(&input, &s.cell_point, &s.labels);
        let mut crease = vec![false; s.labels.len()];
        mark_creases(&g, cfg, &mut crease);
        crease
    }

    /// A fold along column 10, the faces either side 45° from facing the camera (a 90° fold):
    /// a valley (column 10 the farthest) or a ridge (the nearest).
    fn fold(valley: bool) -> Surface {
        surface(21, 9, move |c, _| {
            let dz = 5.0 * (c - 10).abs() as f32;
            Some((if valley { 560.0 - dz } else { 500.0 + dz }, 0))
        })
    }

    #[test]
    fn a_valley_is_a_crease_a_ridge_and_a_flat_face_are_not() {
        let cfg = SeparationConfig::default();
        let v = fold(true);
        let crease = creases(&v, &cfg);
        assert!(crease[v.point_at(10, 4)], "the valley floor");
        assert!(!crease[v.point_at(3, 4)], "a flat slope beside it");
        let r = fold(false);
        assert!(creases(&r, &cfg).iter().all(|&c| !c), "a ridge is convex");
        let flat = surface(21, 9, |_, _| Some((500.0, 0)));
        assert!(creases(&flat, &cfg).iter().all(|&c| !c));
        // A fold below the crease angle is not one.
        let mut steep = cfg.clone();
        steep.concavity_deg = 95.0;
        assert!(creases(&v, &steep).iter().all(|&c| !c));
    }

    #[test]
    fn a_crease_needs_its_chord_in_the_same_cluster() {
        // The same valley, its right half another cluster: no chord crosses it.
        let s = surface(21, 9, |c, _| {
            Some((560.0 - 5.0 * (c - 10).abs() as f32, i32::from(c > 10)))
        });
        assert!(creases(&s, &SeparationConfig::default())
            .iter()
            .all(|&c| !c));
    }

    #[test]
    fn dilation_widens_a_crease_within_its_cluster() {
        let s = surface(5, 3, |c, _| Some((500.0, i32::from(c == 4))));
        let input = s.input();
        let g = CellGrid::new(&input, &s.cell_point, &s.labels);
        let mut crease = vec![false; s.labels.len()];
        crease[s.point_at(3, 1)] = true;
        dilate_creases(&g, &mut crease, &mut Vec::new());
        for r in 0..3 {
            for c in 0..5 {
                let want = (2..=3).contains(&c);
                assert_eq!(crease[s.point_at(c, r)], want, "cell {c}, {r}");
            }
        }
    }

    /// A near face (columns 0–9, 500 mm) and a far one (columns 14–27, `far` mm) joined by a
    /// ramp of depth steps over columns 10–13.
    fn ramp(far: f32) -> Surface {
        surface(28, 7, move |c, _| {
            let z = match c {
                0..=9 => 500.0,
                10..=13 => 500.0 + (far - 500.0) * (c - 9) as f32 / 5.0,
                _ => far,
            };
            Some((z, 0))
        })
    }

    fn bands(s: &Surface, cfg: &SeparationConfig) -> Vec<bool> {
        let input = s.input();
        let g = CellGrid::new(&input, &s.cell_point, &s.labels);
        let mut crease = vec![false; s.labels.len()];
        mark_bands(&g, cfg, &mut crease);
        crease
    }

    #[test]
    fn a_ramp_between_two_faces_is_an_occlusion_band() {
        let mut cfg = SeparationConfig {
            foot_mm: 0.0,
            ..Default::default()
        };
        let s = ramp(600.0);
        let b = bands(&s, &cfg);
        assert!(b[s.point_at(11, 3)], "on the ramp");
        assert!(
            !b[s.point_at(4, 3)] && !b[s.point_at(20, 3)],
            "on the faces"
        );
        // A step smaller than the jump is not an edge.
        cfg.occlusion_jump_mm = 200.0;
        assert!(bands(&s, &cfg).iter().all(|&c| !c));
        cfg.occlusion_jump_mm = 20.0;
        cfg.occlusion_deg = 0.0;
        assert!(bands(&s, &cfg).iter().all(|&c| !c), "off");
    }

    #[test]
    fn a_face_steep_throughout_is_not_a_band() {
        // 25 mm per cell (spacing 5 mm) over the whole width: a face seen edge-on.
        let cfg = SeparationConfig {
            foot_mm: 0.0,
            ..Default::default()
        };
        let s = surface(28, 7, |c, _| Some((500.0 + 25.0 * c as f32, 0)));
        let input = s.input();
        let g = CellGrid::new(&input, &s.cell_point, &s.labels);
        let h = s.point_at(12, 3);
        let cos = cfg.occlusion_deg.to_radians().cos() as f32;
        assert!(
            steep_at(&g, h, input.ray(h), (1, 0), cos * cos),
            "it is steep"
        );
        assert!(!surface_beyond(&g, h, input.ray(h), (1, 0), 4, cos));
        assert!(bands(&s, &cfg).iter().all(|&c| !c));
    }

    #[test]
    fn the_foot_band_is_the_points_low_above_the_plane() {
        // Against the plane y = 0 the rows 0–5 (y = −15 … +10 mm at 500 mm) are 15, 10, … −10 mm
        // high: all but row 0 are within `foot_mm` = 15 mm of it.
        let mut s = surface(4, 6, |_, _| Some((500.0, 0)));
        s.set_plane([0.0, -1.0, 0.0], 0.0);
        let input = s.input();
        let g = CellGrid::new(&input, &s.cell_point, &s.labels);
        let mut crease = vec![false; s.labels.len()];
        let cfg = SeparationConfig {
            occlusion_deg: 0.0,
            ..Default::default()
        };
        mark_bands(&g, &cfg, &mut crease);
        for h in 0..s.labels.len() {
            assert_eq!(crease[h], input.height(h) < 15.0, "point {h}");
        }
        assert!(crease.iter().any(|&c| c) && crease.iter().any(|&c| !c));
    }

    /// Segments of `s` with the given crease points.
    fn segments(s: &Surface, crease: &[bool]) -> Segments {
        let input = s.input();
        let g = CellGrid::new(&input, &s.cell_point, &s.labels);
        let mut segs = Segments::default();
        segs.build(&g, crease, &mut Vec::new());
        segs
    }

    #[test]
    fn segments_are_cut_by_creases_and_bridge_one_missing_cell() {
        // Column 5 is a crease; column 8 has no depth (stepped over); column 11 holds a point
        // of another cluster (not stepped over).
        let s = surface(14, 3, |c, _| match c {
            8 => None,
            11 => Some((500.0, 1)),
            _ => Some((500.0, 0)),
        });
        let crease: Vec<bool> = s.cell.iter().map(|&q| q % 14 == 5).collect();
        let segs = segments(&s, &crease);
        let seg = |c| segs.of_point[s.point_at(c, 1)];
        assert_eq!(seg(5), UNASSIGNED);
        assert_ne!(seg(4), seg(6), "cut by the crease");
        assert_eq!(seg(7), seg(9), "across the missing cell");
        assert_ne!(seg(10), seg(12), "not across another cluster's point");
        assert_eq!(segs.len(), 4);
        assert_eq!(segs.size, vec![15, 12, 3, 6]);
        assert_eq!(segs.cluster, vec![0, 0, 1, 0]);
    }

    /// A cluster cut by a crease column 5 into a large left part (columns 0–4) and a right part
    /// (columns 6–`right_end`), 5 rows.
    fn cut(right_end: i64) -> (Surface, Vec<bool>) {
        let s = surface(right_end as u32 + 1, 5, |_, _| Some((500.0, 0)));
        let cols = s.cols;
        let crease = s.cell.iter().map(|&q| q % cols == 5).collect();
        (s, crease)
    }

    #[test]
    fn a_cluster_splits_only_with_two_large_segments_and_crease_points_grow_back() {
        let (s, crease) = cut(9);
        let mut segs = segments(&s, &crease);
        assert!(
            !segs.count_large(1, 26),
            "25 and 20 points: one segment of 26"
        );
        assert!(segs.count_large(1, 20));
        let input = s.input();
        let g = CellGrid::new(&input, &s.cell_point, &s.labels);
        segs.grow_back(&g, 20, &mut Vec::new(), &mut Vec::new());
        // The crease column is reached from both sides in the same step: the lower index wins
        // (the left part's points come first in the queue).
        for r in 0..5 {
            assert_eq!(segs.of_point[s.point_at(5, r)], 0, "row {r}");
        }
        segs.tally(&g, &crease);
        assert_eq!(segs.count, vec![30, 20]);
        assert_eq!(segs.grid_box, vec![[0, 0, 5, 4], [6, 0, 9, 4]]);
        assert_eq!(segs.band, vec![5, 0]);
        assert!(
            (segs.area_mm2[1] - 20.0 * 25.0).abs() < 1e-9,
            "20 points of 5 × 5 mm"
        );
    }

    #[test]
    fn a_small_segment_joins_the_segment_that_reaches_it() {
        // The right part (6 points) is below min_segment_points: it is grown into from the left
        // part through the crease.
        let (s, crease) = cut(6);
        let mut segs = segments(&s, &crease);
        let input = s.input();
        let g = CellGrid::new(&input, &s.cell_point, &s.labels);
        segs.large_per_cluster = vec![2];
        segs.grow_back(&g, 20, &mut Vec::new(), &mut Vec::new());
        assert!(segs.of_point.iter().all(|&q| q == 0));
    }

    #[test]
    fn an_unreached_point_joins_the_nearest_segment_centroid() {
        let (s, crease) = cut(9);
        let mut segs = segments(&s, &crease);
        let input = s.input();
        let g = CellGrid::new(&input, &s.cell_point, &s.labels);
        segs.count_large(1, 20);
        segs.tally(&g, &crease);
        // Crease points were never grown into here: each joins the nearer centroid.
        segs.assign_unreached(&g);
        for r in 0..5 {
            assert_eq!(
                segs.of_point[s.point_at(5, r)],
                1,
                "row {r}: column 5 is nearer 6–9"
            );
        }
    }

    #[test]
    fn median_heights_and_cavities() {
        // A rim (40 mm above the plane) round an inside 10 mm lower: enclosed and lower, a
        // cavity. An object standing on it (10 mm higher) is not.
        for (inner, merged) in [(30.0, true), (50.0, false)] {
            let s = surface(9, 9, |c, r| {
                let z = if (2..=6).contains(&c) && (2..=6).contains(&r) {
                    560.0 - inner
                } else {
                    520.0
                };
                Some((z, 0))
            });
            // Heights along the camera axis: the plane z = 560 facing the camera.
            let mut s = s;
            s.set_plane([0.0, 0.0, -1.0], 560.0);
            let input = s.input();
            let crease: Vec<bool> = s
                .cell
                .iter()
                .map(|&q| {
                    let (c, r) = (q % 9, q / 9);
                    (c == 1 || c == 7) && (1..=7).contains(&r)
                        || (r == 1 || r == 7) && (1..=7).contains(&c)
                })
                .collect();
            let g = CellGrid::new(&input, &s.cell_point, &s.labels);
            let mut segs = Segments::default();
            segs.build(&g, &crease, &mut Vec::new());
            assert!(segs.count_large(1, 20), "rim 32, inside 25");
            segs.grow_back(&g, 20, &mut Vec::new(), &mut Vec::new());
            segs.tally(&g, &crease);
            segs.assign_unreached(&g);
            segs.median_heights(&g);
            let rim = segs.of_point[s.point_at(0, 0)] as usize;
            let ins = segs.of_point[s.point_at(4, 4)] as usize;
            assert_eq!(segs.height[rim], 40.0);
            assert_eq!(segs.height[ins], inner);
            let mut merges = Merges::default();
            merges.link(&g, &segs);
            assert_eq!(merges.touch.len(), 1);
            merges.cavities(&segs);
            let same = find(&mut merges.parent, rim as u32) == find(&mut merges.parent, ins as u32);
            assert_eq!(same, merged, "inside at height {inner}");
        }
    }

    /// Two segments and their boundary: a left part of `left` columns, a right one of `right`.
    fn two_parts(left: i64, right: i64) -> (Segments, Merges) {
        let s = surface((left + 1 + right) as u32, 5, |_, _| Some((500.0, 0)));
        let cols = s.cols;
        let crease: Vec<bool> = s
            .cell
            .iter()
            .map(|&q| i64::from(q % cols) == left)
            .collect();
        let input = s.input();
        let g = CellGrid::new(&input, &s.cell_point, &s.labels);
        let mut segs = Segments::default();
        segs.build(&g, &crease, &mut Vec::new());
        assert!(segs.count_large(1, 1));
        segs.grow_back(&g, 1, &mut Vec::new(), &mut Vec::new());
        segs.tally(&g, &crease);
        let mut merges = Merges::default();
        merges.link(&g, &segs);
        (segs, merges)
    }

    #[test]
    fn band_splits_stand_only_between_large_parts() {
        // 5 × 12 points of 25 mm² = 1500 mm² on the right: below 3000 mm², it rejoins.
        let (segs, mut merges) = two_parts(30, 12);
        merges.small_parts(&segs, 3000.0);
        assert_eq!(find(&mut merges.parent, 1), 0);
        // Both parts large: apart.
        let (segs, mut merges) = two_parts(30, 30);
        merges.small_parts(&segs, 3000.0);
        assert_ne!(find(&mut merges.parent, 1), find(&mut merges.parent, 0));
        // A part that is mostly band is small whatever its area.
        let (mut segs, mut merges) = two_parts(30, 30);
        segs.band[1] = segs.count[1] / 2;
        merges.small_parts(&segs, 3000.0);
        assert_eq!(find(&mut merges.parent, 1), 0);
    }

    #[test]
    fn a_segment_touching_no_other_rejoins_the_nearest() {
        let (segs, mut merges) = two_parts(8, 8);
        merges.touch.clear();
        merges.isolated(&segs);
        assert_eq!(find(&mut merges.parent, 1), 0);
        let (segs, mut merges) = two_parts(8, 8);
        merges.isolated(&segs);
        assert_eq!(find(&mut merges.parent, 1), 1, "they touch: apart");
    }

    #[test]
    fn union_find_keeps_the_lower_root() {
        let mut p: Vec<u32> = (0..5).collect();
        assert!(union(&mut p, 3, 1));
        assert!(union(&mut p, 4, 3));
        assert!(!union(&mut p, 1, 4));
        assert_eq!(
            (0..5).map(|a| find(&mut p, a)).collect::<Vec<_>>(),
            [0, 1, 2, 1, 1]
        );
    }

    #[test]
    fn relabel_numbers_clusters_by_their_lowest_point() {
        // Two DBSCAN clusters: cluster 1 (points 0–2) whole, cluster 0 (points 3–6) split into
        // segments 0 and 1.
        let mut sep = Separator::default();
        let labels = [1, 1, 1, 0, 0, 0, 0, -1];
        sep.labels = labels.to_vec();
        sep.segs.cluster = vec![0, 0];
        sep.segs.large_per_cluster = vec![2, 0];
        sep.segs.of_point = vec![UNASSIGNED, UNASSIGNED, UNASSIGNED, 1, 1, 0, 0, UNASSIGNED];
        sep.merges.parent = vec![0, 1];
        assert_eq!(sep.relabel(&labels, 2), 3);
        assert_eq!(sep.labels, [0, 0, 0, 1, 1, 2, 2, -1]);
        assert_eq!(sep.clusters_split, 1);
    }
}

#[cfg(test)]
mod tests {
    use crate::config::DetectConfig;
    use crate::pipeline::{Detector, NoClock};
    use crate::scene::Detection;
    use crate::support::tests::{Block, TableScene};

    /// A camera 450 mm above the table, pitched 40° down, looking at `blocks` (world mm, x right,
    /// y away, z up from the table top).
    fn scene(blocks: Vec<Block>) -> TableScene {
        TableScene {
            height_mm: 450.0,
            pitch_deg: 40.0,
            roll_deg: 0.0,
            table_half_x_mm: 600.0,
            table_y_mm: [0.0, 1200.0],
            floor_mm: 740.0,
            wall_x_mm: None,
            blocks,
            width: 640,
            height: 480,
            f_px: 600.0,
        }
    }

    fn block(lo: [f64; 3], hi: [f64; 3]) -> Block {
        Block { lo, hi }
    }

    /// Detection of the scene, with a deterministic ±`noise_mm` added to every valid depth.
    fn detect(s: &TableScene, separation: bool, noise_mm: u16) -> Detection {
        detect_with(s, separation, false, noise_mm)
    }

    fn detect_with(s: &TableScene, separation: bool, dilate: bool, noise_mm: u16) -> Detection {
        let (mut depth, intr) = s.render();
        let mut state = 0x2545_f491_u32;
        for d in depth.data.iter_mut().filter(|d| **d > 0) {
            state ^= state << 13;
            state ^= state >> 17;
            state ^= state << 5;
            let r = (state % (2 * u32::from(noise_mm) + 1)) as i32 - i32::from(noise_mm);
            *d = (i32::from(*d) + r).max(1) as u16;
        }
        let mut cfg = DetectConfig::default();
        cfg.separation.enabled = separation;
        cfg.separation.dilate = dilate;
        let mut det = Detector::new(cfg).unwrap();
        det.detect(&depth, &intr, &mut NoClock).unwrap()
    }

    /// The clusters of at least 30 points.
    fn objects(d: &Detection) -> usize {
        d.clusters.iter().filter(|c| c.points >= 30).count()
    }

    #[test]
    fn a_box_standing_on_a_box_is_two_objects() {
        let s = scene(vec![
            block([-80.0, 520.0, 0.0], [80.0, 640.0, 60.0]),
            block([-30.0, 550.0, 60.0], [30.0, 610.0, 170.0]),
        ]);
        assert_eq!(
            objects(&detect(&s, false, 0)),
            1,
            "DBSCAN alone merges the stack"
        );
        for noise in [0, 2] {
            let d = detect(&s, true, noise);
            assert_eq!(objects(&d), 2, "noise ±{noise} mm: {:?}", d.clusters);
        }
    }

    #[test]
    fn a_low_box_against_a_tall_one_is_two_objects_with_dilation() {
        // The low box's top meets the tall one's front in a valley. The tall box is wider: round
        // the low one's corners the valley is seen edge-on and the cut leaks there unless the
        // creases are widened (`separation.dilate`). (Touching faces in one plane cannot be
        // told apart by shape.)
        let s = scene(vec![
            block([-60.0, 600.0, 0.0], [60.0, 680.0, 160.0]),
            block([-50.0, 520.0, 0.0], [50.0, 600.0, 70.0]),
        ]);
        assert_eq!(objects(&detect(&s, false, 0)), 1);
        let d = detect_with(&s, true, true, 2);
        assert_eq!(objects(&d), 2, "{:?}", d.clusters);
    }

    #[test]
    fn a_single_box_is_never_split() {
        for (lo, hi) in [
            ([-60.0, 450.0, 0.0], [60.0, 570.0, 120.0]),
            ([-20.0, 330.0, 0.0], [20.0, 370.0, 60.0]),
            ([-150.0, 500.0, 0.0], [150.0, 600.0, 40.0]),
        ] {
            for noise in [0, 3] {
                let d = detect(&scene(vec![block(lo, hi)]), true, noise);
                assert_eq!(
                    objects(&d),
                    1,
                    "box {lo:?}–{hi:?}, noise {noise}: {:?}",
                    d.clusters
                );
            }
        }
    }

    #[test]
    fn a_box_seen_from_a_low_camera_is_one_object() {
        // A low camera sees the boxes' tops at 65–80° from facing it, steep enough for the
        // occlusion bands' angle. (The surface-beyond rule is shown on a simulated frame with
        // noise: `crates/cli/tests/eval.rs::a_face_seen_edge_on_is_not_cut_by_the_occlusion_bands`.)
        for (height_mm, pitch_deg, y) in [(250.0, 25.0, 420.0), (200.0, 20.0, 380.0)] {
            for (w, d, h) in [(70.0, 110.0, 80.0), (110.0, 150.0, 50.0)] {
                let mut s = scene(vec![block([-w / 2.0, y, 0.0], [w / 2.0, y + d, h])]);
                s.height_mm = height_mm;
                s.pitch_deg = pitch_deg;
                let r = detect(&s, true, 2);
                assert_eq!(
                    objects(&r),
                    1,
                    "camera {height_mm} mm, box {w}×{d}×{h}: {:?}",
                    r.clusters
                );
            }
        }
    }

    #[test]
    fn an_open_box_keeps_its_inside() {
        // A tray: floor slab and four walls; its inside is concave all round.
        let (x0, x1, y0, y1, t, h) = (-90.0, 90.0, 500.0, 680.0, 10.0, 90.0);
        let s = scene(vec![
            block([x0, y0, 0.0], [x1, y1, 40.0]),
            block([x0, y0, 0.0], [x0 + t, y1, h]),
            block([x1 - t, y0, 0.0], [x1, y1, h]),
            block([x0, y0, 0.0], [x1, y0 + t, h]),
            block([x0, y1 - t, 0.0], [x1, y1, h]),
        ]);
        let off = objects(&detect(&s, false, 1));
        let d = detect(&s, true, 1);
        assert_eq!(objects(&d), off, "{:?}", d.clusters);
    }

    #[test]
    fn off_keeps_the_clusters_of_dbscan() {
        let s = scene(vec![
            block([-80.0, 520.0, 0.0], [80.0, 640.0, 60.0]),
            block([-30.0, 550.0, 60.0], [30.0, 610.0, 170.0]),
        ]);
        let paper: Vec<String> = DetectConfig::preset_overrides("paper")
            .unwrap()
            .iter()
            .map(|s| s.to_string())
            .collect();
        let cfg = DetectConfig::from_toml_with_overrides("", &paper).unwrap();
        assert!(!cfg.separation.enabled);
        let (depth, intr) = s.render();
        let mut det = Detector::new(cfg).unwrap();
        let d = det.detect(&depth, &intr, &mut NoClock).unwrap();
        assert_eq!(objects(&d), 1);
    }
}
