//! Nearest-rank percentiles of a batch and, in constant memory, of a stream: the latency
//! summaries of the run loop and of the nodes.

/// Nearest-rank percentile `p` (0..=1) of unsorted values; `None` if empty.
pub fn percentile(values: &[f64], p: f64) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let rank = (p.clamp(0.0, 1.0) * v.len() as f64).ceil() as usize;
    Some(v[rank.clamp(1, v.len()) - 1])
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
        let rank = ((p.clamp(0.0, 1.0) * self.n as f64).ceil() as u64).clamp(1, self.n);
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
