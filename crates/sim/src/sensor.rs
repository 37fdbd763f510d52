//! A RealSense D415-like depth sensor model applied to an ideal render.
//!
//! Sources and parameters (all overridable in [`SensorModel`]):
//! - **Depth noise.** Intel's D400 depth RMS error model (Grunnet-Jepsen et al., *Tuning depth
//!   cameras for best performance*, Intel white paper, 2019): RMS = z² · subpixel / (f · B), with
//!   f the focal length in pixels of the stream, B the stereo baseline and `subpixel` the RMS
//!   disparity error in pixels (0.08 typical for a well-textured scene with the projector on).
//!   The noise is added in the disparity domain, d' = f·B/z + subpixel·N(0, 1), z' = f·B/d', which
//!   gives that σ_z to first order and the real sensor's slight far-side skew.
//! - **Baseline.** D415: 55 mm (Intel D400 series datasheet).
//! - **Range.** Minimum 0.2 m (the paper's lower threshold; the datasheet's min-Z at full
//!   resolution is about 0.16 m at 640×480 … 0.45 m at 1280×720), maximum 10 m (the paper's upper
//!   threshold). Outside: no depth (0).
//! - **Quantisation.** 1 mm (the default depth unit, `depth_scale` 0.001).
//! - **Occlusion shadows.** The depth image is registered to the left imager and the right imager
//!   sits B to its right, so background just left of a foreground edge is not seen by the right
//!   imager and has no depth: the invalid band of width f·B·(1/z_fg − 1/z_bg) px of real D400
//!   images. Computed exactly per row from the disparities.
//! - **Dropouts.** i.i.d. missing pixels with probability `dropout_probability`; pixels next to a
//!   depth discontinuity fail stereo matching with `edge_dropout_probability`; surfaces seen at
//!   grazing incidence (|cos| below `min_cos_incidence`) return nothing.
//! - **Flying pixels** (optional): at depth discontinuities a pixel takes a depth between the
//!   two sides with probability `flying_pixel_probability`.
//!
//! - **D435** ([`SensorModel::d435`], `sim scenes --sensor d435`): baseline 50 mm, stereo
//!   imagers of 58° vertical FOV (the depth noise follows their focal length), depth aligned to
//!   the 42.5° colour stream ([`d435_intrinsics`]: fx ≈ 925 px at 1280×720, 617 at 640×480, as
//!   the ClearGrasp D435 and UOIS frames). Two spatially correlated errors the D435 shows on a
//!   table at 0.5–1 m, both growing with z² like the disparity noise: a **bend** of the whole
//!   image (random quadratic terms û², ûv̂, v̂² over the normalised image coordinates, the
//!   largest coefficient 20–100 % of `bend_mm_at_1m` at 1 m) and a **ripple** (a sum of
//!   `RIPPLE_WAVES` plane waves of random direction, phase and wavelength in
//!   `ripple_period_px`, RMS `ripple_mm_at_1m` at 1 m). Their sizes are what the four ClearGrasp
//!   D435 frames show (`fixtures/cleargrasp_real_d435`): a quadratic fitted to the table's
//!   distances from its plane has quadratic terms of at most 3–15 mm at 0.7–0.9 m (5–23 mm
//!   scaled to 1 m), and what is left has a MAD of 2–4 mm at 0.9–1.2 m, of which the white
//!   disparity noise explains about 2.4 mm.
//!
//! Not modelled: the projector pattern, material-dependent failures (shiny cans, dark fabric),
//! IR saturation, post-processing filters.

use exograsp_core::rng::Rng;
use exograsp_core::{DepthImage, Intrinsics};
use serde::Serialize;

use crate::error::{invalid, SimError};
use crate::render::IdealFrame;
use crate::scene::LABEL_NONE;

/// D415 stereo baseline, mm (Intel D400 series datasheet).
pub const D415_BASELINE_MM: f64 = 55.0;
/// Typical RMS subpixel disparity error of the D400 series, px (Intel tuning white paper).
pub const D415_SUBPIXEL_PX: f64 = 0.08;
/// D415 depth vertical field of view, degrees (datasheet: 40° ± 1° for every aspect ratio;
/// horizontal 65° at 16:9, about 50° at 4:3).
pub const D415_VFOV_DEG: f64 = 40.0;

/// D435 stereo baseline, mm (Intel D400 series datasheet).
pub const D435_BASELINE_MM: f64 = 50.0;
/// D435 stereo imagers' vertical field of view, degrees (datasheet: 87° × 58°).
pub const D435_STEREO_VFOV_DEG: f64 = 58.0;
/// D435 colour stream's vertical field of view, degrees (datasheet: 69° × 42°; 42.5° gives the
/// fx = 921–925 px of real 1280×720 aligned frames).
pub const D435_COLOUR_VFOV_DEG: f64 = 42.5;
/// Plane waves of the ripple field.
pub const RIPPLE_WAVES: usize = 6;

/// Intrinsics of a camera with square pixels, the principal point at the centre and vertical
/// FOV `vfov_deg`, focal length rounded to 1e-4 px (so that it survives a JSON round trip).
fn centred_intrinsics(width: u32, height: u32, vfov_deg: f64) -> Result<Intrinsics, SimError> {
    if !(16..=4096).contains(&width) || !(16..=4096).contains(&height) {
        return Err(invalid(
            "width/height",
            "16..4096 px each",
            format!("{width}x{height}"),
        ));
    }
    let f = ((f64::from(height) / 2.0) / (vfov_deg.to_radians() / 2.0).tan() * 1e4).round() / 1e4;
    Ok(Intrinsics {
        width,
        height,
        fx: f,
        fy: f,
        cx: (f64::from(width) - 1.0) / 2.0,
        cy: (f64::from(height) - 1.0) / 2.0,
    })
}

/// Intrinsics of a D435 depth stream aligned to its colour stream (what `rs2::align` and most
/// recordings give) at `width` × `height`: vertical FOV [`D435_COLOUR_VFOV_DEG`], fx ≈ 925.0 px
/// at 1280×720.
pub fn d435_intrinsics(width: u32, height: u32) -> Result<Intrinsics, SimError> {
    centred_intrinsics(width, height, D435_COLOUR_VFOV_DEG)
}

/// Intrinsics of a D415-like depth stream at `width` × `height`: square pixels, principal point
/// at the centre, vertical FOV [`D415_VFOV_DEG`]. At 640×480 fx = fy = 659.3946 px (HFOV 51.8°),
/// at 1280×720 ≈ 989.0 px (HFOV 65.8°), matching the datasheet's 65° × 40° at 16:9.
pub fn d415_intrinsics(width: u32, height: u32) -> Result<Intrinsics, SimError> {
    centred_intrinsics(width, height, D415_VFOV_DEG)
}

/// Parameters of the sensor model (see the module documentation for sources).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SensorModel {
    /// Stereo baseline B, mm. Default 55.
    pub baseline_mm: f64,
    /// RMS disparity error, px (0 = no depth noise). Default 0.08.
    pub subpixel_px: f64,
    /// Nearest depth returned, m. Default 0.2.
    pub min_range_m: f64,
    /// Farthest depth returned, m. Default 10.
    pub max_range_m: f64,
    /// Depth unit, m (quantisation step). Default 0.001.
    pub depth_unit_m: f64,
    /// Compute occlusion shadows (invalid bands left of foreground edges). Default on.
    pub occlusion_shadows: bool,
    /// Probability that any pixel has no depth. Default 0.005.
    pub dropout_probability: f64,
    /// Probability that a pixel beside a depth discontinuity has no depth. Default 0.3.
    pub edge_dropout_probability: f64,
    /// A depth step larger than this between 4-neighbours is a discontinuity, mm. Default 20.
    pub edge_step_mm: f64,
    /// Surfaces seen with |cos incidence| below this return nothing. Default 0.1 (≈ 84°).
    pub min_cos_incidence: f64,
    /// Probability that a discontinuity pixel becomes a flying pixel. Default 0 (off).
    pub flying_pixel_probability: f64,
    /// Vertical FOV of the stereo imagers, degrees, when they differ from the output stream
    /// (depth aligned to colour): the disparity noise and the occlusion shadows use their focal
    /// length at the output's height. `None` (D415): the output's own fx.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stereo_vfov_deg: Option<f64>,
    /// Largest quadratic coefficient of the bend at 1 m, mm (× (z / 1 m)²; 0 = none; D435 25).
    #[serde(skip_serializing_if = "is_zero")]
    pub bend_mm_at_1m: f64,
    /// RMS of the ripple at 1 m, mm (× (z / 1 m)²; 0 = none; D435 2.5).
    #[serde(skip_serializing_if = "is_zero")]
    pub ripple_mm_at_1m: f64,
    /// Wavelengths of the ripple's waves, px at 640 px of image width (scaled with the width),
    /// drawn uniformly. D435 40–160.
    #[serde(skip_serializing_if = "is_zero_range")]
    pub ripple_period_px: [f64; 2],
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

fn is_zero_range(v: &[f64; 2]) -> bool {
    *v == [0.0, 0.0]
}

impl Default for SensorModel {
    fn default() -> Self {
        Self::d415()
    }
}

impl SensorModel {
    /// The D415 model with the default parameters.
    pub fn d415() -> Self {
        Self {
            baseline_mm: D415_BASELINE_MM,
            subpixel_px: D415_SUBPIXEL_PX,
            min_range_m: 0.2,
            max_range_m: 10.0,
            depth_unit_m: 0.001,
            occlusion_shadows: true,
            dropout_probability: 0.005,
            edge_dropout_probability: 0.3,
            edge_step_mm: 20.0,
            min_cos_incidence: 0.1,
            flying_pixel_probability: 0.0,
            stereo_vfov_deg: None,
            bend_mm_at_1m: 0.0,
            ripple_mm_at_1m: 0.0,
            ripple_period_px: [0.0, 0.0],
        }
    }

    /// The D435 model (module documentation): the D415's dropouts and shadows, a 50 mm baseline,
    /// 58° stereo imagers, the bend and the ripple. Use with [`d435_intrinsics`].
    pub fn d435() -> Self {
        Self {
            baseline_mm: D435_BASELINE_MM,
            stereo_vfov_deg: Some(D435_STEREO_VFOV_DEG),
            bend_mm_at_1m: 25.0,
            ripple_mm_at_1m: 2.5,
            ripple_period_px: [40.0, 160.0],
            ..Self::d415()
        }
    }

    /// Range limits and quantisation only: no noise, dropouts, shadows or flying pixels.
    pub fn ideal() -> Self {
        Self {
            subpixel_px: 0.0,
            occlusion_shadows: false,
            dropout_probability: 0.0,
            edge_dropout_probability: 0.0,
            min_cos_incidence: 0.0,
            flying_pixel_probability: 0.0,
            ..Self::d415()
        }
    }

    /// Focal length of the stereo imagers at an output `height`, px: the output's own when
    /// `stereo_vfov_deg` is `None` (`fx` of [`d415_intrinsics`]).
    pub fn stereo_focal_px(&self, height: u32) -> f64 {
        let vfov = self.stereo_vfov_deg.unwrap_or(D415_VFOV_DEG);
        (f64::from(height) / 2.0) / (vfov.to_radians() / 2.0).tan()
    }

    /// The model's depth RMS error at depth `z_m` for focal length `f_px`, mm:
    /// σ_z = z² · subpixel / (f · B) (Intel's D400 RMS error formula).
    pub fn depth_rms_mm(&self, z_m: f64, f_px: f64) -> f64 {
        let z_mm = z_m * 1000.0;
        z_mm * z_mm * self.subpixel_px / (f_px * self.baseline_mm)
    }

    /// Checks every field.
    pub fn validate(&self) -> Result<(), SimError> {
        let p = |name: &'static str, v: f64| {
            if (0.0..=1.0).contains(&v) {
                Ok(())
            } else {
                Err(invalid(name, "a probability in 0..1", v))
            }
        };
        if !(self.baseline_mm.is_finite() && self.baseline_mm > 0.0) {
            return Err(invalid("baseline_mm", "a value > 0 mm", self.baseline_mm));
        }
        if !(self.subpixel_px.is_finite() && (0.0..=5.0).contains(&self.subpixel_px)) {
            return Err(invalid("subpixel_px", "0..5 px", self.subpixel_px));
        }
        if !(self.min_range_m >= 0.0
            && self.min_range_m < self.max_range_m
            && self.max_range_m.is_finite())
        {
            return Err(invalid(
                "min_range_m/max_range_m",
                "0 <= min < max, finite",
                format!("{}/{}", self.min_range_m, self.max_range_m),
            ));
        }
        if !(self.depth_unit_m.is_finite() && self.depth_unit_m > 0.0)
            || self.max_range_m / self.depth_unit_m > f64::from(u16::MAX)
        {
            return Err(invalid(
                "depth_unit_m",
                "a value > 0 with max_range_m / depth_unit_m <= 65535",
                self.depth_unit_m,
            ));
        }
        p("dropout_probability", self.dropout_probability)?;
        p("edge_dropout_probability", self.edge_dropout_probability)?;
        p("flying_pixel_probability", self.flying_pixel_probability)?;
        p("min_cos_incidence", self.min_cos_incidence)?;
        if !(self.edge_step_mm.is_finite() && self.edge_step_mm > 0.0) {
            return Err(invalid("edge_step_mm", "a value > 0 mm", self.edge_step_mm));
        }
        if let Some(v) = self.stereo_vfov_deg {
            if !(v.is_finite() && v > 1.0 && v < 170.0) {
                return Err(invalid(
                    "stereo_vfov_deg",
                    "an angle in (1, 170) degrees",
                    v,
                ));
            }
        }
        for (name, v) in [
            ("bend_mm_at_1m", self.bend_mm_at_1m),
            ("ripple_mm_at_1m", self.ripple_mm_at_1m),
        ] {
            if !(v.is_finite() && (0.0..=200.0).contains(&v)) {
                return Err(invalid(name, "0..200 mm", v));
            }
        }
        let [lo, hi] = self.ripple_period_px;
        if self.ripple_mm_at_1m > 0.0
            && !(lo.is_finite() && hi.is_finite() && 2.0 <= lo && lo <= hi)
        {
            return Err(invalid(
                "ripple_period_px",
                "MIN..MAX with 2 <= MIN <= MAX px",
                format!("{lo}..{hi}"),
            ));
        }
        Ok(())
    }

    /// Turns an ideal render into a sensor frame: the depth image and the label of the surface
    /// each valid depth pixel measured ([`LABEL_NONE`] wherever depth is 0, so label and depth
    /// agree pixel for pixel).
    pub fn apply(
        &self,
        ideal: &IdealFrame,
        intr: &Intrinsics,
        rng: &mut Rng,
    ) -> Result<(DepthImage, Vec<u16>), SimError> {
        self.validate()?;
        let w = ideal.width as usize;
        let h = ideal.height as usize;
        let f = intr.fx;
        let fb_m = f * self.baseline_mm / 1000.0; // disparity d = f·B/z, px
                                                  // The stereo imagers' f·B, for the disparity noise (the output's unless they differ).
        let fbs_m = match self.stereo_vfov_deg {
            Some(_) => self.stereo_focal_px(ideal.height) * self.baseline_mm / 1000.0,
            None => fb_m,
        };
        let field = (self.bend_mm_at_1m > 0.0 || self.ripple_mm_at_1m > 0.0)
            .then(|| ErrorField::draw(self, ideal.width, ideal.height, rng));
        let z = &ideal.depth_m;
        let mut data = vec![0u16; w * h];
        let mut out_label = vec![LABEL_NONE; w * h];
        let step_m = self.edge_step_mm / 1000.0;
        let edges = self.edge_dropout_probability > 0.0 || self.flying_pixel_probability > 0.0;

        // Per row: the occlusion shadow (computed from the right) and each pixel's disparity
        // f·B/z, which the noise below reuses.
        let mut shadow = vec![false; w];
        let mut disparity = vec![0.0f64; w];
        // Discontinuity flags of the 4-neighbour pairs (both depths valid, step above
        // edge_step_mm): `h_step[u]` between u − 1 and u of this row, `up`/`down` between this
        // row and the previous/next one. Branch-free passes the compiler vectorises; the
        // per-pixel search for the far neighbour below runs only where a flag is set.
        let is_step = |a: f64, b: f64| u8::from((a > 0.0) & (b > 0.0) & ((a - b).abs() > step_m));
        let mut h_step = vec![0u8; w + 1];
        let mut up = vec![0u8; w];
        let mut down = vec![0u8; w];
        let mut normals = NormalPairs::default();
        for v in 0..h {
            let row = v * w;
            let z_row = &z[row..row + w];
            if edges {
                std::mem::swap(&mut up, &mut down);
                if v == 0 {
                    up.fill(0);
                }
                if v + 1 < h {
                    let z_next = &z[row + w..row + 2 * w];
                    for ((s, &a), &b) in down.iter_mut().zip(z_row).zip(z_next) {
                        *s = is_step(a, b);
                    }
                } else {
                    down.fill(0);
                }
                for ((s, &a), &b) in h_step[1..w].iter_mut().zip(&z_row[1..]).zip(z_row) {
                    *s = is_step(a, b);
                }
            }
            if self.occlusion_shadows {
                // Occlusion shadows from the right imager: background whose ray to the right
                // imager passes behind a nearer surface to its right.
                let mut min_proj = f64::INFINITY; // min over u' > u of u' − d(u')
                for u in (0..w).rev() {
                    let zi = z_row[u];
                    shadow[u] = false;
                    if zi > 0.0 {
                        let d = fb_m / zi;
                        disparity[u] = d;
                        let proj = u as f64 - d;
                        if min_proj < proj - 1e-9 {
                            shadow[u] = true;
                        }
                        min_proj = min_proj.min(proj);
                    }
                }
            }
            for u in 0..w {
                let i = row + u;
                let zi = z_row[u];
                if zi <= 0.0 || shadow[u] {
                    continue;
                }
                if f64::from(ideal.cos_incidence[i]) < self.min_cos_incidence {
                    continue;
                }
                if self.dropout_probability > 0.0 && rng.unit_f64() < self.dropout_probability {
                    continue;
                }
                let mut z_out = zi;
                let mut label = ideal.label[i];
                let mut flying = false;
                if edges && (h_step[u] | h_step[u + 1] | up[u] | down[u]) != 0 {
                    // Discontinuity: the 4-neighbour with the largest step above edge_step_mm
                    // (the first of left, right, up, down on ties).
                    let mut best = 0.0;
                    let mut far_j = usize::MAX;
                    let mut check = |j: usize| {
                        let zj = z[j];
                        let step = (zi - zj).abs();
                        if zj > 0.0 && step > step_m && step > best {
                            best = step;
                            far_j = j;
                        }
                    };
                    if u > 0 {
                        check(i - 1);
                    }
                    if u + 1 < w {
                        check(i + 1);
                    }
                    if v > 0 {
                        check(i - w);
                    }
                    if v + 1 < h {
                        check(i + w);
                    }
                    if far_j != usize::MAX {
                        let j = far_j;
                        if self.edge_dropout_probability > 0.0
                            && rng.unit_f64() < self.edge_dropout_probability
                        {
                            continue;
                        }
                        if self.flying_pixel_probability > 0.0
                            && rng.unit_f64() < self.flying_pixel_probability
                        {
                            let a = rng.unit_f64();
                            z_out = zi + a * (z[j] - zi);
                            flying = true;
                            // The flying pixel is labelled with the side it is nearer to.
                            if a > 0.5 {
                                label = ideal.label[j];
                            }
                        }
                    }
                }
                let mut biased = false;
                if let Some(field) = &field {
                    z_out += field.error_m(u, v, z_out);
                    biased = true;
                }
                if self.subpixel_px > 0.0 {
                    let d0 = if self.occlusion_shadows && !flying && !biased && fbs_m == fb_m {
                        disparity[u]
                    } else {
                        fbs_m / z_out
                    };
                    let d = d0 + self.subpixel_px * normals.next(rng);
                    z_out = if d > 0.0 { fbs_m / d } else { 0.0 };
                }
                if z_out >= self.min_range_m && z_out <= self.max_range_m {
                    let q = round_nonnegative(z_out / self.depth_unit_m);
                    if q >= 1.0 && q <= f64::from(u16::MAX) {
                        // In range: the plain conversion, without `as u16`'s saturation.
                        data[i] = q as i32 as u16;
                        out_label[i] = label;
                    }
                }
            }
        }
        let depth = DepthImage::new(ideal.width, ideal.height, self.depth_unit_m, data)?;
        Ok((depth, out_label))
    }
}

/// One frame's spatially correlated depth error (the D435's bend and ripple), mm at 1 m.
struct ErrorField {
    /// Bend: the coefficients (mm at 1 m) of û, v̂, û², ûv̂, v̂² over the normalised image
    /// coordinates (û, v̂ ∈ [−1, 1]); the linear ones are 0.
    bend: [f64; 5],
    /// Ripple waves: (2π cos θ / λ, 2π sin θ / λ, phase), amplitude `ripple` each.
    waves: [(f64, f64, f64); RIPPLE_WAVES],
    ripple: f64,
    half: (f64, f64),
}

impl ErrorField {
    fn draw(model: &SensorModel, width: u32, height: u32, rng: &mut Rng) -> Self {
        let half = (f64::from(width) / 2.0, f64::from(height) / 2.0);
        // The quadratic terms û², ûv̂, v̂² (a constant or a tilt is a plane: any plane fit takes
        // it in), the largest coefficient `bend_mm_at_1m` × 20–100 %.
        let mut c = [0.0; 3];
        for ci in &mut c {
            *ci = 2.0 * rng.unit_f64() - 1.0;
        }
        let largest = c.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-9);
        let amp = model.bend_mm_at_1m * (0.2 + 0.8 * rng.unit_f64()) / largest;
        let bend = [0.0, 0.0, c[0] * amp, c[1] * amp, c[2] * amp];
        let scale = f64::from(width) / 640.0;
        let [lo, hi] = model.ripple_period_px;
        let mut waves = [(0.0, 0.0, 0.0); RIPPLE_WAVES];
        for wv in &mut waves {
            let theta = std::f64::consts::PI * rng.unit_f64();
            let lambda = scale * (lo + (hi - lo) * rng.unit_f64());
            let k = std::f64::consts::TAU / lambda.max(1.0);
            *wv = (
                k * theta.cos(),
                k * theta.sin(),
                std::f64::consts::TAU * rng.unit_f64(),
            );
        }
        Self {
            bend,
            waves,
            ripple: model.ripple_mm_at_1m * (2.0 / RIPPLE_WAVES as f64).sqrt(),
            half,
        }
    }

    /// The error at pixel (u, v) of a surface at `z_m`, m: (z / 1 m)² × (bend + ripple) mm.
    fn error_m(&self, u: usize, v: usize, z_m: f64) -> f64 {
        let (uf, vf) = (u as f64, v as f64);
        let (a, b) = (
            (uf - self.half.0) / self.half.0,
            (vf - self.half.1) / self.half.1,
        );
        let c = &self.bend;
        let mut e = c[0] * a + c[1] * b + c[2] * a * a + c[3] * a * b + c[4] * b * b;
        for &(ku, kv, phase) in &self.waves {
            e += self.ripple * (ku * uf + kv * vf + phase).cos();
        }
        z_m * z_m * e / 1000.0
    }
}

/// `x.round()` (half away from zero) for x ≥ 0, without the libm call `f64::round` compiles to
/// on baseline x86-64: the integer part by truncation, plus one if the (exactly computed)
/// fraction is at least ½. Values from 2⁵² on are integers already and, like NaN, go to
/// `f64::round`.
#[inline]
fn round_nonnegative(x: f64) -> f64 {
    if (0.0..4_503_599_627_370_496.0).contains(&x) {
        let t = x as i64 as f64;
        if x - t >= 0.5 {
            t + 1.0
        } else {
            t
        }
    } else {
        x.round()
    }
}

/// Standard normal samples by the Box–Muller transform, using both of each pair (the core's
/// `Rng::normal` discards the second; this halves the cost of the per-pixel noise).
#[derive(Default)]
struct NormalPairs {
    spare: Option<f64>,
}

impl NormalPairs {
    fn next(&mut self, rng: &mut Rng) -> f64 {
        if let Some(s) = self.spare.take() {
            return s;
        }
        let u1 = 1.0 - rng.unit_f64();
        let u2 = rng.unit_f64();
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
        self.spare = Some(r * s);
        r * c
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{InfinitePlane, Pose, Rot3, Shape, Solid};
    use crate::render::render;

    /// A wall facing the camera at depth `z_m`, camera looking along world +x.
    fn wall_frame(z_m: f64, intr: &Intrinsics) -> IdealFrame {
        let pose = Pose::look_at([0.0, 0.0, 1.0], [1.0, 0.0, 1.0], 0.0).unwrap();
        let wall = InfinitePlane {
            normal: [-1.0, 0.0, 0.0],
            offset_m: -z_m,
            label: 2,
        };
        render(&[], &[wall], &pose, intr)
    }

    fn std_mm(depth: &DepthImage, z_m: f64, half: usize) -> f64 {
        // Central window (where z ≈ constant for a fronto-parallel wall).
        let w = depth.width as usize;
        let (cu, cv) = (w / 2, depth.height as usize / 2);
        let mut xs = Vec::new();
        for v in cv - half..cv + half {
            for u in cu - half..cu + half {
                let d = depth.data[v * w + u];
                if d != 0 {
                    xs.push(f64::from(d) - z_m * 1000.0);
                }
            }
        }
        let n = xs.len() as f64;
        let mean = xs.iter().sum::<f64>() / n;
        (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
    }

    #[test]
    fn noise_sigma_matches_the_model_at_half_and_one_metre() {
        let intr = d415_intrinsics(640, 480).unwrap();
        let model = SensorModel::d415();
        for z in [0.5, 1.0] {
            let ideal = wall_frame(z, &intr);
            let (depth, _) = model.apply(&ideal, &intr, &mut Rng::new(42)).unwrap();
            let measured = std_mm(&depth, z, 100);
            let expected = model.depth_rms_mm(z, intr.fx);
            let rel = (measured - expected).abs() / expected;
            eprintln!(
                "z = {z} m: measured sigma {measured:.3} mm, model {expected:.3} mm ({:+.1} %)",
                100.0 * (measured / expected - 1.0)
            );
            assert!(
                rel < 0.2,
                "z={z}: measured {measured:.3} mm, model {expected:.3} mm"
            );
        }
    }

    #[test]
    fn round_nonnegative_is_f64_round() {
        let mut xs = vec![
            0.0,
            0.5,
            1.5,
            2.5,
            0.49999999999999994,
            1.4999999999999998,
            4503599627370495.5,
            4503599627370496.0,
            9007199254740993.0,
            65535.49999999999,
            65535.5,
            f64::INFINITY,
        ];
        let mut rng = Rng::new(17);
        for _ in 0..100_000 {
            let x = rng.unit_f64() * 70_000.0;
            xs.push(x);
            xs.push(x.floor() + 0.5);
            xs.push(f64::from_bits((x.floor() + 0.5).to_bits() - 1));
        }
        for x in xs {
            assert_eq!(round_nonnegative(x).to_bits(), x.round().to_bits(), "{x}");
        }
        assert!(round_nonnegative(f64::NAN).is_nan());
    }

    #[test]
    fn ideal_sensor_quantises_and_limits_range() {
        let intr = d415_intrinsics(64, 48).unwrap();
        let ideal = wall_frame(0.6004, &intr);
        let (d, l) = SensorModel::ideal()
            .apply(&ideal, &intr, &mut Rng::new(1))
            .unwrap();
        assert_eq!(d.at(32, 24), 600);
        assert_eq!(l[24 * 64 + 32], 2);
        for z in [0.15, 10.5] {
            let ideal = wall_frame(z, &intr);
            let (d, l) = SensorModel::ideal()
                .apply(&ideal, &intr, &mut Rng::new(1))
                .unwrap();
            assert_eq!(d.valid_pixels(), 0, "z={z}");
            assert!(l.iter().all(|&x| x == LABEL_NONE));
        }
    }

    #[test]
    fn occlusion_shadow_left_of_a_foreground_box_has_the_stereo_width() {
        // A box at 0.5 m in front of a wall at 1.0 m: band of f·B·(1/0.5 − 1/1.0) px on its left.
        let intr = d415_intrinsics(640, 480).unwrap();
        let pose = Pose::look_at([0.0, 0.0, 1.0], [1.0, 0.0, 1.0], 0.0).unwrap();
        let wall = InfinitePlane {
            normal: [-1.0, 0.0, 0.0],
            offset_m: -1.0,
            label: 2,
        };
        let b = Solid {
            shape: Shape::Cuboid {
                half_extents_m: [0.01, 0.05, 0.05],
            },
            pose: Pose {
                rotation: Rot3::IDENTITY,
                translation_m: [0.51, 0.0, 1.0],
            },
            label: 10,
        };
        let ideal = render(&[b], &[wall], &pose, &intr);
        let model = SensorModel {
            occlusion_shadows: true,
            ..SensorModel::ideal()
        };
        let (d, _) = model.apply(&ideal, &intr, &mut Rng::new(3)).unwrap();
        let row = 240usize;
        let first_box = (0..640)
            .find(|&u| ideal.label[row * 640 + u] == 10)
            .unwrap();
        let band = (0..first_box)
            .rev()
            .take_while(|&u| d.at(u as u32, row as u32) == 0)
            .count();
        let expected = intr.fx * 0.055 * (1.0 / 0.5 - 1.0 / 1.0);
        assert!(
            (band as f64 - expected).abs() <= 1.5,
            "band {band} px, expected {expected:.1}"
        );
        // No band on the right side.
        let last_box = (0..640)
            .rev()
            .find(|&u| ideal.label[row * 640 + u] == 10)
            .unwrap();
        assert_ne!(d.at(last_box as u32 + 1, row as u32), 0);
    }

    #[test]
    fn bad_parameters_are_rejected() {
        let bad = SensorModel {
            dropout_probability: 1.5,
            ..SensorModel::d415()
        };
        assert!(bad
            .validate()
            .unwrap_err()
            .to_string()
            .contains("dropout_probability"));
        let bad = SensorModel {
            min_range_m: 2.0,
            max_range_m: 1.0,
            ..SensorModel::d415()
        };
        assert!(bad.validate().is_err());
        assert!(d415_intrinsics(0, 480).is_err());
    }
}
