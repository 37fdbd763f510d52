//! Step 5c: colour as a cue for separation (not in the paper) — a cluster is split along a
//! boundary where both the colour and the surface change.
//!
//! Depth alone cannot tell apart two objects whose surfaces meet smoothly: a canister standing
//! on a can of nearly its diameter, a box pushed against another, a can lying against a tin.
//! Where they meet, the surface still folds inwards a little (a valley too shallow or too narrow
//! for the concave-crease rule of [`crate::separate`]), and their colours differ. Inside one
//! object, printing and texture change the colour without a fold, and a box's edge folds
//! outwards (convex), never inwards. So a point is a **colour-geometry boundary** point when,
//! along one grid direction:
//!
//! 1. **colour**: the points a chord away either side differ in colour by at least
//!    `color.delta_e` (CIELAB, lightness weighted by `color.lightness_weight` to discount
//!    shading, each point's colour the mean of its decimation block); and
//! 2. **geometry**: the surface folds concavely at the point — the chord between those points
//!    passes nearer the camera than the point by more than the depth noise
//!    δ(z) = `separation.noise_mm` · (1 + (z / 1 m)²) (as the crease rule), and the fold angle
//!    is at least `color.concavity_deg`.
//!
//! The chord's half length is `color.baseline_mm` (the grid step chosen per point from its
//! depth). Then, per cluster: connected components of its other points over the 4-neighbour
//! grid (neighbours within the DBSCAN ε; a boundary one cell wide parts them); a cluster with fewer than two components of at least
//! `color.min_part_mm2` (each point counting its grid spacing squared) stays whole; otherwise
//! every other point joins the component that reaches it first over the 8-neighbour grid
//! (breadth first, all at once; points none reaches join the nearest centroid); finally parts whose mean
//! colours differ by less than `color.delta_e` are merged again — a patch of print is not an
//! object of its own colour.
//!
//! Without a colour image, or with `color.mode = "off"` (the paper, and the depth-only
//! detector), the step does nothing. Cost is linear in the clustered points.

use crate::config::ColorConfig;
use crate::frame::ColorView;

const EMPTY: u32 = u32::MAX;

/// CIE L*a*b* (D65) of an 8-bit sRGB colour.
pub fn srgb_to_lab(rgb: [f32; 3]) -> [f32; 3] {
    let lin = |c: f32| {
        let c = c / 255.0;
        if c <= 0.04045 {
            c / 12.92
        } else {
            ((c + 0.055) / 1.055).powf(2.4)
        }
    };
    let (r, g, b) = (lin(rgb[0]), lin(rgb[1]), lin(rgb[2]));
    let x = (0.412_456_4 * r + 0.357_576_1 * g + 0.180_437_5 * b) / 0.950_47;
    let y = 0.212_672_9 * r + 0.715_152_2 * g + 0.072_175 * b;
    let z = (0.019_333_9 * r + 0.119_192 * g + 0.950_304_1 * b) / 1.088_83;
    let f = |t: f32| {
        if t > 216.0 / 24389.0 {
            t.cbrt()
        } else {
            (24389.0 / 27.0 * t + 16.0) / 116.0
        }
    };
    let (fx, fy, fz) = (f(x), f(y), f(z));
    [116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)]
}

/// The colour difference of two L*a*b* colours with lightness weighted by `w_l`:
/// √((w_l ΔL*)² + Δa*² + Δb*²) (ΔE*ab for `w_l` = 1).
#[inline]
pub fn delta_e(p: [f32; 3], q: [f32; 3], w_l: f32) -> f32 {
    let dl = w_l * (p[0] - q[0]);
    let (da, db) = (p[1] - q[1], p[2] - q[2]);
    (dl * dl + da * da + db * db).sqrt()
}

/// The inputs of the colour step: the residual points' coordinates, grid cells and labels as
/// [`crate::separate`] left them, and the frame's registered colour.
#[derive(Debug, Clone, Copy)]
pub struct ColorSplitInput<'a> {
    /// x of the residual points, mm.
    pub x: &'a [f32],
    /// y, mm.
    pub y: &'a [f32],
    /// z, mm.
    pub z: &'a [f32],
    /// Pixel of each residual point (`v · width + u`).
    pub pixel: &'a [u32],
    /// Grid cell (decimation block) of each residual point, `row * cols + col`.
    pub cell: &'a [u32],
    /// Grid size in cells (columns, rows).
    pub cols: u32,
    /// Rows.
    pub rows: u32,
    /// Mean focal length, px.
    pub focal_px: f64,
    /// Pixels per grid cell.
    pub decimation: u32,
    /// DBSCAN ε in effect, mm.
    pub epsilon_mm: f32,
    /// Depth noise at 0 m, mm (`separation.noise_mm`).
    pub noise_mm: f64,
    /// The frame's colour, registered to the depth image.
    pub color: ColorView<'a>,
}

/// The colour step with reusable buffers.
#[derive(Debug, Default, Clone)]
pub struct ColorSplitter {
    lab: Vec<[f32; 3]>,
    cell_point: Vec<u32>,
    boundary: Vec<bool>,
    part: Vec<u32>,
    queue: Vec<u32>,
    next: Vec<u32>,
    labels: Vec<i32>,
    part_cluster: Vec<u32>,
    part_area: Vec<f64>,
    part_sum: Vec<[f64; 6]>,
    part_final: Vec<u32>,
    large: Vec<u32>,
    root: Vec<u32>,
    pairs: Vec<(u32, u32)>,
    merged_labels: Vec<i32>,
    /// Pairs of neighbouring clusters merged for their colour in the last frame.
    pub merged: usize,
    /// Colour-geometry boundary points of the last frame.
    pub boundary_points: usize,
    /// Clusters split in the last frame.
    pub clusters_split: usize,
}

impl ColorSplitter {
    /// The labels after the step (same length as the input; noise stays noise).
    pub fn labels(&self) -> &[i32] {
        &self.labels
    }

    /// Splits the clusters of `labels` (K of them) of `input` along colour-geometry boundaries;
    /// returns the new cluster count, ids renumbered 0, 1, … in order of each cluster's lowest
    /// point index.
    pub fn run(
        &mut self,
        input: &ColorSplitInput<'_>,
        labels: &[i32],
        k: usize,
        cfg: &ColorConfig,
    ) -> usize {
        let n = labels.len();
        self.labels.clear();
        self.labels.extend_from_slice(labels);
        self.boundary_points = 0;
        self.clusters_split = 0;
        self.merged = 0;
        if k == 0 || n == 0 || !cfg.mode.is_on() {
            return k;
        }
        self.point_colors(input);
        // Merge first (a geometric cut without a colour change), then split (a colour change with
        // a fold) on what the merge left.
        let (labels, k) = if cfg.merge_delta_e > 0.0 {
            let k = self.merge(input, labels, k, cfg);
            let mut merged = std::mem::take(&mut self.merged_labels);
            merged.clear();
            merged.extend_from_slice(&self.labels);
            self.merged_labels = merged;
            (std::mem::take(&mut self.merged_labels), k)
        } else {
            (labels.to_vec(), k)
        };
        self.grid(input, &labels);
        self.boundaries(input, &labels, cfg);
        let parts = self.components(input, &labels);
        self.labels.clear();
        self.labels.extend_from_slice(&labels);
        let k = self.grow(input, &labels, k, parts, cfg);
        self.merged_labels = labels;
        k
    }

    /// Rule 3 of the module documentation: neighbouring clusters (grid neighbours within ε) of
    /// one colour are one cluster.
    fn merge(
        &mut self,
        input: &ColorSplitInput<'_>,
        labels: &[i32],
        k: usize,
        cfg: &ColorConfig,
    ) -> usize {
        let n = labels.len();
        self.labels.clear();
        self.labels.extend_from_slice(labels);
        self.grid(input, labels);
        // Mean colour per cluster.
        let mut sum = vec![[0f64; 3]; k];
        let mut count = vec![0u32; k];
        for h in 0..n {
            if labels[h] >= 0 {
                let l = labels[h] as usize;
                for c in 0..3 {
                    sum[l][c] += f64::from(self.lab[h][c]);
                }
                count[l] += 1;
            }
        }
        let mean: Vec<[f32; 3]> = sum
            .iter()
            .zip(&count)
            .map(|(s, &c)| s.map(|v| (v / f64::from(c.max(1))) as f32))
            .collect();
        // Boundary points between clusters: (a, b) with a < b, once per neighbouring pair of
        // points.
        self.pairs.clear();
        let cols = i64::from(input.cols);
        let eps2 = input.epsilon_mm * input.epsilon_mm;
        for h in 0..n {
            let l = labels[h];
            if l < 0 {
                continue;
            }
            let c0 = i64::from(input.cell[h]);
            let (cx, cy) = (c0 % cols, c0 / cols);
            for (dx, dy) in [(1, 0), (0, 1), (1, 1), (1, -1)] {
                let q = self.at(input, cx + dx, cy + dy);
                if q == EMPTY {
                    continue;
                }
                let q = q as usize;
                let m = labels[q];
                if m < 0 || m == l {
                    continue;
                }
                let d2 = (input.x[q] - input.x[h]).powi(2)
                    + (input.y[q] - input.y[h]).powi(2)
                    + (input.z[q] - input.z[h]).powi(2);
                if d2 <= eps2 {
                    self.pairs.push((l.min(m) as u32, l.max(m) as u32));
                }
            }
        }
        self.pairs.sort_unstable();
        self.root.clear();
        self.root.extend(0..k as u32);
        let (dm, wl) = (cfg.merge_delta_e as f32, cfg.lightness_weight as f32);
        let mut i = 0;
        while i < self.pairs.len() {
            let p = self.pairs[i];
            let mut j = i;
            while j < self.pairs.len() && self.pairs[j] == p {
                j += 1;
            }
            let shared = (j - i) as u32;
            if shared >= cfg.merge_min_contact
                && delta_e(mean[p.0 as usize], mean[p.1 as usize], wl) < dm
            {
                let (ra, rb) = (find(&mut self.root, p.0), find(&mut self.root, p.1));
                self.root[ra.max(rb) as usize] = ra.min(rb);
                self.merged += 1;
            }
            i = j;
        }
        // Renumber in order of each cluster's lowest point index.
        self.part_final.clear();
        self.part_final.resize(k, EMPTY);
        let mut next_id = 0u32;
        for h in 0..n {
            if labels[h] < 0 {
                continue;
            }
            let r = find(&mut self.root, labels[h] as u32) as usize;
            if self.part_final[r] == EMPTY {
                self.part_final[r] = next_id;
                next_id += 1;
            }
            self.labels[h] = self.part_final[r] as i32;
        }
        next_id as usize
    }

    /// Each residual point's colour: the L*a*b* of the mean sRGB of its decimation block.
    fn point_colors(&mut self, input: &ColorSplitInput<'_>) {
        let c = &input.color;
        let (w, h) = (c.width, c.height);
        let d = input.decimation.max(1);
        self.lab.clear();
        for &px in input.pixel {
            let (u0, v0) = ((px % w) / d * d, (px / w) / d * d);
            let mut sum = [0u32; 3];
            let mut count = 0u32;
            for v in v0..(v0 + d).min(h) {
                let row = (v * w) as usize;
                for u in u0..(u0 + d).min(w) {
                    let i = 3 * (row + u as usize);
                    sum[0] += u32::from(c.data[i]);
                    sum[1] += u32::from(c.data[i + 1]);
                    sum[2] += u32::from(c.data[i + 2]);
                    count += 1;
                }
            }
            let m = sum.map(|s| s as f32 / count.max(1) as f32);
            self.lab.push(srgb_to_lab(m));
        }
    }

    fn grid(&mut self, input: &ColorSplitInput<'_>, labels: &[i32]) {
        self.cell_point.clear();
        self.cell_point
            .resize((input.cols * input.rows) as usize, EMPTY);
        for (h, &l) in labels.iter().enumerate() {
            if l >= 0 {
                self.cell_point[input.cell[h] as usize] = h as u32;
            }
        }
    }

    fn at(&self, input: &ColorSplitInput<'_>, cx: i64, cy: i64) -> u32 {
        if cx < 0 || cy < 0 || cx >= i64::from(input.cols) || cy >= i64::from(input.rows) {
            EMPTY
        } else {
            self.cell_point[(cy * i64::from(input.cols) + cx) as usize]
        }
    }

    /// Rules 1 and 2 of the module documentation, for every clustered point.
    fn boundaries(&mut self, input: &ColorSplitInput<'_>, labels: &[i32], cfg: &ColorConfig) {
        let (x, y, z) = (input.x, input.y, input.z);
        let n = labels.len();
        let cols = i64::from(input.cols);
        let cos_fold = (std::f64::consts::PI - cfg.concavity_deg.to_radians()).cos() as f32;
        let spacing_per_mm = f64::from(input.decimation) / input.focal_px;
        let (de, wl) = (cfg.delta_e as f32, cfg.lightness_weight as f32);
        self.boundary.clear();
        self.boundary.resize(n, false);
        const DIRS: [(i64, i64); 4] = [(1, 0), (0, 1), (1, 1), (1, -1)];
        for h in 0..n {
            let l = labels[h];
            if l < 0 {
                continue;
            }
            let (bx, by, bz) = (x[h], y[h], z[h]);
            let spacing_mm = f64::from(bz) * spacing_per_mm;
            let s = ((cfg.baseline_mm / spacing_mm).round() as i64).clamp(1, 16);
            let zm = f64::from(bz) / 1000.0;
            let noise = (input.noise_mm * (1.0 + zm * zm)) as f32;
            let c0 = i64::from(input.cell[h]);
            let (cx, cy) = (c0 % cols, c0 / cols);
            let inv_r = 1.0 / (bx * bx + by * by + bz * bz).sqrt();
            let ray = [bx * inv_r, by * inv_r, bz * inv_r];
            for (dx, dy) in DIRS {
                let a = self.at(input, cx - s * dx, cy - s * dy);
                let c = self.at(input, cx + s * dx, cy + s * dy);
                if a == EMPTY || c == EMPTY {
                    continue;
                }
                let (a, c) = (a as usize, c as usize);
                if labels[a] != l || labels[c] != l || delta_e(self.lab[a], self.lab[c], wl) < de {
                    continue;
                }
                let va = [x[a] - bx, y[a] - by, z[a] - bz];
                let vc = [x[c] - bx, y[c] - by, z[c] - bz];
                // Midpoint minus b, along the ray: negative = the chord passes in front of b.
                let along = 0.5
                    * ((va[0] + vc[0]) * ray[0]
                        + (va[1] + vc[1]) * ray[1]
                        + (va[2] + vc[2]) * ray[2]);
                let na = (va[0] * va[0] + va[1] * va[1] + va[2] * va[2]).sqrt();
                let nc = (vc[0] * vc[0] + vc[1] * vc[1] + vc[2] * vc[2]).sqrt();
                let cos = (va[0] * vc[0] + va[1] * vc[1] + va[2] * vc[2]) / (na * nc).max(1e-6);
                if along > -noise {
                    continue;
                }
                if cos >= cos_fold {
                    self.boundary[h] = true;
                    self.boundary_points += 1;
                    break;
                }
            }
        }
    }

    /// The 8-neighbours (`four`: the 4-neighbours) of point `h` on the grid in its cluster
    /// within ε in 3-D.
    fn neighbours(
        &self,
        input: &ColorSplitInput<'_>,
        labels: &[i32],
        h: usize,
        four: bool,
        out: &mut [u32; 8],
    ) -> usize {
        let cols = i64::from(input.cols);
        let c0 = i64::from(input.cell[h]);
        let (cx, cy) = (c0 % cols, c0 / cols);
        let eps2 = input.epsilon_mm * input.epsilon_mm;
        let mut m = 0;
        for dy in -1..=1 {
            for dx in -1..=1 {
                if (dx == 0 && dy == 0) || (four && dx != 0 && dy != 0) {
                    continue;
                }
                let q = self.at(input, cx + dx, cy + dy);
                if q == EMPTY || labels[q as usize] != labels[h] {
                    continue;
                }
                let q = q as usize;
                let d2 = (input.x[q] - input.x[h]).powi(2)
                    + (input.y[q] - input.y[h]).powi(2)
                    + (input.z[q] - input.z[h]).powi(2);
                if d2 <= eps2 {
                    out[m] = q as u32;
                    m += 1;
                }
            }
        }
        m
    }

    /// Connected components of the clusters' non-boundary points; returns their number.
    fn components(&mut self, input: &ColorSplitInput<'_>, labels: &[i32]) -> usize {
        let n = labels.len();
        self.part.clear();
        self.part.resize(n, EMPTY);
        self.part_cluster.clear();
        let mut nb = [0u32; 8];
        for seed in 0..n {
            if labels[seed] < 0 || self.boundary[seed] || self.part[seed] != EMPTY {
                continue;
            }
            let id = self.part_cluster.len() as u32;
            self.part_cluster.push(labels[seed] as u32);
            self.part[seed] = id;
            self.queue.clear();
            self.queue.push(seed as u32);
            while let Some(h) = self.queue.pop() {
                // 4-neighbours: a boundary one cell wide, 8-connected, parts them.
                let m = self.neighbours(input, labels, h as usize, true, &mut nb);
                for &q in &nb[..m] {
                    let q = q as usize;
                    if !self.boundary[q] && self.part[q] == EMPTY {
                        self.part[q] = id;
                        self.queue.push(q as u32);
                    }
                }
            }
        }
        self.part_cluster.len()
    }

    /// Steps after the components: large parts keep their points and take the others; parts of
    /// one colour merge again; labels renumbered.
    fn grow(
        &mut self,
        input: &ColorSplitInput<'_>,
        labels: &[i32],
        k: usize,
        parts: usize,
        cfg: &ColorConfig,
    ) -> usize {
        let n = labels.len();
        let spacing_per_mm = f64::from(input.decimation) / input.focal_px;
        self.part_area.clear();
        self.part_area.resize(parts, 0.0);
        for h in 0..n {
            if self.part[h] != EMPTY {
                self.part_area[self.part[h] as usize] +=
                    (f64::from(input.z[h]) * spacing_per_mm).powi(2);
            }
        }
        // Clusters with at least two large parts are split; others keep their label.
        self.large.clear();
        self.large.resize(k, 0);
        for p in 0..parts {
            if self.part_area[p] >= cfg.min_part_mm2 {
                self.large[self.part_cluster[p] as usize] += 1;
            }
        }
        if self.large.iter().all(|&c| c < 2) {
            return k;
        }
        let splits = |h: usize, s: &Self| labels[h] >= 0 && s.large[labels[h] as usize] >= 2;
        // Every point of a split cluster not in a large part is unassigned; breadth first from
        // all large parts at once.
        self.queue.clear();
        for h in 0..n {
            if !splits(h, self) {
                continue;
            }
            let p = self.part[h];
            if p != EMPTY && self.part_area[p as usize] >= cfg.min_part_mm2 {
                self.queue.push(h as u32);
            } else {
                self.part[h] = EMPTY;
            }
        }
        let mut nb = [0u32; 8];
        while !self.queue.is_empty() {
            self.next.clear();
            for i in 0..self.queue.len() {
                let h = self.queue[i] as usize;
                let m = self.neighbours(input, labels, h, false, &mut nb);
                for &q in &nb[..m] {
                    let q = q as usize;
                    if self.part[q] == EMPTY {
                        self.part[q] = self.part[h];
                        self.next.push(q as u32);
                    }
                }
            }
            std::mem::swap(&mut self.queue, &mut self.next);
        }
        // Mean position and colour of each large part; points no part reached join the part of
        // their cluster with the nearest centroid.
        self.part_sum.clear();
        self.part_sum.resize(parts, [0.0; 6]);
        let mut count = vec![0u32; parts];
        for h in 0..n {
            if let Some(p) = (self.part[h] != EMPTY && splits(h, self)).then_some(self.part[h]) {
                let s = &mut self.part_sum[p as usize];
                let lab = self.lab[h];
                for (i, v) in [input.x[h], input.y[h], input.z[h], lab[0], lab[1], lab[2]]
                    .into_iter()
                    .enumerate()
                {
                    s[i] += f64::from(v);
                }
                count[p as usize] += 1;
            }
        }
        for p in 0..parts {
            let c = f64::from(count[p].max(1));
            for v in &mut self.part_sum[p] {
                *v /= c;
            }
        }
        for h in 0..n {
            if !splits(h, self) || self.part[h] != EMPTY {
                continue;
            }
            let l = labels[h] as u32;
            let p = (0..parts)
                .filter(|&p| self.part_cluster[p] == l && count[p] > 0)
                .min_by(|&a, &b| {
                    let d = |p: usize| {
                        let s = &self.part_sum[p];
                        (s[0] - f64::from(input.x[h])).powi(2)
                            + (s[1] - f64::from(input.y[h])).powi(2)
                            + (s[2] - f64::from(input.z[h])).powi(2)
                    };
                    d(a).total_cmp(&d(b))
                });
            if let Some(p) = p {
                self.part[h] = p as u32;
            }
        }
        // Parts of one cluster whose mean colours differ by less than delta_e are one part.
        self.root.clear();
        self.root.extend(0..parts as u32);
        let (de, wl) = (cfg.delta_e as f32, cfg.lightness_weight as f32);
        let mean_lab = |s: &[f64; 6]| [s[3] as f32, s[4] as f32, s[5] as f32];
        for a in 0..parts {
            if count[a] == 0 {
                continue;
            }
            for b in a + 1..parts {
                if count[b] == 0 || self.part_cluster[a] != self.part_cluster[b] {
                    continue;
                }
                if delta_e(mean_lab(&self.part_sum[a]), mean_lab(&self.part_sum[b]), wl) < de {
                    let (ra, rb) = (
                        find(&mut self.root, a as u32),
                        find(&mut self.root, b as u32),
                    );
                    self.root[ra.max(rb) as usize] = ra.min(rb);
                }
            }
        }
        // Renumber: a split cluster's points by their part's root, the others by their label.
        self.part_final.clear();
        self.part_final.resize(parts + k, EMPTY);
        let mut next_id = 0u32;
        let mut split_parts = vec![0u32; k];
        for h in 0..n {
            let l = labels[h];
            if l < 0 {
                continue;
            }
            let key = if splits(h, self) && self.part[h] != EMPTY {
                find(&mut self.root, self.part[h]) as usize
            } else {
                parts + l as usize
            };
            if self.part_final[key] == EMPTY {
                self.part_final[key] = next_id;
                next_id += 1;
                if key < parts {
                    split_parts[l as usize] += 1;
                }
            }
            self.labels[h] = self.part_final[key] as i32;
        }
        self.clusters_split = split_parts.iter().filter(|&&c| c >= 2).count();
        next_id as usize
    }
}

fn find(p: &mut [u32], mut a: u32) -> u32 {
    while p[a as usize] != a {
        p[a as usize] = p[p[a as usize] as usize];
        a = p[a as usize];
    }
    a
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lab_of_reference_colours() {
        let white = srgb_to_lab([255.0; 3]);
        assert!((white[0] - 100.0).abs() < 0.01 && white[1].abs() < 0.01 && white[2].abs() < 0.01);
        let black = srgb_to_lab([0.0; 3]);
        assert!(black.iter().all(|v| v.abs() < 1e-3));
        // sRGB red: L* 53.24, a* 80.09, b* 67.20.
        let red = srgb_to_lab([255.0, 0.0, 0.0]);
        assert!(
            (red[0] - 53.24).abs() < 0.05
                && (red[1] - 80.09).abs() < 0.1
                && (red[2] - 67.2).abs() < 0.1
        );
        assert!((delta_e(white, black, 1.0) - 100.0).abs() < 0.01);
        assert!((delta_e(white, black, 0.5) - 50.0).abs() < 0.01);
    }

    use crate::config::DetectConfig;
    use crate::frame::{ColorImage, DepthImage, Intrinsics};
    use crate::pipeline::{Detector, NoClock};
    use crate::scene::Detection;
    use crate::support::tests::{Block, TableScene};

    /// A camera 450 mm above the table, pitched 40° down, looking at `blocks`.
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

    /// The scene's registered colour: each pixel's world point painted by `paint` (grey table).
    fn colour(
        s: &TableScene,
        depth: &DepthImage,
        k: &Intrinsics,
        paint: &dyn Fn([f64; 3]) -> Option<[u8; 3]>,
    ) -> ColorImage {
        let [r, d, f] = s.axes();
        let mut data = Vec::with_capacity(3 * depth.data.len());
        for v in 0..depth.height {
            for u in 0..depth.width {
                let z = f64::from(depth.at(u, v));
                let c = [
                    (f64::from(u) - k.cx) / k.fx * z,
                    (f64::from(v) - k.cy) / k.fy * z,
                    z,
                ];
                let p = [0, 1, 2].map(|i| c[0] * r[i] + c[1] * d[i] + c[2] * f[i]);
                let p = [p[0], p[1], p[2] + s.height_mm];
                data.extend_from_slice(&paint(p).unwrap_or([128, 128, 128]));
            }
        }
        ColorImage::new(depth.width, depth.height, data).unwrap()
    }

    fn detect(s: &TableScene, paint: &dyn Fn([f64; 3]) -> Option<[u8; 3]>, on: bool) -> Detection {
        let (depth, k) = s.render();
        let c = colour(s, &depth, &k, paint);
        let mut cfg = DetectConfig::default();
        if on {
            cfg.color.mode = crate::config::ColorCue::Boundary;
        }
        let mut det = Detector::new(cfg).unwrap();
        let d = det
            .detect_with_color(&depth, Some(c.view()), &k, &mut NoClock)
            .unwrap();
        d
    }

    fn objects(d: &Detection) -> usize {
        d.clusters.iter().filter(|c| c.points >= 30).count()
    }

    /// Two boxes side by side, the right one 8 mm taller and 8 mm further back: the steps
    /// between their tops and between their fronts are shallow concave folds the crease rule
    /// (60°) does not cut. (With the fronts flush nothing in the geometry parts the boxes along
    /// the fronts, and colour alone does not cut.)
    fn step_pair() -> TableScene {
        scene(vec![
            Block {
                lo: [-80.0, 400.0, 0.0],
                hi: [0.0, 480.0, 60.0],
            },
            Block {
                lo: [0.0, 408.0, 0.0],
                hi: [80.0, 488.0, 68.0],
            },
        ])
    }

    const RED: [u8; 3] = [200, 40, 30];
    const BLUE: [u8; 3] = [30, 60, 190];

    fn inside(p: [f64; 3], lo: [f64; 3], hi: [f64; 3]) -> bool {
        (0..3).all(|i| p[i] >= lo[i] - 1.0 && p[i] <= hi[i] + 1.0)
    }

    #[test]
    fn two_boxes_of_two_colours_meeting_at_a_shallow_fold_are_two_objects() {
        let paint = |p: [f64; 3]| {
            (p[2] > 1.0 && inside(p, [-80.0, 400.0, 0.0], [80.0, 488.0, 68.0]))
                .then_some(if p[0] < 0.0 { RED } else { BLUE })
        };
        let s = step_pair();
        assert_eq!(
            objects(&detect(&s, &paint, false)),
            1,
            "depth alone: one cluster"
        );
        assert_eq!(
            objects(&detect(&s, &paint, true)),
            2,
            "with colour: two objects"
        );
    }

    #[test]
    fn with_the_step_off_a_colour_frame_changes_nothing() {
        // The scene the step splits when on: with `color.mode = "off"` (the default) the
        // detection and every point's label are those of the depth-only detector.
        let paint = |p: [f64; 3]| {
            (p[2] > 1.0 && inside(p, [-80.0, 400.0, 0.0], [80.0, 488.0, 68.0]))
                .then_some(if p[0] < 0.0 { RED } else { BLUE })
        };
        let s = step_pair();
        let (depth, k) = s.render();
        let c = colour(&s, &depth, &k, &paint);
        let cfg = DetectConfig::default();
        assert_eq!(cfg.color.mode, crate::config::ColorCue::Off);
        let mut a = Detector::new(cfg.clone()).unwrap();
        let mut b = Detector::new(cfg).unwrap();
        let da = a.detect(&depth, &k, &mut NoClock).unwrap();
        let db = b
            .detect_with_color(&depth, Some(c.view()), &k, &mut NoClock)
            .unwrap();
        assert_eq!(da, db);
        let (mut la, mut lb) = (Vec::new(), Vec::new());
        a.label_image(&depth, &mut la);
        b.label_image(&depth, &mut lb);
        assert_eq!(la, lb);
        // The same detector, on, then off again: nothing of the colour step stays behind.
        let mut on = DetectConfig::default();
        on.color.mode = crate::config::ColorCue::Boundary;
        let mut d = Detector::new(on).unwrap();
        let split = d
            .detect_with_color(&depth, Some(c.view()), &k, &mut NoClock)
            .unwrap();
        assert_ne!(split.clusters.len(), da.clusters.len());
        let dd = d.detect(&depth, &k, &mut NoClock).unwrap();
        assert_eq!(dd, da, "a depth-only frame after a colour one");
    }

    #[test]
    fn the_same_boxes_in_one_colour_stay_one_cluster() {
        let paint = |p: [f64; 3]| {
            (p[2] > 1.0 && inside(p, [-80.0, 400.0, 0.0], [80.0, 488.0, 68.0])).then_some(RED)
        };
        assert_eq!(objects(&detect(&step_pair(), &paint, true)), 1);
    }

    #[test]
    fn print_on_a_flat_face_and_a_convex_edge_between_colours_cut_nothing() {
        // One box, its top printed half red, half blue (a colour change on a flat face, each
        // half 100 × 160 mm, larger than `color.min_part_mm2`) and its sides another colour than
        // its top (a colour change at a convex edge).
        let lo = [-100.0, 380.0, 0.0];
        let hi = [100.0, 540.0, 70.0];
        let paint = move |p: [f64; 3]| {
            inside(p, lo, hi).then(|| {
                if p[2] < 69.0 {
                    [40, 160, 60]
                } else if p[0] < 0.0 {
                    RED
                } else {
                    BLUE
                }
            })
        };
        let s = scene(vec![Block { lo, hi }]);
        assert_eq!(objects(&detect(&s, &paint, true)), 1);
    }
}
