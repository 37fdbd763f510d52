//! Step 3c: the support surface (not in the paper) — the chosen support plane with the depth
//! sensor's smooth error across the image (its **bend**) taken out.
//!
//! A stereo camera's depth error is not only per-pixel noise. A RealSense D435 bends a flat
//! table by millimetres to more than a centimetre across the image at 0.7–1 m: on the four
//! ClearGrasp D435 frames (`fixtures/cleargrasp_real_d435`), a quadratic fitted to the table's
//! distances from its plane moves by 3–15 mm over the image, and on frame 123 only 25–54 % of
//! the table beyond 0.7 m lies within τ = 10 mm of the plane (89–92 % of the quadratic). The
//! rest of the table becomes residual points: DBSCAN clusters them, joins objects through them,
//! and pays for every one.
//!
//! The support surface is the plane plus a quadratic q(û, v̂) = c₀ + c₁û + c₂v̂ + c₃û² + c₄ûv̂ +
//! c₅v̂² over the normalised image coordinates (û, v̂ ∈ [−1, 1]; the sensor's error is a function
//! of the pixel), fitted by least squares to the signed distances of the points within
//! `plane.max_bend_mm` of the plane, reweighted with Tukey's biweight (the first fit on the points within τ, then 5 rounds, the scale from
//! the median absolute residual), so that the objects' lower parts, which also lie near the
//! plane, do not pull it. At most [`BEND_SAMPLE`] points spread over the cloud are used. q is
//! clamped to ±`plane.max_bend_mm` (beyond the table's pixels it is extrapolated). The height of
//! a point above the support is its plane distance minus q at its pixel: step 4's band and far
//! side and the separation's heights use it.
//!
//! A bend whose largest magnitude over the sampled table pixels is below half `prosac.tau_mm`
//! is not applied (q = 0; the support stays the plane): the plane band already holds such a
//! table, and every other frame keeps its output. `plane.max_bend_mm = 0` (the `paper` preset)
//! turns the step off.

/// Most points the bend is fitted on.
pub const BEND_SAMPLE: usize = 4096;
/// Tukey biweight constant (95 % efficiency for Gaussian residuals).
const TUKEY_C: f64 = 4.685;
/// Reweighting rounds.
const ROUNDS: usize = 5;
/// Share of the sampled points outside the plane band that the bend must bring into it.
pub const MIN_RECOVERED: f64 = 0.25;

/// The support surface's bend with reusable buffers.
#[derive(Debug, Default, Clone)]
pub struct SupportSurface {
    /// q's coefficients (mm) over (1, û, v̂, û², ûv̂, v̂²); all 0 when not applied.
    coeffs: [f64; 6],
    active: bool,
    /// The last fit's largest bend over the table's sampled pixels, mm, and the share of the
    /// sampled points outside the plane band that it brings into the band.
    peak_mm: f64,
    recovered: f64,
    max_mm: f32,
    half: (f32, f32),
    // Sample: normalised pixel coordinates and plane distances.
    su: Vec<f32>,
    sv: Vec<f32>,
    ss: Vec<f32>,
    weight: Vec<f64>,
    residual: Vec<f64>,
}

/// The six terms of q at (û, v̂).
fn terms(a: f64, b: f64) -> [f64; 6] {
    [1.0, a, b, a * a, a * b, b * b]
}

/// Solves the 6 × 6 system `m x = r` by Gaussian elimination with partial pivoting; `None` when
/// it is (nearly) singular.
fn solve6(mut m: [[f64; 6]; 6], mut r: [f64; 6]) -> Option<[f64; 6]> {
    for col in 0..6 {
        let piv = (col..6).max_by(|&i, &j| m[i][col].abs().total_cmp(&m[j][col].abs()))?;
        if m[piv][col].abs() < 1e-9 {
            return None;
        }
        m.swap(col, piv);
        r.swap(col, piv);
        for row in col + 1..6 {
            let f = m[row][col] / m[col][col];
            for k in col..6 {
                m[row][k] -= f * m[col][k];
            }
            r[row] -= f * r[col];
        }
    }
    let mut x = [0.0; 6];
    for row in (0..6).rev() {
        let mut acc = r[row];
        for k in row + 1..6 {
            acc -= m[row][k] * x[k];
        }
        x[row] = acc / m[row][row];
    }
    Some(x)
}

impl SupportSurface {
    /// Whether a bend is applied (the last [`SupportSurface::fit`] found one of at least half τ).
    pub fn is_active(&self) -> bool {
        self.active
    }

    /// The last fit's largest bend over the table's sampled pixels (mm) and the share of the
    /// sampled points outside the plane band it brought into it, whether or not it was applied.
    pub fn last_fit(&self) -> (f64, f64) {
        (self.peak_mm, self.recovered)
    }

    /// q's coefficients, mm, over (1, û, v̂, û², ûv̂, v̂²) (0 when not applied).
    pub fn coefficients(&self) -> [f64; 6] {
        self.coeffs
    }

    /// Fits the bend of a `width` × `height` frame: `distance(i)` is the signed distance of
    /// cloud point i (of `n`) from the support plane, mm, `pixel(i)` its pixel index. With
    /// `max_bend_mm` = 0 the surface is the plane.
    pub fn fit(
        &mut self,
        n: usize,
        (width, height): (u32, u32),
        distance: impl Fn(usize) -> f32,
        pixel: impl Fn(usize) -> u32,
        max_bend_mm: f64,
        tau_mm: f64,
    ) {
        self.coeffs = [0.0; 6];
        self.active = false;
        self.peak_mm = 0.0;
        self.recovered = 0.0;
        self.max_mm = max_bend_mm as f32;
        self.half = (width as f32 / 2.0, height as f32 / 2.0);
        if max_bend_mm <= 0.0 || n == 0 {
            return;
        }
        self.sample(n, width, &distance, &pixel);
        if self.ss.len() < 6 * 8 {
            return;
        }
        let mut c = [0.0; 6];
        // Start from the plane band: the points within τ of the plane, so that a flat step
        // beyond it (a book, a sheet on a box) does not pull the first fit; the rounds then grow
        // the fit along the table as far as it bends smoothly.
        let t0 = tau_mm as f32;
        self.weight.clear();
        self.weight.extend(
            self.ss
                .iter()
                .map(|s| if s.abs() <= t0 { 1.0 } else { 0.0 }),
        );
        for _ in 0..ROUNDS {
            let Some(next) = self.weighted_fit() else {
                return;
            };
            c = next;
            self.reweight(&c);
        }
        // Applied only when it reaches half the plane band over the table's own pixels and
        // brings into the band at least `MIN_RECOVERED` of the sampled points the plane band
        // misses.
        let peak = (0..self.ss.len())
            .filter(|&i| self.weight[i] > 0.0)
            .map(|i| self.q(&c, self.su[i], self.sv[i]).abs())
            .fold(0.0f64, f64::max);
        let t = tau_mm as f32;
        let missed = self.ss.iter().filter(|s| s.abs() > t).count();
        let now = (0..self.ss.len())
            .filter(|&i| {
                (f64::from(self.ss[i]) - self.q(&c, self.su[i], self.sv[i])).abs() <= tau_mm
            })
            .count();
        let recovered = now as f64 - (self.ss.len() - missed) as f64;
        self.recovered = if missed > 0 {
            recovered / missed as f64
        } else {
            0.0
        };
        self.peak_mm = peak;
        if peak >= 0.5 * tau_mm && self.recovered >= MIN_RECOVERED {
            self.coeffs = c;
            self.active = true;
        }
    }

    /// The fit's sample: points within `max_mm` of the plane, every k-th so that at most
    /// [`BEND_SAMPLE`] remain.
    fn sample(
        &mut self,
        n: usize,
        width: u32,
        distance: &impl Fn(usize) -> f32,
        pixel: &impl Fn(usize) -> u32,
    ) {
        self.su.clear();
        self.sv.clear();
        self.ss.clear();
        let near = (0..n).filter(|&i| distance(i).abs() <= self.max_mm).count();
        let step = near.div_ceil(BEND_SAMPLE).max(1);
        let mut seen = 0usize;
        for i in 0..n {
            let s = distance(i);
            if s.abs() > self.max_mm {
                continue;
            }
            seen += 1;
            if seen % step != 0 {
                continue;
            }
            let p = pixel(i);
            self.su
                .push(((p % width) as f32 - self.half.0) / self.half.0);
            self.sv
                .push(((p / width) as f32 - self.half.1) / self.half.1);
            self.ss.push(s);
        }
    }

    fn q(&self, c: &[f64; 6], a: f32, b: f32) -> f64 {
        let t = terms(f64::from(a), f64::from(b));
        (0..6).map(|k| c[k] * t[k]).sum()
    }

    /// Weighted least squares of the sample's distances on q's terms.
    fn weighted_fit(&self) -> Option<[f64; 6]> {
        let mut m = [[0.0; 6]; 6];
        let mut r = [0.0; 6];
        for i in 0..self.ss.len() {
            let w = self.weight[i];
            if w == 0.0 {
                continue;
            }
            let t = terms(f64::from(self.su[i]), f64::from(self.sv[i]));
            for a in 0..6 {
                r[a] += w * t[a] * f64::from(self.ss[i]);
                for b in a..6 {
                    m[a][b] += w * t[a] * t[b];
                }
            }
        }
        for a in 0..6 {
            for b in 0..a {
                m[a][b] = m[b][a];
            }
        }
        solve6(m, r)
    }

    /// Tukey's biweights of the residuals from `c`, the scale 1.4826 × their median absolute
    /// value (at least 0.5 mm).
    fn reweight(&mut self, c: &[f64; 6]) {
        self.residual.clear();
        for i in 0..self.ss.len() {
            let e = f64::from(self.ss[i]) - self.q(c, self.su[i], self.sv[i]);
            self.residual.push(e.abs());
        }
        let mut sorted = std::mem::take(&mut self.residual);
        let mid = sorted.len() / 2;
        let med = *sorted.select_nth_unstable_by(mid, f64::total_cmp).1;
        let scale = TUKEY_C * (1.4826 * med).max(0.5);
        for i in 0..self.ss.len() {
            let e = f64::from(self.ss[i]) - self.q(c, self.su[i], self.sv[i]);
            let u = e / scale;
            self.weight[i] = if u.abs() < 1.0 {
                (1.0 - u * u).powi(2)
            } else {
                0.0
            };
        }
        self.residual = sorted;
    }

    /// The bend at pixel `p` of the fitted frame (`width` px wide), mm, clamped to
    /// ±`max_bend_mm`; 0 when not applied.
    #[inline]
    pub fn bend_mm(&self, p: u32, width: u32) -> f32 {
        if !self.active {
            return 0.0;
        }
        let a = ((p % width) as f32 - self.half.0) / self.half.0;
        let b = ((p / width) as f32 - self.half.1) / self.half.1;
        (self.q(&self.coeffs, a, b) as f32).clamp(-self.max_mm, self.max_mm)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// A 160 × 120 frame of plane distances: `bend(û, v̂)` mm plus uniform noise of ±`noise` mm,
    /// with `boxes` (pixel rectangles) standing 40 mm high on the table.
    fn frame(
        bend: impl Fn(f64, f64) -> f64,
        noise: f64,
        boxes: &[[u32; 4]],
    ) -> (Vec<f32>, Vec<u32>) {
        let (w, h) = (160u32, 120u32);
        let mut rng = Rng::new(5);
        let mut s = Vec::new();
        let mut px = Vec::new();
        for v in 0..h {
            for u in 0..w {
                let (a, b) = ((u as f64 - 80.0) / 80.0, (v as f64 - 60.0) / 60.0);
                let on_box = boxes
                    .iter()
                    .any(|r| (r[0]..r[2]).contains(&u) && (r[1]..r[3]).contains(&v));
                let height = if on_box { 40.0 } else { 0.0 };
                s.push((bend(a, b) + height + noise * (2.0 * rng.unit_f64() - 1.0)) as f32);
                px.push(v * w + u);
            }
        }
        (s, px)
    }

    fn fitted(s: &[f32], px: &[u32], max_bend_mm: f64) -> SupportSurface {
        let mut surf = SupportSurface::default();
        surf.fit(s.len(), (160, 120), |i| s[i], |i| px[i], max_bend_mm, 10.0);
        surf
    }

    #[test]
    fn a_bent_table_is_flattened_with_objects_on_it() {
        // 14 mm of bowl at the image corners (the ClearGrasp D435 frames' size at ~0.8 m).
        let bend = |a: f64, b: f64| 9.0 * a * a + 5.0 * b * b - 3.0 * a * b;
        let (s, px) = frame(bend, 2.0, &[[20, 30, 50, 70], [100, 60, 140, 110]]);
        let surf = fitted(&s, &px, 25.0);
        assert!(surf.is_active(), "{:?}", surf.last_fit());
        for (u, v) in [(0u32, 0u32), (159, 119), (80, 60), (40, 100)] {
            let p = v * 160 + u;
            let (a, b) = ((u as f64 - 80.0) / 80.0, (v as f64 - 60.0) / 60.0);
            let got = f64::from(surf.bend_mm(p, 160));
            assert!(
                (got - bend(a, b)).abs() < 1.5,
                "({u}, {v}): {got} vs {}",
                bend(a, b)
            );
        }
        // The boxes stay 40 mm above the support.
        let p = 50 * 160 + 35;
        assert!((f64::from(s[p as usize] - surf.bend_mm(p, 160)) - 40.0).abs() < 3.0);
    }

    #[test]
    fn a_flat_table_keeps_its_plane() {
        // Noise and objects, no bend: nothing to take out.
        let (s, px) = frame(|_, _| 0.0, 3.0, &[[20, 30, 50, 70], [100, 60, 140, 110]]);
        let surf = fitted(&s, &px, 25.0);
        assert!(!surf.is_active(), "{:?}", surf.last_fit());
        assert_eq!(surf.bend_mm(0, 160), 0.0);
        // A bend below half the band (5 mm) is not applied either.
        let (s, px) = frame(|a, _| 3.0 * a * a, 1.0, &[]);
        assert!(!fitted(&s, &px, 25.0).is_active());
    }

    #[test]
    fn a_book_on_the_table_is_not_taken_into_the_surface() {
        // A flat table with 1 mm of noise and a 20 mm step over a fifth of the image (a book,
        // not the sensor): the first fit is on the plane band, which the book is outside, so
        // the rounds never reach it. (Started from every point within `max_bend_mm`, the fit
        // bends 21 mm to take the book in.)
        let (s, px) = frame(|_, _| 0.0, 1.0, &[]);
        let mut s = s;
        for (i, p) in px.iter().enumerate() {
            if p % 160 < 32 {
                s[i] += 20.0;
            }
        }
        let surf = fitted(&s, &px, 25.0);
        assert!(!surf.is_active(), "{:?}", surf.last_fit());
    }

    #[test]
    fn off_is_the_plane() {
        let (s, px) = frame(|a, b| 9.0 * a * a + 5.0 * b * b, 1.0, &[]);
        assert!(fitted(&s, &px, 25.0).is_active());
        let surf = fitted(&s, &px, 0.0);
        assert!(!surf.is_active());
        assert_eq!(surf.coefficients(), [0.0; 6]);
    }

    #[test]
    fn the_bend_is_clamped_to_its_limit() {
        let (s, px) = frame(|a, b| 20.0 * a * a + 20.0 * b * b, 1.0, &[]);
        let surf = fitted(&s, &px, 25.0);
        assert!(surf.is_active());
        // Beyond the image the quadratic grows: the clamp holds it.
        let far = 119 * 160 + 159;
        assert!(surf.bend_mm(far, 160).abs() <= 25.0);
    }

    #[test]
    fn solve6_solves_and_refuses_a_singular_system() {
        let mut m = [[0.0; 6]; 6];
        for i in 0..6 {
            m[i][i] = 2.0 + i as f64;
            m[i][(i + 1) % 6] = 1.0;
        }
        let x = [1.0, -2.0, 0.5, 3.0, 0.0, -1.0];
        let mut r = [0.0; 6];
        for i in 0..6 {
            r[i] = (0..6).map(|j| m[i][j] * x[j]).sum();
        }
        let got = solve6(m, r).unwrap();
        for i in 0..6 {
            assert!((got[i] - x[i]).abs() < 1e-9);
        }
        m[5] = m[4];
        assert!(solve6(m, r).is_none());
    }
}
