//! Exact ε-neighbourhood queries (eq. 4) on a uniform grid of cells of edge ε.
//!
//! Every point within ε of `p` lies in `p`'s cell or one of its 26 neighbours, so scanning those
//! 27 cells and testing the true Euclidean distance gives the exact set N_ε(p) — no
//! approximation. The grid stores only cells and a permutation of the points, O(N) memory:
//! neighbourhoods are enumerated on the fly, never stored (this is what keeps DBSCAN bounded on
//! 300k-point clouds).

/// Sentinel for "no cell".
pub const NONE: u32 = u32::MAX;

/// A uniform grid over a set of points, rebuilt in place frame after frame.
#[derive(Debug, Default, Clone)]
pub struct Grid {
    eps2: f32,
    /// Bit offsets of iy and iz in a packed cell key (ix occupies the low `shift_y` bits).
    shift_y: u32,
    shift_z: u32,
    /// Packed coordinates of each cell, ascending (x fastest, then y, then z).
    cell_keys: Vec<u64>,
    /// Start of each cell's points in `order` (len = cells + 1).
    cell_start: Vec<u32>,
    /// Point indices grouped by cell (ascending within a cell).
    order: Vec<u32>,
    /// Coordinates permuted into `order`, for cache-friendly scans.
    xs: Vec<f32>,
    ys: Vec<f32>,
    zs: Vec<f32>,
    /// Cell of each grid position.
    pos_cell: Vec<u32>,
    /// Position of each point in `order` (indexed by point).
    point_pos: Vec<u32>,
    /// For each cell, 9 runs (first cell, end cell) of consecutive cells covering its 27
    /// neighbours: row r = 3·(dz + 1) + (dy + 1), cells ix − 1 ..= ix + 1.
    runs: Vec<[(u32, u32); 9]>,
    /// Scratch buffers reused across builds.
    scratch: Vec<u32>,
    keys: Vec<u64>,
    keys_tmp: Vec<u64>,
    idx_tmp: Vec<u32>,
    histogram: Vec<u32>,
}

/// Largest number of cells along one axis (coordinates are packed in at most 21 bits each).
const MAX_CELLS_PER_AXIS: u64 = 1 << 21;
/// Most bits per pass of the radix sort of cell keys (a 32 KB histogram, which stays in the L1
/// cache; a 640×480 frame's keys take 2 passes).
const MAX_RADIX_BITS: u32 = 13;

/// Bits needed to hold the values 0..n (n ≥ 1).
#[inline]
fn bits_for(n: u64) -> u32 {
    64 - (n.max(2) - 1).leading_zeros()
}

impl Grid {
    /// Rebuilds the grid over the points `(x[i], y[i], z[i])` (mm) with radius `epsilon_mm`.
    ///
    /// Points are binned relative to their bounding box, offset by one cell so that every
    /// neighbour coordinate is non-negative, and grouped by cell with a stable radix sort of
    /// their packed cell keys (so points stay in ascending index order within a cell).
    pub fn build(&mut self, x: &[f32], y: &[f32], z: &[f32], epsilon_mm: f32) {
        let n = x.len();
        debug_assert!(y.len() == n && z.len() == n);
        self.eps2 = epsilon_mm * epsilon_mm;
        self.cell_keys.clear();
        self.cell_start.clear();
        self.order.clear();
        self.xs.clear();
        self.ys.clear();
        self.zs.clear();
        self.pos_cell.clear();
        self.point_pos.clear();
        self.runs.clear();
        if n == 0 {
            return;
        }
        let (mut minx, mut miny, mut minz) = (f32::INFINITY, f32::INFINITY, f32::INFINITY);
        let (mut maxx, mut maxy, mut maxz) =
            (f32::NEG_INFINITY, f32::NEG_INFINITY, f32::NEG_INFINITY);
        for i in 0..n {
            minx = minx.min(x[i]);
            miny = miny.min(y[i]);
            minz = minz.min(z[i]);
            maxx = maxx.max(x[i]);
            maxy = maxy.max(y[i]);
            maxz = maxz.max(z[i]);
        }
        let inv = 1.0 / epsilon_mm;
        // Cells along an axis: the span, plus the offset of one cell below and one above, so
        // that ix − 1 and ix + 1 of every occupied cell are representable.
        let axis = |lo: f32, hi: f32| (((hi - lo) * inv) as u64 + 3).min(MAX_CELLS_PER_AXIS);
        let (nx, ny, nz) = (axis(minx, maxx), axis(miny, maxy), axis(minz, maxz));
        let (bx, by, bz) = (bits_for(nx), bits_for(ny), bits_for(nz));
        self.shift_y = bx;
        self.shift_z = bx + by;
        let (sy, sz) = (self.shift_y, self.shift_z);
        // (v − lo)·inv ≥ 0, so the conversion is through u32 (cheap; u64 from f32 is not).
        let cell =
            |v: f32, lo: f32, cells: u64| (((v - lo) * inv) as u32 as u64 + 1).min(cells - 2);
        self.keys.clear();
        self.keys.extend((0..n).map(|i| {
            (cell(z[i], minz, nz) << sz) | (cell(y[i], miny, ny) << sy) | cell(x[i], minx, nx)
        }));
        self.order.extend(0..n as u32);
        self.radix_sort(bx + by + bz);
        // Cells are the runs of equal keys; points are already grouped and key-ordered.
        self.pos_cell.reserve(n);
        self.point_pos.resize(n, 0);
        let mut prev = u64::MAX;
        for (pos, (&key, &i)) in self.keys.iter().zip(&self.order).enumerate() {
            if key != prev {
                self.cell_keys.push(key);
                self.cell_start.push(pos as u32);
                prev = key;
            }
            self.pos_cell.push((self.cell_keys.len() - 1) as u32);
            self.point_pos[i as usize] = pos as u32;
        }
        let cells = self.cell_keys.len();
        self.cell_start.push(n as u32);
        self.xs.extend(self.order.iter().map(|&i| x[i as usize]));
        self.ys.extend(self.order.iter().map(|&i| y[i as usize]));
        self.zs.extend(self.order.iter().map(|&i| z[i as usize]));
        // Padding for the range kernels' last step (never within ε: masked off, and at +∞).
        for v in [&mut self.xs, &mut self.ys, &mut self.zs] {
            v.extend([f32::INFINITY; LANES]);
        }
        // Neighbourhood runs. For row offset r (dy, dz), the wanted key range of cell c is
        // [lo, lo + 2] (cells ix − 1 ..= ix + 1 of row (iy + dy − 1, iz + dz − 1)), and lo grows
        // with c, so one pointer per row offset walks the sorted keys once. The pointer moves by
        // up to 4 cells per step without data-dependent branches (mispredicted branches were
        // most of the cost of these short runs); only a jump to another row loops. The run then
        // holds the next 0–3 cells whose keys are ≤ lo + 2 (keys are distinct).
        self.runs.reserve(cells);
        // Sentinels above every key, so the steps and run ends need no bounds tests.
        self.cell_keys.extend([u64::MAX; 7]);
        let keys = &self.cell_keys;
        // lo = key + offset_r − base; coordinates are ≥ 1, so key ≥ base and the wrapping sum is
        // the true, non-negative key.
        let base = 1 + (1u64 << sy) + (1u64 << sz);
        let offset: [u64; 9] = std::array::from_fn(|r| {
            (((r as u64 % 3) << sy) + ((r as u64 / 3) << sz)).wrapping_sub(base)
        });
        let mut ptr = [0usize; 9];
        for &key in &keys[..cells] {
            let mut runs = [(0u32, 0u32); 9];
            for r in 0..9 {
                let lo = key.wrapping_add(offset[r]);
                let hi = lo + 2;
                let mut p = ptr[r];
                loop {
                    let step = (keys[p] < lo) as usize
                        + (keys[p + 1] < lo) as usize
                        + (keys[p + 2] < lo) as usize
                        + (keys[p + 3] < lo) as usize;
                    p += step;
                    if step < 4 {
                        break;
                    }
                }
                ptr[r] = p;
                let len = (keys[p] <= hi) as usize
                    + (keys[p + 1] <= hi) as usize
                    + (keys[p + 2] <= hi) as usize;
                runs[r] = (p as u32, (p + len) as u32);
            }
            self.runs.push(runs);
        }
        self.cell_keys.truncate(cells);
    }

    /// Stable LSD radix sort of (`keys`, `order`) by the low `bits` bits of `keys`, in as few
    /// passes of at most [`MAX_RADIX_BITS`] bits as possible.
    fn radix_sort(&mut self, bits: u32) {
        let n = self.keys.len();
        let passes = bits.div_ceil(MAX_RADIX_BITS).max(1);
        let digit = bits.div_ceil(passes);
        let buckets = 1usize << digit;
        let mask = (buckets - 1) as u64;
        self.keys_tmp.clear();
        self.keys_tmp.resize(n, 0);
        self.idx_tmp.clear();
        self.idx_tmp.resize(n, 0);
        for pass in 0..passes {
            let shift = pass * digit;
            self.histogram.clear();
            self.histogram.resize(buckets, 0);
            for &k in &self.keys {
                self.histogram[((k >> shift) & mask) as usize] += 1;
            }
            let mut acc = 0u32;
            for h in self.histogram.iter_mut() {
                let k = *h;
                *h = acc;
                acc += k;
            }
            for (&k, &i) in self.keys.iter().zip(&self.order) {
                let slot = &mut self.histogram[((k >> shift) & mask) as usize];
                self.keys_tmp[*slot as usize] = k;
                self.idx_tmp[*slot as usize] = i;
                *slot += 1;
            }
            std::mem::swap(&mut self.keys, &mut self.keys_tmp);
            std::mem::swap(&mut self.order, &mut self.idx_tmp);
        }
    }

    /// Number of non-empty cells.
    pub fn cells(&self) -> usize {
        self.cell_keys.len()
    }

    /// |N_ε(p_i)| for every point (eq. 4), the point itself included, written into `counts`.
    ///
    /// Every point scans the 27 cells around it; the inner loop over a cell's contiguous
    /// coordinates is branch-free so the compiler vectorises it.
    pub fn neighbour_counts(&mut self, counts: &mut Vec<u32>) {
        let n = self.order.len();
        counts.clear();
        counts.resize(n, 0);
        let mut local = std::mem::take(&mut self.scratch);
        local.clear();
        local.resize(n + LANES, 0);
        let eps2 = self.eps2;
        let (xs, ys, zs) = (&self.xs, &self.ys, &self.zs);
        for c in 0..self.cells() {
            let (s, e) = (self.cell_start[c] as usize, self.cell_start[c + 1] as usize);
            // Forward half-shell (cells after this one in key order, hence after it in memory):
            // the next cell of this row, and the runs of rows 5..9 (dy = +1 at dz = 0, and dz = +1).
            let runs = &self.runs[c];
            let cs = &self.cell_start;
            let mut fwd = [(0usize, 0usize); 5];
            // The rest of this row (cell ix + 1), then rows 5..9; the first range is widened to
            // start right after each point of this cell in turn.
            fwd[0] = (e, cs[runs[4].1 as usize] as usize);
            for r in 0..4 {
                let (c0, c1) = runs[5 + r];
                fwd[r + 1] = (cs[c0 as usize] as usize, cs[c1 as usize] as usize);
            }
            for a in s..e {
                let (ax, ay, az) = (xs[a], ys[a], zs[a]);
                // The point itself; pairs with earlier points of its cell and with backward cells
                // were added to `local[a]` when those points were scanned.
                let (left, right) = local.split_at_mut(a + 1);
                // The rest of its cell and of its row: one contiguous range after it.
                fwd[0].0 = a + 1;
                let mut hits = [0u32; LANES];
                for &(ds, de) in &fwd {
                    count_and_mark(
                        xs,
                        ys,
                        zs,
                        right,
                        ds,
                        de,
                        a + 1,
                        [ax, ay, az],
                        eps2,
                        &mut hits,
                    );
                }
                left[a] += 1 + hits.iter().sum::<u32>();
            }
        }
        for (pos, &i) in self.order.iter().enumerate() {
            counts[i as usize] = local[pos];
        }
        self.scratch = local;
    }

    /// min(|N_ε(p)|, `cap`) for every grid position p (the point `order()[p]`): scanning stops
    /// once a point has `cap` neighbours (DBSCAN only needs to know whether |N_ε| ≥ μ).
    pub fn neighbour_counts_capped_by_position(&self, counts: &mut Vec<u32>, cap: u32) {
        let n = self.order.len();
        counts.clear();
        counts.resize(n, 0);
        let (xs, ys, zs, cs) = (&self.xs, &self.ys, &self.zs, &self.cell_start);
        for c in 0..self.cells() {
            let runs = &self.runs[c];
            for a in cs[c] as usize..cs[c + 1] as usize {
                let (ax, ay, az) = (xs[a], ys[a], zs[a]);
                let mut hits = 0u32;
                for &(c0, c1) in runs {
                    let (ds, de) = (cs[c0 as usize] as usize, cs[c1 as usize] as usize);
                    hits += count_within(xs, ys, zs, ds, de, [ax, ay, az], self.eps2);
                    if hits >= cap {
                        break;
                    }
                }
                counts[a] = hits.min(cap);
            }
        }
    }

    /// Number of points in the grid.
    #[inline]
    pub fn len(&self) -> usize {
        self.order.len()
    }

    /// Whether the grid holds no points.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.order.is_empty()
    }

    /// ε² of the last build, mm².
    #[inline]
    pub fn epsilon2_mm2(&self) -> f32 {
        self.eps2
    }

    /// Coordinates by grid position (position p holds the point `order()[p]`).
    #[inline]
    pub fn coords(&self) -> (&[f32], &[f32], &[f32]) {
        let n = self.order.len();
        (&self.xs[..n], &self.ys[..n], &self.zs[..n])
    }

    /// The point index at each grid position (points grouped by cell, cells in key order,
    /// ascending index within a cell).
    #[inline]
    pub fn order(&self) -> &[u32] {
        &self.order
    }

    /// The grid position of each point.
    #[inline]
    pub fn positions(&self) -> &[u32] {
        &self.point_pos
    }

    /// The cell of each grid position.
    #[inline]
    pub fn cell_of_position(&self) -> &[u32] {
        &self.pos_cell
    }

    /// Start of each cell's positions (len = cells + 1): cell c holds the positions
    /// `cell_starts()[c]..cell_starts()[c + 1]`.
    #[inline]
    pub fn cell_starts(&self) -> &[u32] {
        &self.cell_start
    }

    /// The 9 runs of consecutive cells `(first, end)` that cover the 27 cells around cell `c`
    /// (empty cells are simply absent).
    #[inline]
    pub fn cell_runs(&self, c: usize) -> &[(u32, u32); 9] {
        &self.runs[c]
    }
}

/// Lanes per step of the range kernels; the grid's coordinate arrays (and the density marks)
/// carry this many padding entries past the last point.
const LANES: usize = 8;

/// Ranges longer than this take the plain loop (few of them with the default decimation, nearly
/// all of them in dense clouds, so the choice itself is well predicted).
const LONG_RANGE: usize = 4 * LANES;

/// ‖p − a‖² ≤ eps2 for the [`LANES`] points of a chunk, as 0/1, the first `live` lanes only.
#[inline(always)]
fn chunk_hits(
    x: &[f32; LANES],
    y: &[f32; LANES],
    z: &[f32; LANES],
    a: [f32; 3],
    eps2: f32,
    live: usize,
) -> [u32; LANES] {
    // Lane indices as u32, so the mask is a 32-bit compare like the distance test.
    const LANE: [u32; LANES] = [0, 1, 2, 3, 4, 5, 6, 7];
    let live = live.min(LANES) as u32;
    let mut h = [0u32; LANES];
    for l in 0..LANES {
        let (dx, dy, dz) = (x[l] - a[0], y[l] - a[1], z[l] - a[2]);
        let d2 = dx * dx + dy * dy + dz * dz;
        h[l] = ((d2 <= eps2) as u32) & ((LANE[l] < live) as u32);
    }
    h
}

/// Number of positions b in `ds..de` with ‖p_b − a‖² ≤ `eps2`.
///
/// A short range (ε-cells of a few points, as with the default decimation) is scanned in chunks
/// of [`LANES`] positions, the lanes at or past `de` masked off: a range of up to [`LANES`]
/// positions is one step with no data-dependent branch, where the trip-count branches of a
/// plain loop over such short, varying ranges mispredict (that was most of the cost). Ranges
/// longer than [`LONG_RANGE`] (dense clouds) take the plain loop, which the compiler vectorises
/// well. The arrays must extend [`LANES`] entries past `de`.
#[inline]
fn count_within(
    xs: &[f32],
    ys: &[f32],
    zs: &[f32],
    ds: usize,
    de: usize,
    a: [f32; 3],
    eps2: f32,
) -> u32 {
    if de - ds > LONG_RANGE {
        let (xs, ys, zs) = (&xs[ds..de], &ys[ds..de], &zs[ds..de]);
        let mut hits = 0u32;
        for i in 0..xs.len().min(ys.len()).min(zs.len()) {
            let (dx, dy, dz) = (xs[i] - a[0], ys[i] - a[1], zs[i] - a[2]);
            hits += (dx * dx + dy * dy + dz * dz <= eps2) as u32;
        }
        return hits;
    }
    let mut acc = [0u32; LANES];
    let mut s = ds;
    // At least one chunk (an empty range is all masked lanes); the chunks always exist.
    while let (Some(x), Some(y), Some(z)) = (
        xs[s..].first_chunk::<LANES>(),
        ys[s..].first_chunk::<LANES>(),
        zs[s..].first_chunk::<LANES>(),
    ) {
        let h = chunk_hits(x, y, z, a, eps2, de - s);
        for l in 0..LANES {
            acc[l] += h[l];
        }
        s += LANES;
        if s >= de {
            break;
        }
    }
    acc.iter().sum()
}

/// Like [`count_within`], adding the hits lane by lane to `hits` (summed once per point, after
/// all its ranges) and each hit to `marks[b − base]` (the other side of each pair); `marks`
/// must extend [`LANES`] entries past `de − base`.
#[inline]
#[allow(clippy::too_many_arguments)]
fn count_and_mark(
    xs: &[f32],
    ys: &[f32],
    zs: &[f32],
    marks: &mut [u32],
    ds: usize,
    de: usize,
    base: usize,
    a: [f32; 3],
    eps2: f32,
    hits: &mut [u32; LANES],
) {
    if de - ds > LONG_RANGE {
        let (xs, ys, zs) = (&xs[ds..de], &ys[ds..de], &zs[ds..de]);
        let marks = &mut marks[ds - base..de - base];
        let mut sum = 0u32;
        for i in 0..xs.len().min(ys.len()).min(zs.len()).min(marks.len()) {
            let (dx, dy, dz) = (xs[i] - a[0], ys[i] - a[1], zs[i] - a[2]);
            let h = (dx * dx + dy * dy + dz * dz <= eps2) as u32;
            marks[i] += h;
            sum += h;
        }
        hits[0] += sum;
        return;
    }
    let mut acc = *hits;
    let mut s = ds;
    // At least one chunk (an empty range is all masked lanes); the chunks always exist.
    while let (Some(x), Some(y), Some(z), Some(m)) = (
        xs[s..].first_chunk::<LANES>(),
        ys[s..].first_chunk::<LANES>(),
        zs[s..].first_chunk::<LANES>(),
        marks[s - base..].first_chunk_mut::<LANES>(),
    ) {
        let h = chunk_hits(x, y, z, a, eps2, de - s);
        for l in 0..LANES {
            m[l] += h[l];
            acc[l] += h[l];
        }
        s += LANES;
        if s >= de {
            break;
        }
    }
    *hits = acc;
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    fn brute_counts(x: &[f32], y: &[f32], z: &[f32], eps: f32) -> Vec<u32> {
        let n = x.len();
        (0..n)
            .map(|i| {
                (0..n)
                    .filter(|&j| {
                        let d =
                            (x[i] - x[j]).powi(2) + (y[i] - y[j]).powi(2) + (z[i] - z[j]).powi(2);
                        d <= eps * eps
                    })
                    .count() as u32
            })
            .collect()
    }

    #[test]
    fn counts_and_neighbours_match_brute_force() {
        let mut rng = Rng::new(3);
        let n = 600;
        let x: Vec<f32> = (0..n).map(|_| (rng.unit_f64() * 200.0) as f32).collect();
        let y: Vec<f32> = (0..n)
            .map(|_| (rng.unit_f64() * 200.0 - 100.0) as f32)
            .collect();
        let z: Vec<f32> = (0..n)
            .map(|_| (rng.unit_f64() * 50.0 + 500.0) as f32)
            .collect();
        let mut g = Grid::default();
        g.build(&x, &y, &z, 17.0);
        let mut counts = Vec::new();
        g.neighbour_counts(&mut counts);
        assert_eq!(counts, brute_counts(&x, &y, &z, 17.0));
        let mut capped = Vec::new();
        g.neighbour_counts_capped_by_position(&mut capped, 3);
        let want: Vec<u32> = g
            .order()
            .iter()
            .map(|&i| counts[i as usize].min(3))
            .collect();
        assert_eq!(capped, want);
        // Positions and order are inverse permutations; cells group positions.
        for (p, &i) in g.order().iter().enumerate() {
            assert_eq!(g.positions()[i as usize] as usize, p);
            let c = g.cell_of_position()[p] as usize;
            assert!((g.cell_starts()[c] as usize..g.cell_starts()[c + 1] as usize).contains(&p));
        }
        // The runs of each point's cell hold every point within ε.
        let (xs, ys, zs) = g.coords();
        for i in (0..n).step_by(37) {
            let p = g.positions()[i] as usize;
            let mut got = Vec::new();
            for &(c0, c1) in g.cell_runs(g.cell_of_position()[p] as usize) {
                let (s, e) = (g.cell_starts()[c0 as usize], g.cell_starts()[c1 as usize]);
                for b in s as usize..e as usize {
                    let d =
                        (xs[b] - xs[p]).powi(2) + (ys[b] - ys[p]).powi(2) + (zs[b] - zs[p]).powi(2);
                    if d <= 17.0 * 17.0 {
                        got.push(g.order()[b] as usize);
                    }
                }
            }
            got.sort_unstable();
            let want: Vec<usize> = (0..n)
                .filter(|&j| {
                    (x[i] - x[j]).powi(2) + (y[i] - y[j]).powi(2) + (z[i] - z[j]).powi(2)
                        <= 17.0 * 17.0
                })
                .collect();
            assert_eq!(got, want);
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(48))]
        /// Exact counts whatever the scale: from a few cells to spans beyond the 2²¹ cells per
        /// axis a key can hold (the outermost cells then absorb the rest, which stays exact).
        #[test]
        fn counts_exact_at_any_scale(
            pts in proptest::collection::vec((0f32..1.0, 0f32..1.0, 0f32..1.0), 1..120),
            span in proptest::sample::select(vec![10f32, 1000.0, 10000.0]),
            eps in proptest::sample::select(vec![0.001f32, 0.5, 3.0, 50.0]),
        ) {
            let x: Vec<f32> = pts.iter().map(|p| p.0 * span).collect();
            let y: Vec<f32> = pts.iter().map(|p| p.1 * span * 0.5 - 200.0).collect();
            let z: Vec<f32> = pts.iter().map(|p| p.2 * span + 200.0).collect();
            let mut g = Grid::default();
            g.build(&x, &y, &z, eps);
            let mut counts = Vec::new();
            g.neighbour_counts(&mut counts);
            proptest::prop_assert_eq!(counts, brute_counts(&x, &y, &z, eps));
        }
    }

    #[test]
    fn pair_across_the_last_representable_cell() {
        // ε = 0.01 mm over 50 m: 5·10⁶ cells along x, beyond the 2²¹ a key can hold. A pair
        // 0.006 mm apart on either side of cell 2²¹ − 1 must still see each other (the cells
        // from there on are merged into the last one; without that, the second point's x cell
        // would carry into the y bits of the key).
        let eps = 0.01f32;
        let edge = ((1u32 << 21) - 1) as f32 * eps;
        let x = vec![0.0, edge - 0.003, edge + 0.003, 50_000.0];
        let y = vec![0.0; 4];
        let z = vec![500.0; 4];
        let mut g = Grid::default();
        g.build(&x, &y, &z, eps);
        let mut counts = Vec::new();
        g.neighbour_counts(&mut counts);
        assert_eq!(counts, brute_counts(&x, &y, &z, eps));
        assert_eq!(counts, vec![1, 2, 2, 1]);
    }

    #[test]
    fn empty_and_single() {
        let mut g = Grid::default();
        g.build(&[], &[], &[], 5.0);
        let mut c = Vec::new();
        g.neighbour_counts(&mut c);
        assert!(c.is_empty());
        g.build(&[1.0], &[2.0], &[3.0], 5.0);
        g.neighbour_counts(&mut c);
        assert_eq!(c, vec![1]);
    }
}
