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
use crate::scene::Plane;

const EMPTY: u32 = u32::MAX;
const UNASSIGNED: u32 = u32::MAX;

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
    /// The support plane (heights above it).
    pub plane: Plane,
}

/// Separation with reusable buffers.
#[derive(Debug, Default, Clone)]
pub struct Separator {
    cell_point: Vec<u32>,
    crease: Vec<bool>,
    dilated: Vec<bool>,
    segment: Vec<u32>,
    queue: Vec<u32>,
    next: Vec<u32>,
    labels: Vec<i32>,
    // Per segment scratch.
    seg_cluster: Vec<u32>,
    seg_size: Vec<u32>,
    seg_final: Vec<u32>,
    seg_box: Vec<[u32; 4]>,
    seg_sum: Vec<[f64; 3]>,
    seg_area: Vec<f64>,
    seg_band: Vec<u32>,
    heights: Vec<f32>,
    height_start: Vec<u32>,
    fill: Vec<u32>,
    seg_height: Vec<f32>,
    touch: Vec<(u32, u32)>,
    links: Vec<(u32, u32)>,
    best: Vec<(u32, u32, u32)>,
    root_area: Vec<f64>,
    root_band: Vec<(u32, u32)>,
    root_links: Vec<(u32, u32, u32)>,
    first: Vec<i32>,
    final_of: Vec<u32>,
    split: Vec<bool>,
    parent: Vec<u32>,
    large_per_cluster: Vec<u32>,
    counts: Vec<u32>,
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
        // DBSCAN clusters that ended in more than one cluster.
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
        k2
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
        let (cols, rows) = (input.cols as i64, input.rows as i64);
        // The second pass clusters the same points as the first: its grid is the first's.
        if !bands {
            self.cell_point.clear();
            self.cell_point.resize((cols * rows) as usize, EMPTY);
            for h in 0..n {
                if labels[h] >= 0 {
                    self.cell_point[input.cell[h] as usize] = h as u32;
                }
            }
        }
        let (x, y, z) = (input.x, input.y, input.z);
        let at = |cp: &[u32], cx: i64, cy: i64| -> u32 {
            if cx < 0 || cy < 0 || cx >= cols || cy >= rows {
                EMPTY
            } else {
                cp[(cy * cols + cx) as usize]
            }
        };
        // Heights above the support plane: nrm · p + d_mm.
        let pl = input.plane;
        let nrm = [
            pl.normal[0] as f32,
            pl.normal[1] as f32,
            pl.normal[2] as f32,
        ];
        let d_mm = pl.d_mm as f32;
        let height = |h: usize| nrm[0] * x[h] + nrm[1] * y[h] + nrm[2] * z[h] + d_mm;
        // 1. Creases.
        let cos_fold = (std::f64::consts::PI - cfg.concavity_deg.to_radians()).cos() as f32;
        let spacing_per_mm = input.decimation as f64 / input.focal_px;
        self.crease.clear();
        self.crease.resize(n, false);
        const DIRS: [(i64, i64); 4] = [(1, 0), (0, 1), (1, 1), (1, -1)];
        for h in 0..n {
            let l = labels[h];
            // The second pass cuts bands only.
            if l < 0 || bands {
                continue;
            }
            let (bx, by, bz) = (x[h], y[h], z[h]);
            let spacing_mm = f64::from(bz) * spacing_per_mm;
            let s = ((cfg.baseline_mm / spacing_mm).round() as i64).clamp(1, 16);
            let zm = f64::from(bz) / 1000.0;
            let noise = (cfg.noise_mm * (1.0 + zm * zm)) as f32;
            let c0 = input.cell[h] as i64;
            let (cx, cy) = (c0 % cols, c0 / cols);
            let inv_r = 1.0 / (bx * bx + by * by + bz * bz).sqrt();
            let ray = [bx * inv_r, by * inv_r, bz * inv_r];
            for (dx, dy) in DIRS {
                let a = at(&self.cell_point, cx - s * dx, cy - s * dy);
                let c = at(&self.cell_point, cx + s * dx, cy + s * dy);
                if a == EMPTY || c == EMPTY {
                    continue;
                }
                let (a, c) = (a as usize, c as usize);
                if labels[a] != l || labels[c] != l {
                    continue;
                }
                let va = [x[a] - bx, y[a] - by, z[a] - bz];
                let vc = [x[c] - bx, y[c] - by, z[c] - bz];
                // Midpoint minus b, along the ray: negative = the chord passes in front of b.
                let along = 0.5
                    * ((va[0] + vc[0]) * ray[0]
                        + (va[1] + vc[1]) * ray[1]
                        + (va[2] + vc[2]) * ray[2]);
                if along > -noise {
                    continue;
                }
                let na = (va[0] * va[0] + va[1] * va[1] + va[2] * va[2]).sqrt();
                let nc = (vc[0] * vc[0] + vc[1] * vc[1] + vc[2] * vc[2]).sqrt();
                let cos = (va[0] * vc[0] + va[1] * vc[1] + va[2] * vc[2]) / (na * nc).max(1e-6);
                if cos >= cos_fold {
                    self.crease[h] = true;
                    break;
                }
            }
        }
        // Widen each crease by one grid cell (8-neighbours in the same cluster), so that the cut
        // also closes where the valley bends round an object's corner.
        if cfg.dilate && !bands {
            self.dilated.clear();
            self.dilated.extend_from_slice(&self.crease);
            for h in 0..n {
                if !self.crease[h] {
                    continue;
                }
                let c0 = input.cell[h] as i64;
                let (cx, cy) = (c0 % cols, c0 / cols);
                for dy in -1..=1 {
                    for dx in -1..=1 {
                        let q = at(&self.cell_point, cx + dx, cy + dy);
                        if q != EMPTY && labels[q as usize] == labels[h] {
                            self.dilated[q as usize] = true;
                        }
                    }
                }
            }
            std::mem::swap(&mut self.crease, &mut self.dilated);
        }
        // Occlusion and foot bands (second pass): cut like creases, but a split they make is
        // kept only between two large parts (step 4).
        if bands {
            let cos_occ = cfg.occlusion_deg.to_radians().cos() as f32;
            let cos2_occ = cos_occ * cos_occ;
            for h in 0..n {
                let l = labels[h];
                if l < 0 || self.crease[h] {
                    continue;
                }
                if cfg.foot_mm > 0.0 && height(h) < cfg.foot_mm as f32 {
                    self.crease[h] = true;
                    continue;
                }
                let (bx, by, bz) = (x[h], y[h], z[h]);
                if cfg.occlusion_deg <= 0.0 {
                    continue;
                }
                let c0 = input.cell[h] as i64;
                let (cx, cy) = (c0 % cols, c0 / cols);
                let spacing_mm = f64::from(bz) * spacing_per_mm;
                let s = ((cfg.baseline_mm / spacing_mm).round() as i64).clamp(1, 16);
                let inv_r = 1.0 / (bx * bx + by * by + bz * bz).sqrt();
                let ray = [bx * inv_r, by * inv_r, bz * inv_r];
                let in_cluster = |cx: i64, cy: i64| {
                    let q = at(&self.cell_point, cx, cy);
                    (q != EMPTY && labels[q as usize] == l).then_some(q as usize)
                };
                // Whether b lies on a surface within `occlusion_deg` of its viewing ray along
                // (dx, dy): its neighbours either side, one nearer and one farther, both within
                // that angle of the ray.
                let steep = |dx: i64, dy: i64| -> bool {
                    let (Some(a), Some(c)) =
                        (in_cluster(cx - dx, cy - dy), in_cluster(cx + dx, cy + dy))
                    else {
                        return false;
                    };
                    let va = [x[a] - bx, y[a] - by, z[a] - bz];
                    let vc = [x[c] - bx, y[c] - by, z[c] - bz];
                    let ra = va[0] * ray[0] + va[1] * ray[1] + va[2] * ray[2];
                    let rc = vc[0] * ray[0] + vc[1] * ray[1] + vc[2] * ray[2];
                    let na2 = va[0] * va[0] + va[1] * va[1] + va[2] * va[2];
                    let nc2 = vc[0] * vc[0] + vc[1] * vc[1] + vc[2] * vc[2];
                    ra * rc < 0.0 && ra * ra >= cos2_occ * na2 && rc * rc >= cos2_occ * nc2
                };
                for (dx, dy) in DIRS {
                    if !steep(dx, dy) {
                        continue;
                    }
                    // The depth edge: the surfaces s cells either side differ by a jump.
                    let (Some(a), Some(c)) = (
                        in_cluster(cx - s * dx, cy - s * dy),
                        in_cluster(cx + s * dx, cy + s * dy),
                    ) else {
                        continue;
                    };
                    let jump =
                        (x[a] - x[c]) * ray[0] + (y[a] - y[c]) * ray[1] + (z[a] - z[c]) * ray[2];
                    if f64::from(jump.abs()) < cfg.occlusion_jump_mm {
                        continue;
                    }
                    // Within 2s cells on both sides a surface that is not steep over a whole
                    // chord (s cells on): the edge lies between two surfaces, it is not one face
                    // seen edge-on.
                    let beyond = |dx: i64, dy: i64| {
                        for t in 1..=2 * s {
                            let (Some(q), Some(r)) = (
                                in_cluster(cx + t * dx, cy + t * dy),
                                in_cluster(cx + (t + s) * dx, cy + (t + s) * dy),
                            ) else {
                                return false;
                            };
                            let v = [x[r] - x[q], y[r] - y[q], z[r] - z[q]];
                            let along = v[0] * ray[0] + v[1] * ray[1] + v[2] * ray[2];
                            let norm = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
                            if along.abs() < cos_occ * norm {
                                return true;
                            }
                        }
                        false
                    };
                    if beyond(dx, dy) && beyond(-dx, -dy) {
                        self.crease[h] = true;
                        break;
                    }
                }
            }
        }
        self.crease_points = self.crease.iter().filter(|&&c| c).count();
        if self.crease_points == 0 {
            return k;
        }

        // 2. Segments of non-crease points.
        let eps2 = input.epsilon_mm * input.epsilon_mm;
        let close = |a: usize, b: usize| {
            let (dx, dy, dz) = (x[a] - x[b], y[a] - y[b], z[a] - z[b]);
            dx * dx + dy * dy + dz * dz <= eps2
        };
        // Grid neighbours of point h: the 8 adjacent cells and, across one empty cell, the cell
        // beyond it.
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
        let occupied = input.occupied;
        let neighbours = |cp: &[u32], h: usize, out: &mut [u32; 8]| {
            let c0 = input.cell[h] as i64;
            let (cx, cy) = (c0 % cols, c0 / cols);
            for (j, (dx, dy)) in NEIGHBOURS.iter().enumerate() {
                let (nx, ny) = (cx + dx, cy + dy);
                let mut q = at(cp, nx, ny);
                if q == EMPTY
                    && nx >= 0
                    && ny >= 0
                    && nx < cols
                    && ny < rows
                    && !occupied[(ny * cols + nx) as usize]
                {
                    q = at(cp, nx + dx, ny + dy);
                }
                out[j] = q;
            }
        };
        self.segment.clear();
        self.segment.resize(n, UNASSIGNED);
        self.seg_cluster.clear();
        self.seg_size.clear();
        let mut nb = [EMPTY; 8];
        for h0 in 0..n {
            if labels[h0] < 0 || self.crease[h0] || self.segment[h0] != UNASSIGNED {
                continue;
            }
            let s = self.seg_cluster.len() as u32;
            self.seg_cluster.push(labels[h0] as u32);
            let mut size = 1u32;
            self.segment[h0] = s;
            self.queue.clear();
            self.queue.push(h0 as u32);
            while let Some(q) = self.queue.pop() {
                let q = q as usize;
                neighbours(&self.cell_point, q, &mut nb);
                for &b in &nb {
                    if b == EMPTY {
                        continue;
                    }
                    let b = b as usize;
                    if labels[b] == labels[q]
                        && !self.crease[b]
                        && self.segment[b] == UNASSIGNED
                        && close(q, b)
                    {
                        self.segment[b] = s;
                        size += 1;
                        self.queue.push(b as u32);
                    }
                }
            }
            self.seg_size.push(size);
        }
        // 3. Clusters with at least two large segments split; the rest stay whole.
        let min_seg = cfg.min_segment_points as u32;
        let mut large_per_cluster = std::mem::take(&mut self.large_per_cluster);
        large_per_cluster.clear();
        large_per_cluster.resize(k, 0);
        for (s, &c) in self.seg_cluster.iter().enumerate() {
            if self.seg_size[s] >= min_seg {
                large_per_cluster[c as usize] += 1;
            }
        }
        if large_per_cluster.iter().all(|&m| m < 2) {
            self.large_per_cluster = large_per_cluster;
            return k;
        }
        // Points of split clusters not in a large segment: unassigned, to be grown into.
        for h in 0..n {
            let l = labels[h];
            if l < 0 || large_per_cluster[l as usize] < 2 {
                continue;
            }
            let s = self.segment[h];
            if s == UNASSIGNED || self.seg_size[s as usize] < min_seg {
                self.segment[h] = UNASSIGNED;
            }
        }
        // Breadth first from every large segment at once. (`queue` and `next` swap each step:
        // both get room for every point, so that neither grows in a later frame.)
        self.queue.clear();
        self.next.clear();
        self.queue.reserve(n);
        self.next.reserve(n);
        for h in 0..n {
            let l = labels[h];
            if l >= 0 && large_per_cluster[l as usize] >= 2 && self.segment[h] != UNASSIGNED {
                self.queue.push(h as u32);
            }
        }
        while !self.queue.is_empty() {
            self.next.clear();
            for qi in 0..self.queue.len() {
                let q = self.queue[qi] as usize;
                neighbours(&self.cell_point, q, &mut nb);
                for &b in &nb {
                    if b == EMPTY {
                        continue;
                    }
                    let b = b as usize;
                    if labels[b] == labels[q] && self.segment[b] == UNASSIGNED && close(q, b) {
                        self.segment[b] = self.segment[q];
                        self.next.push(b as u32);
                    }
                }
            }
            std::mem::swap(&mut self.queue, &mut self.next);
        }
        // Centroids of the large segments (for the unreached points and the merges).
        let m = self.seg_cluster.len();
        self.seg_sum.clear();
        self.seg_sum.resize(m, [0.0; 3]);
        self.seg_box.clear();
        self.seg_box.resize(m, [u32::MAX, u32::MAX, 0, 0]);
        self.seg_area.clear();
        self.seg_area.resize(m, 0.0);
        self.seg_band.clear();
        self.seg_band.resize(m, 0);
        let mut counts = std::mem::take(&mut self.counts);
        counts.clear();
        counts.resize(m, 0);
        for h in 0..n {
            let s = self.segment[h];
            let l = labels[h];
            if l < 0 || large_per_cluster[l as usize] < 2 || s == UNASSIGNED {
                continue;
            }
            let s = s as usize;
            let e = &mut self.seg_sum[s];
            e[0] += f64::from(x[h]);
            e[1] += f64::from(y[h]);
            e[2] += f64::from(z[h]);
            counts[s] += 1;
            self.seg_area[s] += (f64::from(z[h]) * spacing_per_mm).powi(2);
            self.seg_band[s] += u32::from(self.crease[h]);
            let c = input.cell[h];
            let (cx, cy) = (c % input.cols, c / input.cols);
            let b = &mut self.seg_box[s];
            b[0] = b[0].min(cx);
            b[1] = b[1].min(cy);
            b[2] = b[2].max(cx);
            b[3] = b[3].max(cy);
        }
        let centroid = |sum: &[[f64; 3]], s: usize| {
            let c = f64::from(counts[s].max(1));
            [sum[s][0] / c, sum[s][1] / c, sum[s][2] / c]
        };
        let nearest_segment = |sum: &[[f64; 3]], l: u32, p: [f64; 3], skip: usize| {
            let mut best = (f64::INFINITY, UNASSIGNED);
            for s in 0..m {
                if s == skip || self.seg_cluster[s] != l || counts[s] == 0 {
                    continue;
                }
                let c = centroid(sum, s);
                let d = (c[0] - p[0]).powi(2) + (c[1] - p[1]).powi(2) + (c[2] - p[2]).powi(2);
                if d < best.0 {
                    best = (d, s as u32);
                }
            }
            best.1
        };
        for h in 0..n {
            let l = labels[h];
            if l >= 0 && large_per_cluster[l as usize] >= 2 && self.segment[h] == UNASSIGNED {
                let p = [f64::from(x[h]), f64::from(y[h]), f64::from(z[h])];
                self.segment[h] = nearest_segment(&self.seg_sum, l as u32, p, usize::MAX);
            }
        }
        // 4. Merges back. Touching pairs of segments (grid neighbours within ε).
        self.links.clear();
        for h in 0..n {
            let l = labels[h];
            if l < 0 || large_per_cluster[l as usize] < 2 {
                continue;
            }
            neighbours(&self.cell_point, h, &mut nb);
            for &b in &nb {
                if b == EMPTY {
                    continue;
                }
                let b = b as usize;
                let (sa, sb) = (self.segment[h], self.segment[b]);
                if labels[b] == l && sa != sb && close(h, b) {
                    self.links.push((sa.min(sb), sa.max(sb)));
                }
            }
        }
        self.links.sort_unstable();
        self.touch.clear();
        self.touch.extend_from_slice(&self.links);
        self.touch.dedup();
        // Median heights above the plane.
        // One pass: the heights of every large segment's points, grouped by segment.
        self.seg_height.clear();
        self.seg_height.resize(m, 0.0);
        self.height_start.clear();
        self.height_start.resize(m + 1, 0);
        let in_large = |h: usize| {
            let sg = self.segment[h];
            (labels[h] >= 0 && sg != UNASSIGNED && counts[sg as usize] > 0).then_some(sg as usize)
        };
        for h in 0..n {
            if let Some(sg) = in_large(h) {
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
            if let Some(sg) = in_large(h) {
                self.heights[self.fill[sg] as usize] = height(h);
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
            self.seg_height[sg] = *med;
        }
        self.parent.clear();
        self.parent.extend(0..m as u32);
        fn find(p: &mut [u32], mut a: u32) -> u32 {
            while p[a as usize] != a {
                p[a as usize] = p[p[a as usize] as usize];
                a = p[a as usize];
            }
            a
        }
        let inside = |inner: &[u32; 4], outer: &[u32; 4]| {
            inner[0] >= outer[0]
                && inner[1] >= outer[1]
                && inner[2] <= outer[2]
                && inner[3] <= outer[3]
        };
        for &(a, b) in &self.touch {
            let (a, b) = (a as usize, b as usize);
            let cavity = (inside(&self.seg_box[a], &self.seg_box[b])
                && self.seg_height[a] < self.seg_height[b])
                || (inside(&self.seg_box[b], &self.seg_box[a])
                    && self.seg_height[b] < self.seg_height[a]);
            if cavity {
                let (ra, rb) = (
                    find(&mut self.parent, a as u32),
                    find(&mut self.parent, b as u32),
                );
                if ra != rb {
                    self.parent[ra.max(rb) as usize] = ra.min(rb);
                }
            }
        }
        // Second pass: a split the bands make stands only between two large parts, neither of
        // them mostly band (a face seen edge-on is all band). Every other part joins one
        // neighbour — only one, so that a small part never bridges two large ones.
        if bands {
            // In rounds over the merged parts (union-find roots), until none is left small
            // beside another part: a small part prefers a large neighbour, then the longest
            // boundary (two small pieces of a handle join the body, not only each other).
            for _round in 0..4 {
                self.root_area.clear();
                self.root_area.resize(m, 0.0);
                self.root_band.clear();
                self.root_band.resize(m, (0, 0));
                for sg in 0..m {
                    if counts[sg] > 0 {
                        let r = find(&mut self.parent, sg as u32) as usize;
                        self.root_area[r] += self.seg_area[sg];
                        self.root_band[r].0 += self.seg_band[sg];
                        self.root_band[r].1 += counts[sg];
                    }
                }
                let (root_area, root_band) = (&self.root_area, &self.root_band);
                let small = |r: u32| {
                    let r = r as usize;
                    root_area[r] < cfg.band_min_segment_mm2 || 2 * root_band[r].0 >= root_band[r].1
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
                        let (ra, rb) =
                            (find(&mut self.parent, r as u32), find(&mut self.parent, t));
                        if ra != rb {
                            self.parent[ra.max(rb) as usize] = ra.min(rb);
                            merged = true;
                        }
                    }
                }
                if !merged {
                    break;
                }
            }
        }
        // Segments touching no other segment rejoin the nearest one.
        for s in 0..m {
            let l = self.seg_cluster[s];
            if counts[s] == 0 || large_per_cluster[l as usize] < 2 {
                continue;
            }
            let touches = self
                .touch
                .iter()
                .any(|&(a, b)| a as usize == s || b as usize == s);
            if !touches {
                let t = nearest_segment(&self.seg_sum, l, centroid(&self.seg_sum, s), s);
                if t != UNASSIGNED {
                    let (ra, rb) = (find(&mut self.parent, s as u32), find(&mut self.parent, t));
                    if ra != rb {
                        self.parent[ra.max(rb) as usize] = ra.min(rb);
                    }
                }
            }
        }
        // Relabel: unsplit clusters keep one id, split ones one per merged segment; ids in order
        // of the lowest point index.
        self.seg_final.clear();
        self.seg_final.resize(m + k, UNASSIGNED);
        let mut next_id = 0u32;
        let mut per_cluster_count = std::mem::take(&mut self.per_cluster_count);
        per_cluster_count.clear();
        per_cluster_count.resize(k, 0);
        for h in 0..n {
            let l = labels[h];
            if l < 0 {
                continue;
            }
            let key = if large_per_cluster[l as usize] >= 2 {
                find(&mut self.parent, self.segment[h]) as usize
            } else {
                m + l as usize
            };
            if self.seg_final[key] == UNASSIGNED {
                self.seg_final[key] = next_id;
                next_id += 1;
                per_cluster_count[l as usize] += 1;
            }
            self.labels[h] = self.seg_final[key] as i32;
        }
        self.clusters_split = per_cluster_count.iter().filter(|&&c| c > 1).count();
        self.large_per_cluster = large_per_cluster;
        self.counts = counts;
        self.per_cluster_count = per_cluster_count;
        next_id as usize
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
