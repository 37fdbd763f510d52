//! The project's one percentile definition, of a batch and, in constant memory, of a stream.
//!
//! **Definition (nearest rank).** The `p`-quantile (`p` in 0..=1, clamped) of `n` values is the
//! `⌈p·n⌉`-th smallest, the rank clamped to `1..=n`: always one of the values, never an
//! interpolation between two. The median of an even count is therefore the lower of the two
//! middle values (of 1, 2, 3, 4 it is 2), `p = 0` is the minimum and `p = 1` the maximum. This is
//! method 1 of Hyndman & Fan (1996) (`inverted_cdf` in NumPy ≥ 1.22, `type = 1` in R).
//!
//! Every reported percentile and median uses it: the run loop's and the nodes' latency
//! summaries ([`Quantiles`]), the evaluation's timing figures and distance spreads, the link
//! probe's round trips, the codec measurements, the near surface of a cluster
//! (`Cluster::near_mm`) and the shading range of the rendered depth images. All of them find
//! the rank with [`nearest_rank`].

/// The 1-based rank of the nearest-rank `p`-quantile of `n` values: `⌈p·n⌉` clamped to
/// `1..=n` (`p` clamped to 0..=1; a NaN `p` counts as 0). `n` must be > 0.
pub fn nearest_rank(p: f64, n: usize) -> usize {
    let p = if p.is_nan() { 0.0 } else { p.clamp(0.0, 1.0) };
    ((p * n as f64).ceil() as usize).clamp(1, n.max(1))
}

/// The nearest-rank percentile `p` (0..=1) of values sorted in ascending order; `None` if
/// empty. The values are not checked: sort them (e.g. with `f64::total_cmp`) first.
pub fn percentile_sorted(sorted: &[f64], p: f64) -> Option<f64> {
    (!sorted.is_empty()).then(|| sorted[nearest_rank(p, sorted.len()) - 1])
}

/// The nearest-rank percentile `p` (0..=1) of unsorted values, non-finite ones left out;
/// `None` if no finite value remains.
pub fn percentile(values: &[f64], p: f64) -> Option<f64> {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    percentile_sorted(&v, p)
}

/// Smallest value a [`Quantiles`] tells apart, ms (1 µs); smaller values count as this.
const Q_MIN: f64 = 1e-3;
/// Relative width of a [`Quantiles`] bucket: a reported quantile is within 0.05 % of the
/// nearest-rank sample.
const Q_STEP: f64 = 1.001;
/// Buckets from [`Q_MIN`] to 1e5 ms (100 s); larger values count in the last one.
const Q_BUCKETS: usize = 18_433;

/// Nearest-rank quantiles of a stream of non-negative values (ms) in constant memory: a
/// log-spaced histogram (0.1 % buckets, 1 µs .. 100 s; 72 KiB once the first value arrives),
/// so that an hour-long run at 90 fps does not grow. The maximum is exact.
#[derive(Debug, Clone, Default)]
pub struct Quantiles {
    counts: Vec<u32>,
    n: u64,
    max: f64,
}

impl Quantiles {
    fn bucket(x: f64) -> usize {
        if x <= Q_MIN {
            return 0;
        }
        ((x / Q_MIN).ln() / Q_STEP.ln())
            .floor()
            .clamp(0.0, (Q_BUCKETS - 1) as f64) as usize
    }

    /// Adds a value; non-finite values are ignored.
    pub fn push(&mut self, x: f64) {
        if !x.is_finite() {
            return;
        }
        if self.counts.is_empty() {
            self.counts = vec![0; Q_BUCKETS];
            self.max = x;
        }
        let b = Self::bucket(x);
        self.counts[b] = self.counts[b].saturating_add(1);
        self.n += 1;
        self.max = self.max.max(x);
    }

    /// Values added.
    pub fn len(&self) -> u64 {
        self.n
    }

    /// No values yet.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Nearest-rank quantile `p` (0..=1): the geometric centre of the bucket holding the
    /// ⌈p·n⌉-th value (the exact maximum for p = 1); `None` if empty.
    pub fn quantile(&self, p: f64) -> Option<f64> {
        if self.n == 0 {
            return None;
        }
        let rank = nearest_rank(p, usize::try_from(self.n).unwrap_or(usize::MAX)) as u64;
        if rank == self.n {
            return Some(self.max);
        }
        let mut seen = 0u64;
        for (b, &c) in self.counts.iter().enumerate() {
            seen += u64::from(c);
            if seen >= rank {
                let centre = if b == 0 {
                    Q_MIN
                } else {
                    Q_MIN * Q_STEP.powf(b as f64 + 0.5)
                };
                return Some(centre.min(self.max));
            }
        }
        Some(self.max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_rank_percentiles() {
        let v: Vec<f64> = (1..=100).rev().map(f64::from).collect();
        assert_eq!(percentile(&v, 0.5), Some(50.0));
        assert_eq!(percentile(&v, 0.99), Some(99.0));
        assert_eq!(percentile(&v, 1.0), Some(100.0));
        assert_eq!(percentile(&v, 0.0), Some(1.0));
        assert_eq!(percentile(&[], 0.5), None);
        assert_eq!(percentile(&[3.0], 0.99), Some(3.0));
        // The median of an even count is the lower middle value, not their mean.
        assert_eq!(percentile(&[4.0, 1.0, 3.0, 2.0], 0.5), Some(2.0));
        assert_eq!(percentile(&[f64::NAN, 2.0, f64::INFINITY], 0.5), Some(2.0));
        assert_eq!(percentile(&[f64::NAN], 0.5), None);
        assert_eq!(
            percentile_sorted(&[1.0, 2.0, 3.0, 4.0, 5.0], 0.95),
            Some(5.0)
        );
        assert_eq!(percentile_sorted(&[], 0.5), None);
    }

    #[test]
    fn ranks_at_the_edges() {
        assert_eq!(nearest_rank(0.0, 10), 1);
        assert_eq!(nearest_rank(0.1, 10), 1);
        assert_eq!(nearest_rank(0.1000001, 10), 2);
        assert_eq!(nearest_rank(0.5, 4), 2);
        assert_eq!(nearest_rank(0.5, 5), 3);
        assert_eq!(nearest_rank(1.0, 10), 10);
        assert_eq!(nearest_rank(2.0, 10), 10);
        assert_eq!(nearest_rank(-1.0, 10), 1);
        assert_eq!(nearest_rank(f64::NAN, 10), 1);
    }

    proptest::proptest! {
        /// The constant-memory quantiles agree with the exact nearest-rank percentile within
        /// the bucket width, and the maximum is exact.
        #[test]
        fn quantiles_match_the_exact_percentiles(
            v in proptest::collection::vec(0.002f64..5_000.0, 1..400),
            p in 0.0f64..1.0,
        ) {
            let mut q = Quantiles::default();
            for &x in &v {
                q.push(x);
            }
            let exact = percentile(&v, p).unwrap();
            let approx = q.quantile(p).unwrap();
            // Half a bucket: √1.001 − 1 ≈ 5.0e-4.
            proptest::prop_assert!((approx / exact - 1.0).abs() <= 5.1e-4, "{approx} vs {exact}");
            proptest::prop_assert_eq!(q.quantile(1.0), percentile(&v, 1.0));
            proptest::prop_assert_eq!(q.len(), v.len() as u64);
        }
    }

    #[test]
    fn quantiles_do_not_grow_with_the_run() {
        let mut q = Quantiles::default();
        assert!(q.is_empty() && q.quantile(0.5).is_none());
        q.push(f64::NAN);
        assert!(q.is_empty());
        for i in 0..1_000_000u32 {
            q.push(f64::from(i % 1000) * 0.01);
        }
        assert_eq!(q.counts.len(), Q_BUCKETS);
        assert_eq!(q.len(), 1_000_000);
        // Values below 1 µs and above 100 s are kept in the end buckets.
        q.push(0.0);
        q.push(1e9);
        assert_eq!(q.quantile(1.0), Some(1e9));
        assert_eq!(q.quantile(0.0), Some(Q_MIN));
    }
}
