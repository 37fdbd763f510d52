//! Step 5: DBSCAN (Ester et al. 1996) with the paper's semantics (Section II-C):
//! * a **core** point has |N_ε(h_i)| ≥ μ (the point itself counted, eq. 4);
//! * core points within ε of each other are in the same cluster (transitively);
//! * a **border** point is not core but lies within ε of a core point; it joins the cluster of its
//!   *nearest* core point (ties: the lower point index);
//! * every other point is **noise** (label [`NOISE`]).
//!
//! Cluster ids are 0, 1, … in order of each cluster's lowest-index core point, so the result does
//! not depend on anything but the input order. Neighbourhoods are enumerated from a grid on the
//! fly, never stored: memory is O(N).

use crate::grid::Grid;

/// Label of a noise point.
pub const NOISE: i32 = -1;
const UNSET: i32 = -2;

/// Kind of a point after DBSCAN.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PointKind {
    /// |N_ε| ≥ μ.
    Core,
    /// Within ε of a core point, not core itself.
    Border,
    /// Neither.
    Noise,
}

/// DBSCAN with reusable buffers.
///
/// The work is done in the grid's position space (points grouped by cell, coordinates
/// contiguous), and the results are mapped back to point indices at the end.
#[derive(Debug, Default, Clone)]
pub struct Dbscan {
    grid: Grid,
    /// Per grid position: min(|N_ε|, μ), core flag, cluster.
    count_pos: Vec<u32>,
    core_pos: Vec<bool>,
    label_pos: Vec<i32>,
    /// Per point: core flag and cluster (the results).
    core: Vec<bool>,
    labels: Vec<i32>,
    queue: Vec<u32>,
    remaining: Vec<u32>,
}

impl Dbscan {
    /// Clusters the points (x, y, z) (mm) with radius `epsilon_mm` and minimum points `mu`;
    /// returns the number of clusters K. Labels are then in [`Dbscan::labels`].
    pub fn run(&mut self, x: &[f32], y: &[f32], z: &[f32], epsilon_mm: f32, mu: usize) -> usize {
        self.run_with_min_points(x, y, z, epsilon_mm, mu, None)
    }

    /// As [`Dbscan::run`], with a per-point minimum `min_points[i]` (each at most `mu`) instead of
    /// μ for the core test of point i (`dbscan.range_adaptive_mu`).
    pub fn run_with_min_points(
        &mut self,
        x: &[f32],
        y: &[f32],
        z: &[f32],
        epsilon_mm: f32,
        mu: usize,
        min_points: Option<&[u32]>,
    ) -> usize {
        self.grid.build(x, y, z, epsilon_mm);
        let grid = &self.grid;
        let n = grid.len();
        let mu32 = mu.min(u32::MAX as usize) as u32;
        let eps2 = grid.epsilon2_mm2();
        let order = grid.order();
        let starts = grid.cell_starts();
        let (xs, ys, zs) = grid.coords();
        let cells = grid.cells();
        // Only "|N_ε| ≥ μ?" matters: counting stops at μ.
        grid.neighbour_counts_capped_by_position(&mut self.count_pos, mu32);
        self.core_pos.clear();
        match min_points {
            None => self
                .core_pos
                .extend(self.count_pos.iter().map(|&c| c >= mu32)),
            Some(m) => self.core_pos.extend(
                self.count_pos
                    .iter()
                    .zip(order)
                    .map(|(&c, &i)| c >= m[i as usize].min(mu32)),
            ),
        }
        self.label_pos.clear();
        self.label_pos.resize(n, UNSET);
        // Unlabelled core points left in each cell: cells with none are skipped in the expansion.
        self.remaining.clear();
        self.remaining.extend((0..cells).map(|c| {
            self.core_pos[starts[c] as usize..starts[c + 1] as usize]
                .iter()
                .filter(|&&k| k)
                .count() as u32
        }));
        let within = |a: usize, b: usize| {
            let (dx, dy, dz) = (xs[a] - xs[b], ys[a] - ys[b], zs[a] - zs[b]);
            dx * dx + dy * dy + dz * dz <= eps2
        };
        let cell_at = grid.cell_of_position();
        // Seeds in ascending point index, so cluster ids follow each cluster's lowest-index
        // core point.
        let mut k = 0i32;
        for &seed in grid.positions() {
            let seed = seed as usize;
            if !self.core_pos[seed] || self.label_pos[seed] != UNSET {
                continue;
            }
            self.label_pos[seed] = k;
            self.remaining[cell_at[seed] as usize] -= 1;
            self.queue.clear();
            self.queue.push(seed as u32);
            while let Some(q) = self.queue.pop() {
                let q = q as usize;
                for &(c0, c1) in grid.cell_runs(cell_at[q] as usize) {
                    for d in c0 as usize..c1 as usize {
                        if self.remaining[d] == 0 {
                            continue;
                        }
                        for b in starts[d] as usize..starts[d + 1] as usize {
                            // `&`, not `&&`: one well-predicted branch instead of three.
                            if self.core_pos[b] & (self.label_pos[b] == UNSET) & within(q, b) {
                                self.label_pos[b] = k;
                                self.remaining[d] -= 1;
                                self.queue.push(b as u32);
                            }
                        }
                    }
                }
            }
            k += 1;
        }
        // Border points: the cluster of the nearest core point within ε (ties: lower index).
        for c in 0..cells {
            let runs = grid.cell_runs(c);
            for a in starts[c] as usize..starts[c + 1] as usize {
                if self.label_pos[a] != UNSET {
                    continue;
                }
                let mut best = (f32::INFINITY, u32::MAX, NOISE);
                for &(c0, c1) in runs {
                    for b in starts[c0 as usize] as usize..starts[c1 as usize] as usize {
                        let (dx, dy, dz) = (xs[b] - xs[a], ys[b] - ys[a], zs[b] - zs[a]);
                        let dd = dx * dx + dy * dy + dz * dz;
                        let j = order[b];
                        // Branch-free test, so only the rare improvement branches.
                        let nearer = (dd < best.0) | ((dd == best.0) & (j < best.1));
                        if self.core_pos[b] & (dd <= eps2) & nearer {
                            best = (dd, j, self.label_pos[b]);
                        }
                    }
                }
                self.label_pos[a] = best.2;
            }
        }
        // Back to point indices.
        self.labels.clear();
        self.labels.resize(n, NOISE);
        self.core.clear();
        self.core.resize(n, false);
        for (p, &i) in order.iter().enumerate() {
            self.labels[i as usize] = self.label_pos[p];
            self.core[i as usize] = self.core_pos[p];
        }
        k as usize
    }

    /// Cluster of each point (0..K) or [`NOISE`].
    pub fn labels(&self) -> &[i32] {
        &self.labels
    }

    /// Core / border / noise kind of point `i` of the last run.
    pub fn kind(&self, i: usize) -> PointKind {
        if self.core[i] {
            PointKind::Core
        } else if self.labels[i] >= 0 {
            PointKind::Border
        } else {
            PointKind::Noise
        }
    }
}

/// O(n²) reference implementation of the same semantics, for tests.
pub fn dbscan_brute_force(
    x: &[f32],
    y: &[f32],
    z: &[f32],
    epsilon_mm: f32,
    mu: usize,
) -> (Vec<i32>, Vec<PointKind>) {
    let n = x.len();
    let e2 = epsilon_mm * epsilon_mm;
    let d2 =
        |i: usize, j: usize| (x[i] - x[j]).powi(2) + (y[i] - y[j]).powi(2) + (z[i] - z[j]).powi(2);
    let core: Vec<bool> = (0..n)
        .map(|i| (0..n).filter(|&j| d2(i, j) <= e2).count() >= mu)
        .collect();
    let mut labels = vec![UNSET; n];
    let mut k = 0;
    for i in 0..n {
        if !core[i] || labels[i] != UNSET {
            continue;
        }
        let mut stack = vec![i];
        labels[i] = k;
        while let Some(q) = stack.pop() {
            for j in 0..n {
                if core[j] && labels[j] == UNSET && d2(q, j) <= e2 {
                    labels[j] = k;
                    stack.push(j);
                }
            }
        }
        k += 1;
    }
    let mut kinds = vec![PointKind::Core; n];
    for i in 0..n {
        if core[i] {
            continue;
        }
        let mut best: Option<(f32, usize)> = None;
        for j in 0..n {
            if core[j]
                && d2(i, j) <= e2
                && best.is_none_or(|(bd, bj)| d2(i, j) < bd || (d2(i, j) == bd && j < bj))
            {
                best = Some((d2(i, j), j));
            }
        }
        match best {
            Some((_, j)) => {
                labels[i] = labels[j];
                kinds[i] = PointKind::Border;
            }
            None => {
                labels[i] = NOISE;
                kinds[i] = PointKind::Noise;
            }
        }
    }
    (labels, kinds)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn per_point_minimum_makes_a_sparse_surface_a_cluster() {
        // A 10 mm lattice with ε = 15 mm: 9 points (itself included) within ε of an inner point.
        let (mut x, mut y, mut z) = (Vec::new(), Vec::new(), Vec::new());
        for i in 0..12 {
            for j in 0..12 {
                x.push(i as f32 * 10.0);
                y.push(j as f32 * 10.0);
                z.push(1000.0);
            }
        }
        let mut d = Dbscan::default();
        assert_eq!(d.run(&x, &y, &z, 15.0, 10), 0, "μ = 10: all noise");
        let far = vec![8u32; x.len()];
        assert_eq!(d.run_with_min_points(&x, &y, &z, 15.0, 10, Some(&far)), 1);
        assert!(d.labels().iter().all(|&l| l == 0));
        assert_eq!(d.kind(5 * 12 + 5), PointKind::Core);
        // A minimum above μ is capped at μ.
        let high = vec![50u32; x.len()];
        assert_eq!(d.run_with_min_points(&x, &y, &z, 15.0, 9, Some(&high)), 1);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn matches_brute_force(
            pts in proptest::collection::vec((0f32..120.0, 0f32..120.0, 400f32..430.0), 1..250),
            eps in 4f32..25.0,
            mu in 1usize..8,
        ) {
            let x: Vec<f32> = pts.iter().map(|p| p.0).collect();
            let y: Vec<f32> = pts.iter().map(|p| p.1).collect();
            let z: Vec<f32> = pts.iter().map(|p| p.2).collect();
            let mut d = Dbscan::default();
            let k = d.run(&x, &y, &z, eps, mu);
            let (want, kinds) = dbscan_brute_force(&x, &y, &z, eps, mu);
            prop_assert_eq!(d.labels(), &want[..]);
            prop_assert_eq!(k as i32, want.iter().copied().max().unwrap_or(-1).max(-1) + 1);
            for (i, kind) in kinds.iter().enumerate() {
                prop_assert_eq!(d.kind(i), *kind);
            }
        }
    }

    #[test]
    fn two_blobs_and_noise() {
        let mut x = vec![];
        let mut y = vec![];
        let mut z = vec![];
        for i in 0..5 {
            for j in 0..5 {
                x.push(i as f32);
                y.push(j as f32);
                z.push(500.0);
                x.push(100.0 + i as f32);
                y.push(j as f32);
                z.push(500.0);
            }
        }
        x.push(50.0);
        y.push(50.0);
        z.push(500.0);
        let mut d = Dbscan::default();
        assert_eq!(d.run(&x, &y, &z, 1.5, 4), 2);
        assert_eq!(d.labels()[0], 0);
        assert_eq!(d.labels()[1], 1);
        assert_eq!(d.labels()[50], NOISE);
        assert_eq!(d.kind(50), PointKind::Noise);
    }
}
