//! Step 3: PROSAC plane fit (eq. 6–9) with Chum & Matas' (2005) stopping rule.
//!
//! Hypothesis n draws 3 distinct points uniformly from the top m(n) = min(N, m₀ + n) points by
//! confidence (eq. 6), builds the plane normal l = (P_b − P_a) × (P_c − P_a) (eq. 7), and scores
//! its support I = #{i : Dist(p_i, π) ≤ τ} (eq. 9) over all N points. The model of largest
//! support is π*; ties keep the earlier one.
//!
//! Stopping (the paper gives none): Chum & Matas, "Matching with PROSAC — progressive sample
//! consensus", CVPR 2005, Section 2.2. For the current best model and each sampling-set size n
//! (checked on a geometric grid of n from m₀ to N), with I_n its support among the top n points:
//! * non-randomness: I_n ≥ I_min(n), the support a random model reaches with probability < ψ,
//!   I_min(n) = m + β(n − m) + z_{1−ψ}·√(β(1 − β)(n − m)) (normal approximation of the binomial,
//!   m = 3);
//! * maximality: k_n(η₀) = ln η₀ / ln(1 − P_n), P_n = ∏_{j<3} (I_n − j)/(n − j), the number of
//!   samples after which a better model would have been drawn with probability ≥ 1 − η₀.
//!
//! PROSAC stops once the hypotheses drawn reach min over non-random n of k_n, or at
//! `max_iterations`. A sample of collinear (or coincident) points is degenerate: it counts as an
//! iteration but yields no model. The best plane is then refitted by least squares (PCA) on its
//! support and its support recomputed.

use crate::config::{NStar, ProsacConfig, StopRule};
use crate::pca::{cross, moments, sym_eigen};
use crate::rng::Rng;
use crate::scene::{Plane, PlaneFit};

/// Reusable buffers of the PROSAC stage.
#[derive(Debug, Default, Clone)]
pub struct Prosac {
    checkpoints: Vec<usize>,
    i_min: Vec<f64>,
    inlier_idx: Vec<usize>,
}

/// Plane through three points (eq. 7), unit normal, `None` when they are (nearly) collinear.
pub fn plane_from_points(a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> Option<Plane> {
    let ab = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let ac = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
    let l = cross(ab, ac);
    let norm = (l[0] * l[0] + l[1] * l[1] + l[2] * l[2]).sqrt();
    let scale = (ab[0] * ab[0] + ab[1] * ab[1] + ab[2] * ab[2]).sqrt()
        * (ac[0] * ac[0] + ac[1] * ac[1] + ac[2] * ac[2]).sqrt();
    // |ab × ac| = |ab||ac| sin θ: reject θ below ~0.06°.
    if scale == 0.0 || norm.is_nan() || norm <= 1e-3 * scale {
        return None;
    }
    let n = [l[0] / norm, l[1] / norm, l[2] / norm];
    let d = -(n[0] * a[0] + n[1] * a[1] + n[2] * a[2]);
    Some(oriented(Plane { normal: n, d_mm: d }))
}

/// The same plane with its normal flipped, if needed, so the camera centre is on the positive side.
fn oriented(p: Plane) -> Plane {
    if p.d_mm < 0.0 {
        Plane {
            normal: [-p.normal[0], -p.normal[1], -p.normal[2]],
            d_mm: -p.d_mm,
        }
    } else {
        p
    }
}

/// Support of `plane` (eq. 9: points within `tau` mm), stopping early once it can no longer
/// exceed `beat` (then the returned count is ≤ `beat`).
pub fn support(x: &[f32], y: &[f32], z: &[f32], plane: &Plane, tau: f32, beat: usize) -> usize {
    let (a, b, c, d) = (
        plane.normal[0] as f32,
        plane.normal[1] as f32,
        plane.normal[2] as f32,
        plane.d_mm as f32,
    );
    let n = x.len();
    let mut count = 0usize;
    let mut start = 0usize;
    const CHUNK: usize = 512;
    while start < n {
        let end = (start + CHUNK).min(n);
        let mut k = 0u32;
        for i in start..end {
            let s = a * x[i] + b * y[i] + c * z[i] + d;
            k += (s.abs() <= tau) as u32;
        }
        count += k as usize;
        start = end;
        if count + (n - start) <= beat {
            return count;
        }
    }
    count
}

/// The initial sampling range m₀ of eq. 6 for a cloud of `n` points: `prosac.m0`, raised to
/// ⌈`prosac.m0_fraction` · n⌉ on large clouds, at most n.
pub fn initial_range(cfg: &ProsacConfig, n: usize) -> usize {
    let scaled = (cfg.m0_fraction * n as f64).ceil() as usize;
    cfg.m0.max(scaled).min(n).max(3)
}

/// Inverse of the standard normal CDF (Acklam's rational approximation, |error| < 1.2e-9).
pub fn normal_quantile(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969683028665376e+01,
        2.209460984245205e+02,
        -2.759285104469687e+02,
        1.38357751867269e+02,
        -3.066479806614716e+01,
        2.506628277459239e+00,
    ];
    const B: [f64; 5] = [
        -5.447609879822406e+01,
        1.615858368580409e+02,
        -1.556989798598866e+02,
        6.680131188771972e+01,
        -1.328068155288572e+01,
    ];
    const C: [f64; 6] = [
        -7.784894002430293e-03,
        -3.223964580411365e-01,
        -2.400758277161838e+00,
        -2.549732539343734e+00,
        4.374664141464968e+00,
        2.938163982698783e+00,
    ];
    const D: [f64; 4] = [
        7.784695709041462e-03,
        3.224671290700398e-01,
        2.445134137142996e+00,
        3.754408661907416e+00,
    ];
    let plow = 0.02425;
    if p < plow {
        let q = (-2.0 * p.ln()).sqrt();
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    } else if p <= 1.0 - plow {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    } else {
        -normal_quantile(1.0 - p)
    }
}

impl Prosac {
    /// Fits π* to the cloud (x, y, z) whose confidence order is `order` (eq. 6–9).
    /// Returns `None` when no hypothesis reaches `min_support`.
    pub fn fit(
        &mut self,
        x: &[f32],
        y: &[f32],
        z: &[f32],
        order: &[u32],
        cfg: &ProsacConfig,
    ) -> Option<PlaneFit> {
        let n_pts = x.len();
        if n_pts < 3 {
            return None;
        }
        let tau = cfg.tau_mm as f32;
        let m0 = initial_range(cfg, n_pts);
        self.prepare_checkpoints(m0, n_pts, cfg);
        let mut rng = Rng::new(cfg.seed);
        let mut best: Option<(Plane, usize)> = None;
        let mut k_star = f64::INFINITY;
        let mut t = 0usize;
        let p = |i: u32| {
            let i = i as usize;
            [f64::from(x[i]), f64::from(y[i]), f64::from(z[i])]
        };
        while t < cfg.max_iterations {
            // Sampling range m(t) = min(N, m0 + t) (eq. 6).
            let m = n_pts.min(m0 + t);
            let a = rng.below(m);
            let mut b = rng.below(m - 1);
            if b >= a {
                b += 1;
            }
            let (lo, hi) = if a < b { (a, b) } else { (b, a) };
            let mut c = rng.below(m - 2);
            if c >= lo {
                c += 1;
            }
            if c >= hi {
                c += 1;
            }
            t += 1;
            let Some(plane) = plane_from_points(p(order[a]), p(order[b]), p(order[c])) else {
                continue;
            };
            let beat = best.map_or(0, |(_, s)| s);
            let s = support(x, y, z, &plane, tau, beat);
            if s > beat {
                best = Some((plane, s));
                if cfg.stop_rule == StopRule::ChumMatas {
                    k_star = self.stopping_length(x, y, z, order, &plane, tau, cfg.eta0);
                }
            }
            if cfg.stop_rule == StopRule::ChumMatas && (t as f64) >= k_star {
                break;
            }
        }
        let (mut plane, mut inliers) = best?;
        if cfg.refit {
            if let Some(refit) = self.refit(x, y, z, &plane, tau) {
                let s = support(x, y, z, &refit, tau, 0);
                if s >= 3 {
                    plane = refit;
                    inliers = s;
                }
            }
        }
        if inliers < cfg.min_support {
            return None;
        }
        Some(PlaneFit {
            plane,
            inliers,
            iterations: t,
        })
    }

    fn prepare_checkpoints(&mut self, m0: usize, n: usize, cfg: &ProsacConfig) {
        self.checkpoints.clear();
        self.i_min.clear();
        let z = normal_quantile(1.0 - cfg.psi);
        let beta = cfg.beta;
        let mut k = if cfg.n_star == NStar::Global { n } else { m0 };
        loop {
            self.checkpoints.push(k);
            let r = (k - 3) as f64;
            self.i_min
                .push(3.0 + beta * r + z * (beta * (1.0 - beta) * r).sqrt());
            if k == n {
                break;
            }
            k = (k + 1).max((k as f64 * 1.05).ceil() as usize).min(n);
        }
    }

    /// min over non-random checkpoints n of k_n(η₀) for `plane` (Chum & Matas maximality).
    #[allow(clippy::too_many_arguments)]
    fn stopping_length(
        &self,
        x: &[f32],
        y: &[f32],
        z: &[f32],
        order: &[u32],
        plane: &Plane,
        tau: f32,
        eta0: f64,
    ) -> f64 {
        let (a, b, c, d) = (
            plane.normal[0] as f32,
            plane.normal[1] as f32,
            plane.normal[2] as f32,
            plane.d_mm as f32,
        );
        let mut best = f64::INFINITY;
        let mut count = 0usize;
        let mut pos = 0usize;
        for (ci, &n) in self.checkpoints.iter().enumerate() {
            while pos < n {
                let i = order[pos] as usize;
                let s = a * x[i] + b * y[i] + c * z[i] + d;
                count += (s.abs() <= tau) as usize;
                pos += 1;
            }
            if (count as f64) < self.i_min[ci] || count < 3 {
                continue;
            }
            let nf = n as f64;
            let cf = count as f64;
            let p_all = (cf / nf) * ((cf - 1.0) / (nf - 1.0)) * ((cf - 2.0) / (nf - 2.0));
            let k = if p_all >= 1.0 {
                1.0
            } else {
                (eta0.ln() / (1.0 - p_all).ln()).max(1.0)
            };
            best = best.min(k);
        }
        best
    }

    /// Least-squares plane (smallest principal axis through the centroid) of the support of
    /// `plane`.
    fn refit(&mut self, x: &[f32], y: &[f32], z: &[f32], plane: &Plane, tau: f32) -> Option<Plane> {
        self.inlier_idx.clear();
        let (a, b, c, d) = (
            plane.normal[0] as f32,
            plane.normal[1] as f32,
            plane.normal[2] as f32,
            plane.d_mm as f32,
        );
        for i in 0..x.len() {
            if (a * x[i] + b * y[i] + c * z[i] + d).abs() <= tau {
                self.inlier_idx.push(i);
            }
        }
        if self.inlier_idx.len() < 3 {
            return None;
        }
        let m = moments(x, y, z, self.inlier_idx.iter().copied());
        let (_, axes) = sym_eigen(m.cov);
        let n = axes[2];
        if !(n[0].is_finite() && n[1].is_finite() && n[2].is_finite()) {
            return None;
        }
        let d = -(n[0] * m.mean[0] + n[1] * m.mean[1] + n[2] * m.mean[2]);
        Some(oriented(Plane { normal: n, d_mm: d }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// A tilted plane with Gaussian noise plus uniform outliers in a box.
    fn scene(
        n_plane: usize,
        n_out: usize,
        sigma: f64,
        seed: u64,
    ) -> (Vec<f32>, Vec<f32>, Vec<f32>, Plane) {
        let mut rng = Rng::new(seed);
        let nrm = {
            let v = [0.2f64, -0.9, -0.4];
            let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            [v[0] / l, v[1] / l, v[2] / l]
        };
        let truth = oriented(Plane {
            normal: nrm,
            d_mm: 600.0,
        });
        // Two in-plane directions.
        let u = {
            let c = cross(nrm, [1.0, 0.0, 0.0]);
            let l = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
            [c[0] / l, c[1] / l, c[2] / l]
        };
        let v = cross(nrm, u);
        let p0 = [-nrm[0] * 600.0, -nrm[1] * 600.0, -nrm[2] * 600.0];
        let (mut x, mut y, mut z) = (vec![], vec![], vec![]);
        for _ in 0..n_plane {
            let (s, t) = (
                rng.unit_f64() * 800.0 - 400.0,
                rng.unit_f64() * 800.0 - 400.0,
            );
            let e = rng.normal() * sigma;
            x.push((p0[0] + s * u[0] + t * v[0] + e * nrm[0]) as f32);
            y.push((p0[1] + s * u[1] + t * v[1] + e * nrm[1]) as f32);
            z.push((p0[2] + s * u[2] + t * v[2] + e * nrm[2]) as f32);
        }
        for _ in 0..n_out {
            x.push((rng.unit_f64() * 1000.0 - 500.0) as f32);
            y.push((rng.unit_f64() * 1000.0 - 500.0) as f32);
            z.push((rng.unit_f64() * 1000.0 + 300.0) as f32);
        }
        (x, y, z, truth)
    }

    fn fit(x: &[f32], y: &[f32], z: &[f32], cfg: &ProsacConfig) -> Option<PlaneFit> {
        // Uniform confidence: index order.
        let order: Vec<u32> = (0..x.len() as u32).collect();
        Prosac::default().fit(x, y, z, &order, cfg)
    }

    #[test]
    fn noisy_plane_recovered_within_1_degree_and_1_mm() {
        let (x, y, z, truth) = scene(5000, 1000, 3.0, 1);
        let cfg = ProsacConfig::default();
        let f = fit(&x, &y, &z, &cfg).unwrap();
        assert!(
            f.plane.angle_deg(&truth) < 1.0,
            "angle {}",
            f.plane.angle_deg(&truth)
        );
        assert!(
            (f.plane.d_mm - truth.d_mm).abs() < 1.0,
            "d {} vs {}",
            f.plane.d_mm,
            truth.d_mm
        );
        assert!(f.inliers >= 4500);
    }

    #[test]
    fn finds_the_plane_with_70_percent_outliers() {
        // Shuffle so outliers are spread through the sampling order.
        let (x, y, z, truth) = scene(3000, 7000, 2.0, 2);
        let mut idx: Vec<usize> = (0..x.len()).collect();
        let mut rng = Rng::new(9);
        for i in (1..idx.len()).rev() {
            idx.swap(i, rng.below(i + 1));
        }
        let xs: Vec<f32> = idx.iter().map(|&i| x[i]).collect();
        let ys: Vec<f32> = idx.iter().map(|&i| y[i]).collect();
        let zs: Vec<f32> = idx.iter().map(|&i| z[i]).collect();
        let cfg = ProsacConfig {
            max_iterations: 5000,
            ..ProsacConfig::default()
        };
        let f = fit(&xs, &ys, &zs, &cfg).unwrap();
        assert!(f.plane.angle_deg(&truth) < 1.0);
        assert!((f.plane.d_mm - truth.d_mm).abs() < 1.0);
        // Chum & Matas stopped well before the cap.
        assert!(f.iterations < 5000, "iterations {}", f.iterations);
    }

    #[test]
    fn deterministic_per_seed() {
        let (x, y, z, _) = scene(2000, 2000, 2.0, 3);
        let cfg = ProsacConfig::default();
        assert_eq!(fit(&x, &y, &z, &cfg), fit(&x, &y, &z, &cfg));
    }

    #[test]
    fn degenerate_input_gives_no_plane() {
        // All points on a line: every sample is degenerate.
        let x: Vec<f32> = (0..100).map(|i| i as f32).collect();
        let y = x.clone();
        let z: Vec<f32> = (0..100).map(|i| 500.0 + i as f32).collect();
        let cfg = ProsacConfig {
            min_support: 3,
            ..ProsacConfig::default()
        };
        assert_eq!(fit(&x, &y, &z, &cfg), None);
        assert_eq!(fit(&x[..2], &y[..2], &z[..2], &cfg), None);
    }

    #[test]
    fn quantile() {
        assert!((normal_quantile(0.95) - 1.6448536269514722).abs() < 1e-8);
        assert!((normal_quantile(0.5)).abs() < 1e-12);
        assert!((normal_quantile(0.001) + 3.090232306167813).abs() < 1e-8);
    }
}
