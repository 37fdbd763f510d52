//! Step 3b: the support plane — the surface the objects stand on, chosen among several plane
//! hypotheses (not in the paper, which takes the single PROSAC plane of maximum support).
//!
//! The paper's π* is "the largest planar model (representing the table)". On real frames the
//! densest and the largest plane are often something else: a wall facing the camera is sampled
//! first by the confidence order (eq. 6) and wins PROSAC, or the floor around a small table holds
//! more points than the table. [`PlaneRule::Support`] therefore fits up to `plane.candidates`
//! planes in sequence (PROSAC again on the points no earlier plane explains, in the same
//! confidence order) and picks, among them:
//!
//! 1. the candidates that can be horizontal: with the up direction an IMU gives
//!    ([`crate::Detector::set_up_hint`]), normals within `plane.max_tilt_deg` of it; without one,
//!    normals whose direction in the image is within `plane.max_roll_deg` of the image's up
//!    (`plane.up`, the image top by default): a camera is held with a limited roll but any pitch,
//!    so a table seen from any pitch passes and a side wall (normal along the image's x) or a
//!    wall ahead of a camera pitched down (normal along the image's +y) does not. A plane facing
//!    the camera has no direction in the image and passes (looking straight down at a table and
//!    straight ahead at a wall cannot be told apart without gravity);
//! 2. of those with at least `plane.min_support_ratio` of the largest horizontal support, the
//!    highest (a table is above the floor: its centroid more than 3τ above the other plane) on
//!    which something stands —
//!    at least `plane.min_standing_points` points between τ and `plane.stand_height_mm` above it
//!    whose foot falls inside the plane's footprint (the region its inliers enclose, holes under
//!    the objects filled) — and which is not itself an object's face (its centroid between τ and
//!    `plane.stand_height_mm` above a larger horizontal candidate: a box top with something
//!    stacked on it);
//! 3. without such a candidate, the horizontal one of largest support; without a horizontal
//!    candidate, the first plane (the paper's π*).
//!
//! The rejected candidates that rise more than `plane.stand_height_mm` above the chosen support
//! with at least half of their inliers higher than half that height (walls, cupboard sides) are
//! background: their inliers leave the residual H_t. (A rule by the
//! candidate's extent was tried and dropped: a plane's inliers take in coplanar faces of several
//! boxes, and it removed object faces on mOSD, 0.867 → 0.800 target accuracy.)
//!
//! [`PlaneRule::Largest`] is the paper's rule: one PROSAC run, its π*.

use crate::config::{DetectConfig, PlaneRule, ProsacConfig};
use crate::prosac::Prosac;
use crate::scene::{Plane, PlaneFit};

/// Footprint grid cell edge, mm.
const FOOTPRINT_CELL_MM: f32 = 40.0;
/// Largest footprint grid side, cells (a 10 m plane at 40 mm); larger extents use coarser cells.
const FOOTPRINT_MAX_CELLS: usize = 256;

/// One plane hypothesis of the support search.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Candidate {
    /// The plane, its support over the points no earlier candidate explained.
    pub fit: PlaneFit,
    /// With an IMU: n · up, the cosine of the angle between the plane normal (towards the
    /// camera) and up; without: [`image_up_cos`], the same in the image.
    pub up_cos: f64,
    /// Points standing on it (between τ and `plane.stand_height_mm` above, foot inside the
    /// footprint).
    pub standing: usize,
    /// Largest height of its inliers above the chosen support, mm (0 for the chosen one).
    pub rise_mm: f64,
    /// Centroid of the points it explains (its inliers among the points no earlier candidate
    /// explained), mm.
    pub centroid_mm: [f64; 3],
}

/// Reusable buffers of the support-plane search.
#[derive(Debug, Default, Clone)]
pub struct SupportSearch {
    /// Which candidate (1-based) first explained each point; 0 = none.
    owner: Vec<u8>,
    sx: Vec<f32>,
    sy: Vec<f32>,
    sz: Vec<f32>,
    /// Index of each subset point in the cloud.
    sub_to_full: Vec<u32>,
    /// Subset index of each cloud point (u32::MAX = not in the subset).
    full_to_sub: Vec<u32>,
    sub_order: Vec<u32>,
    cells: Vec<bool>,
    row_span: Vec<(u16, u16)>,
    col_span: Vec<(u16, u16)>,
    /// The candidates of the last frame, in the order they were fitted.
    pub candidates: Vec<Candidate>,
    /// Index of the chosen candidate in `candidates`.
    pub chosen: usize,
    /// Per candidate: whether its inliers are background (dropped from the residual).
    background: Vec<bool>,
}

/// Unit vector of `v`, or `None` when it is (nearly) zero or not finite.
pub fn unit(v: [f64; 3]) -> Option<[f64; 3]> {
    let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    (l.is_finite() && l > 1e-9).then(|| [v[0] / l, v[1] / l, v[2] / l])
}

/// Without an IMU: the cosine of the angle, in the image, between the plane normal's image
/// component (n_x, n_y) and the image's up direction — 1 for a table or floor seen by an upright
/// camera at any pitch, about 0 for a side wall, −1 for a wall ahead of a camera pitched down.
/// A plane that faces the camera (image component below sin 20°: a table seen from straight
/// above, or a wall straight ahead) has no direction in the image and counts as 1.
pub fn image_up_cos(n: [f64; 3], image_up: [f64; 3]) -> f64 {
    let m = (n[0] * n[0] + n[1] * n[1]).sqrt();
    if m < 20f64.to_radians().sin() {
        return 1.0;
    }
    (n[0] * image_up[0] + n[1] * image_up[1]) / m
}

/// Two unit vectors spanning the plane of normal `n`.
fn in_plane_basis(n: [f64; 3]) -> ([f32; 3], [f32; 3]) {
    let a = if n[0].abs() < 0.9 {
        [1.0, 0.0, 0.0]
    } else {
        [0.0, 1.0, 0.0]
    };
    let u = unit(crate::pca::cross(n, a)).unwrap_or([1.0, 0.0, 0.0]);
    let v = crate::pca::cross(n, u);
    (u.map(|c| c as f32), v.map(|c| c as f32))
}

fn signed(p: &Plane, x: f32, y: f32, z: f32) -> f32 {
    p.normal[0] as f32 * x + p.normal[1] as f32 * y + p.normal[2] as f32 * z + p.d_mm as f32
}

/// Which candidates can be horizontal (module doc, 1): with an IMU's up, normals within
/// `plane.max_tilt_deg` of it; without, normals whose image direction is within
/// `plane.max_roll_deg` of the image's up ([`image_up_cos`]).
struct UpRule {
    imu_up: Option<[f64; 3]>,
    image_up: [f64; 3],
    cos_tilt: f64,
    cos_roll: f64,
}

impl UpRule {
    fn new(cfg: &DetectConfig, imu_up: Option<[f64; 3]>) -> Self {
        let pc = &cfg.plane;
        Self {
            imu_up,
            image_up: unit([pc.up[0], pc.up[1], 0.0]).unwrap_or([0.0, -1.0, 0.0]),
            cos_tilt: pc.max_tilt_deg.to_radians().cos(),
            cos_roll: pc.max_roll_deg.to_radians().cos(),
        }
    }

    /// The candidate's [`Candidate::up_cos`].
    fn cos(&self, p: &Plane) -> f64 {
        match self.imu_up {
            Some(g) => p.normal[0] * g[0] + p.normal[1] * g[1] + p.normal[2] * g[2],
            None => image_up_cos(p.normal, self.image_up),
        }
    }

    fn is_horizontal(&self, up_cos: f64) -> bool {
        match self.imu_up {
            Some(_) => up_cos >= self.cos_tilt,
            None => up_cos >= self.cos_roll,
        }
    }
}

impl SupportSearch {
    /// Finds the support plane of the cloud (x, y, z) in confidence order `order`, `first` being
    /// PROSAC's π* on the whole cloud. `up` is the unit up direction in the camera frame.
    /// Returns the chosen plane with its support over the whole cloud.
    #[allow(clippy::too_many_arguments)]
    pub fn choose(
        &mut self,
        x: &[f32],
        y: &[f32],
        z: &[f32],
        order: &[u32],
        first: PlaneFit,
        imu_up: Option<[f64; 3]>,
        cfg: &DetectConfig,
        prosac: &mut Prosac,
    ) -> PlaneFit {
        let n = x.len();
        let tau = cfg.prosac.tau_mm as f32;
        let pc = &cfg.plane;
        self.candidates.clear();
        self.background.clear();
        self.owner.clear();
        self.owner.resize(n, 0);
        self.chosen = 0;
        let up = UpRule::new(cfg, imu_up);
        self.push_candidate(x, y, z, first, tau, up.cos(&first.plane));
        if pc.rule == PlaneRule::Largest {
            self.background.push(false);
            return first;
        }
        self.fit_candidates(x, y, z, order, cfg, &up, prosac);
        let chosen = self.pick_support(x, y, z, cfg, &up);
        self.chosen = chosen;
        self.mark_background(x, y, z, cfg);
        let mut fit = self.candidates[chosen].fit;
        if chosen != 0 {
            let support = self.candidates[chosen].fit.plane;
            fit.inliers = crate::prosac::support(x, y, z, &support, tau, 0);
            fit.iterations = self.candidates.iter().map(|c| c.fit.iterations).sum();
        }
        fit
    }

    /// Further candidates after the first, up to `plane.candidates`: PROSAC again on the points
    /// no candidate explains, in the same confidence order, with an eighth of the hypotheses.
    #[allow(clippy::too_many_arguments)]
    fn fit_candidates(
        &mut self,
        x: &[f32],
        y: &[f32],
        z: &[f32],
        order: &[u32],
        cfg: &DetectConfig,
        up: &UpRule,
        prosac: &mut Prosac,
    ) {
        let n = x.len();
        let tau = cfg.prosac.tau_mm as f32;
        while self.candidates.len() < cfg.plane.candidates {
            // The points no candidate explains, in confidence order.
            self.sx.clear();
            self.sy.clear();
            self.sz.clear();
            self.sub_to_full.clear();
            self.full_to_sub.clear();
            self.full_to_sub.resize(n, u32::MAX);
            for i in 0..n {
                if self.owner[i] == 0 {
                    self.full_to_sub[i] = self.sub_to_full.len() as u32;
                    self.sub_to_full.push(i as u32);
                    self.sx.push(x[i]);
                    self.sy.push(y[i]);
                    self.sz.push(z[i]);
                }
            }
            if self.sub_to_full.len() < cfg.prosac.min_support {
                break;
            }
            self.sub_order.clear();
            for &i in order {
                let s = self.full_to_sub[i as usize];
                if s != u32::MAX {
                    self.sub_order.push(s);
                }
            }
            // A further plane PROSAC cannot find in an eighth of the hypotheses is small: the
            // cap bounds the search's cost on frames with one big plane (no second one to find).
            let sub_cfg = ProsacConfig {
                max_iterations: (cfg.prosac.max_iterations / 8).max(1),
                seed: cfg
                    .prosac
                    .seed
                    .wrapping_add(self.candidates.len() as u64 * 0x9E37_79B9),
                ..cfg.prosac.clone()
            };
            let Some(fit) = prosac.fit(&self.sx, &self.sy, &self.sz, &self.sub_order, &sub_cfg)
            else {
                break;
            };
            self.push_candidate(x, y, z, fit, tau, up.cos(&fit.plane));
        }
    }

    /// Steps 1–3 of the module doc: the index of the support among the candidates (horizontal,
    /// something standing on it, not an object's top, the highest; else the largest horizontal
    /// one; else the first).
    fn pick_support(
        &mut self,
        x: &[f32],
        y: &[f32],
        z: &[f32],
        cfg: &DetectConfig,
        up: &UpRule,
    ) -> usize {
        let pc = &cfg.plane;
        let tau = cfg.prosac.tau_mm as f32;
        // At most 8 candidates (validated): fixed arrays, no allocation per frame.
        let mut horizontal_buf = [0usize; 8];
        let mut nh = 0;
        for k in 0..self.candidates.len() {
            if up.is_horizontal(self.candidates[k].up_cos) {
                horizontal_buf[nh] = k;
                nh += 1;
            }
        }
        let horizontal = &horizontal_buf[..nh];
        if horizontal.is_empty() {
            return 0;
        }
        let largest = horizontal
            .iter()
            .map(|&k| self.candidates[k].fit.inliers)
            .max()
            .unwrap_or(0);
        let floor = (largest as f64 * pc.min_support_ratio).ceil() as usize;
        for &k in horizontal {
            if self.candidates[k].fit.inliers >= floor {
                let s = self.standing(x, y, z, k, tau, pc.stand_height_mm as f32);
                self.candidates[k].standing = s;
            }
        }
        // A plane whose centroid stands on a larger horizontal one (between τ and
        // `stand_height_mm` above it) is an object's face (a box top with something stacked
        // on it, a tilted lid), not the support.
        let c = &self.candidates;
        let object_top = |k: usize| {
            horizontal.iter().any(|&j| {
                let h = c[j].fit.plane.signed_distance_mm(c[k].centroid_mm);
                j != k
                    && c[j].fit.inliers > c[k].fit.inliers
                    && h > cfg.prosac.tau_mm
                    && h <= pc.stand_height_mm
            })
        };
        // Of the planes with objects on them, the highest: start from the largest and move
        // to any that lies above it (its centroid more than 3τ over the current choice).
        let mut stood_on: Option<usize> = None;
        let mut eligible_buf = [0usize; 8];
        let mut ne = 0;
        for &k in horizontal {
            if c[k].fit.inliers >= floor
                && c[k].standing >= pc.min_standing_points
                && !object_top(k)
            {
                eligible_buf[ne] = k;
                ne += 1;
            }
        }
        let eligible = &mut eligible_buf[..ne];
        eligible.sort_unstable_by_key(|&k| (usize::MAX - c[k].fit.inliers, k));
        for &k in eligible.iter() {
            match stood_on {
                None => stood_on = Some(k),
                Some(b) => {
                    if c[b].fit.plane.signed_distance_mm(c[k].centroid_mm) > 3.0 * cfg.prosac.tau_mm
                    {
                        stood_on = Some(k);
                    }
                }
            }
        }
        stood_on.unwrap_or_else(|| {
            horizontal
                .iter()
                .copied()
                .max_by_key(|&k| (c[k].fit.inliers, usize::MAX - k))
                .unwrap_or(0)
        })
    }

    /// Rise of the other candidates above the chosen support: walls are background. A
    /// candidate is a wall when most of its inliers rise above half `stand_height_mm`; its
    /// highest inlier alone is not enough, since a plane through an object's face also takes
    /// in the few far points (the room beyond the table) that happen to lie on it.
    fn mark_background(&mut self, x: &[f32], y: &[f32], z: &[f32], cfg: &DetectConfig) {
        let pc = &cfg.plane;
        let chosen = self.chosen;
        let support = self.candidates[chosen].fit.plane;
        let k_all = self.candidates.len();
        let mut rise = [0f32; 8];
        let mut high = [0usize; 8];
        let mut total = [0usize; 8];
        let half = (pc.stand_height_mm * 0.5) as f32;
        for i in 0..x.len() {
            let o = self.owner[i] as usize;
            if o != 0 && o - 1 != chosen {
                let h = signed(&support, x[i], y[i], z[i]);
                rise[o - 1] = rise[o - 1].max(h);
                total[o - 1] += 1;
                high[o - 1] += usize::from(h > half);
            }
        }
        for k in 0..k_all {
            self.candidates[k].rise_mm = f64::from(rise[k]);
            self.background.push(
                k != chosen && f64::from(rise[k]) > pc.stand_height_mm && 2 * high[k] >= total[k],
            );
        }
    }

    /// Whether point `i` (of the cloud the search ran on) lies on a rejected candidate plane that
    /// is background (a wall).
    #[inline]
    pub fn is_background(&self, i: usize) -> bool {
        match self.owner.get(i) {
            Some(&o) if o != 0 => self.background.get(o as usize - 1) == Some(&true),
            _ => false,
        }
    }

    /// Whether a point at (x, y, z) mm would belong to a background candidate: the first
    /// candidate within `tau_mm` of it, in the order they were found (as [`Self::is_background`]
    /// for the points of the search's own cloud), is background.
    #[inline]
    pub fn is_background_at(&self, x: f32, y: f32, z: f32, tau_mm: f32) -> bool {
        for (c, &bg) in self.candidates.iter().zip(&self.background) {
            if signed(&c.fit.plane, x, y, z).abs() <= tau_mm {
                return bg;
            }
        }
        false
    }

    fn push_candidate(
        &mut self,
        x: &[f32],
        y: &[f32],
        z: &[f32],
        fit: PlaneFit,
        tau: f32,
        up_cos: f64,
    ) {
        let k = self.candidates.len() as u8 + 1;
        let p = fit.plane;
        let mut sum = [0f64; 3];
        let mut count = 0usize;
        for i in 0..x.len() {
            if self.owner[i] == 0 && signed(&p, x[i], y[i], z[i]).abs() <= tau {
                self.owner[i] = k;
                sum[0] += f64::from(x[i]);
                sum[1] += f64::from(y[i]);
                sum[2] += f64::from(z[i]);
                count += 1;
            }
        }
        let m = count.max(1) as f64;
        self.candidates.push(Candidate {
            fit,
            up_cos,
            standing: 0,
            rise_mm: 0.0,
            centroid_mm: [sum[0] / m, sum[1] / m, sum[2] / m],
        });
    }

    /// Points between τ and `height` above candidate `k` whose foot falls inside its footprint:
    /// the grid cells (in the plane's own coordinates) its inliers occupy, filled between the
    /// first and last occupied cell of each row and of each column, so that the holes an object
    /// leaves in the table (its base, its shadow) count as table.
    fn standing(
        &mut self,
        x: &[f32],
        y: &[f32],
        z: &[f32],
        k: usize,
        tau: f32,
        height: f32,
    ) -> usize {
        let p = self.candidates[k].fit.plane;
        let nrm = p.normal;
        let (u, v) = in_plane_basis(nrm);
        let owner = (k + 1) as u8;
        let (mut lo_u, mut lo_v, mut hi_u, mut hi_v) = (f32::MAX, f32::MAX, f32::MIN, f32::MIN);
        for i in 0..x.len() {
            if self.owner[i] == owner {
                let (pu, pv) = (
                    u[0] * x[i] + u[1] * y[i] + u[2] * z[i],
                    v[0] * x[i] + v[1] * y[i] + v[2] * z[i],
                );
                lo_u = lo_u.min(pu);
                hi_u = hi_u.max(pu);
                lo_v = lo_v.min(pv);
                hi_v = hi_v.max(pv);
            }
        }
        if lo_u > hi_u {
            return 0;
        }
        let span = (hi_u - lo_u).max(hi_v - lo_v);
        let cell = FOOTPRINT_CELL_MM.max(span / (FOOTPRINT_MAX_CELLS - 1) as f32);
        let nu = ((hi_u - lo_u) / cell) as usize + 1;
        let nv = ((hi_v - lo_v) / cell) as usize + 1;
        self.cells.clear();
        self.cells.resize(nu * nv, false);
        let cell_of = |pu: f32, pv: f32| -> Option<(usize, usize)> {
            let cu = ((pu - lo_u) / cell).floor();
            let cv = ((pv - lo_v) / cell).floor();
            (cu >= 0.0 && cv >= 0.0 && (cu as usize) < nu && (cv as usize) < nv)
                .then_some((cu as usize, cv as usize))
        };
        for i in 0..x.len() {
            if self.owner[i] == owner {
                let pu = u[0] * x[i] + u[1] * y[i] + u[2] * z[i];
                let pv = v[0] * x[i] + v[1] * y[i] + v[2] * z[i];
                if let Some((cu, cv)) = cell_of(pu, pv) {
                    self.cells[cv * nu + cu] = true;
                }
            }
        }
        self.row_span.clear();
        self.row_span.resize(nv, (u16::MAX, 0));
        self.col_span.clear();
        self.col_span.resize(nu, (u16::MAX, 0));
        for cv in 0..nv {
            for cu in 0..nu {
                if self.cells[cv * nu + cu] {
                    let r = &mut self.row_span[cv];
                    r.0 = r.0.min(cu as u16);
                    r.1 = r.1.max(cu as u16);
                    let c = &mut self.col_span[cu];
                    c.0 = c.0.min(cv as u16);
                    c.1 = c.1.max(cv as u16);
                }
            }
        }
        let mut count = 0;
        for i in 0..x.len() {
            let h = signed(&p, x[i], y[i], z[i]);
            if h <= tau || h > height || self.owner[i] != 0 {
                continue;
            }
            // The foot of the point on the plane.
            let (fx, fy, fz) = (
                x[i] - h * nrm[0] as f32,
                y[i] - h * nrm[1] as f32,
                z[i] - h * nrm[2] as f32,
            );
            let pu = u[0] * fx + u[1] * fy + u[2] * fz;
            let pv = v[0] * fx + v[1] * fy + v[2] * fz;
            if let Some((cu, cv)) = cell_of(pu, pv) {
                let (r, c) = (self.row_span[cv], self.col_span[cu]);
                let (cu, cv) = (cu as u16, cv as u16);
                if r.0 <= cu && cu <= r.1 && c.0 <= cv && cv <= c.1 {
                    count += 1;
                }
            }
        }
        count
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::config::DetectConfig;
    use crate::frame::{DepthImage, Intrinsics};
    use crate::pipeline::{Detector, NoClock};
    use crate::scene::Status;

    /// An axis-aligned box standing on the table (world mm: x right, y away, z up from the top).
    #[derive(Clone, Copy)]
    pub(crate) struct Block {
        pub lo: [f64; 3],
        pub hi: [f64; 3],
    }

    /// A ray-cast tabletop in world mm (table top z = 0, floor z = −floor_mm, an optional wall
    /// x = wall_x_mm to the side, blocks on the table), seen by a camera `height_mm` above the
    /// table top, pitched down by `pitch_deg` and rolled by `roll_deg`. Returns the depth image
    /// (mm), its intrinsics and the world up direction in the camera frame.
    pub(crate) struct TableScene {
        pub height_mm: f64,
        pub pitch_deg: f64,
        pub roll_deg: f64,
        pub table_half_x_mm: f64,
        pub table_y_mm: [f64; 2],
        pub floor_mm: f64,
        pub wall_x_mm: Option<f64>,
        pub blocks: Vec<Block>,
        pub width: u32,
        pub height: u32,
        pub f_px: f64,
    }

    impl TableScene {
        /// Camera axes (right, down, forward) in world coordinates.
        pub(crate) fn axes(&self) -> [[f64; 3]; 3] {
            let (t, r) = (self.pitch_deg.to_radians(), self.roll_deg.to_radians());
            let right0 = [1.0, 0.0, 0.0];
            let down0 = [0.0, -t.sin(), -t.cos()];
            let fwd = [0.0, t.cos(), -t.sin()];
            let mix = |a: [f64; 3], b: [f64; 3], ca: f64, cb: f64| {
                [
                    ca * a[0] + cb * b[0],
                    ca * a[1] + cb * b[1],
                    ca * a[2] + cb * b[2],
                ]
            };
            let right = mix(right0, down0, r.cos(), r.sin());
            let down = mix(right0, down0, -r.sin(), r.cos());
            [right, down, fwd]
        }

        /// World up in the camera frame.
        pub(crate) fn up_camera(&self) -> [f64; 3] {
            let [r, d, f] = self.axes();
            [r[2], d[2], f[2]]
        }

        pub(crate) fn render(&self) -> (DepthImage, Intrinsics) {
            let [r, d, f] = self.axes();
            let (w, h) = (self.width, self.height);
            let (cx, cy) = (f64::from(w) / 2.0, f64::from(h) / 2.0);
            let cam = [0.0, 0.0, self.height_mm];
            let mut data = vec![0u16; (w * h) as usize];
            for v in 0..h {
                for u in 0..w {
                    let dc = [
                        (f64::from(u) - cx) / self.f_px,
                        (f64::from(v) - cy) / self.f_px,
                        1.0,
                    ];
                    let dir = [
                        dc[0] * r[0] + dc[1] * d[0] + dc[2] * f[0],
                        dc[0] * r[1] + dc[1] * d[1] + dc[2] * f[1],
                        dc[0] * r[2] + dc[1] * d[2] + dc[2] * f[2],
                    ];
                    let at = |t: f64| {
                        [
                            cam[0] + t * dir[0],
                            cam[1] + t * dir[1],
                            cam[2] + t * dir[2],
                        ]
                    };
                    let mut best = f64::INFINITY;
                    // Table top and floor.
                    for (z0, table) in [(0.0, true), (-self.floor_mm, false)] {
                        if dir[2] < 0.0 {
                            let t = (z0 - cam[2]) / dir[2];
                            let p = at(t);
                            let on_table = p[0].abs() <= self.table_half_x_mm
                                && p[1] >= self.table_y_mm[0]
                                && p[1] <= self.table_y_mm[1];
                            if t > 0.0 && on_table == table {
                                best = best.min(t);
                            }
                        }
                    }
                    if let Some(xw) = self.wall_x_mm {
                        if dir[0].abs() > 1e-12 {
                            let t = (xw - cam[0]) / dir[0];
                            if t > 0.0 && at(t)[2] >= -self.floor_mm {
                                best = best.min(t);
                            }
                        }
                    }
                    for b in &self.blocks {
                        let (mut t0, mut t1) = (0.0f64, f64::INFINITY);
                        for ax in 0..3 {
                            if dir[ax].abs() < 1e-12 {
                                if cam[ax] < b.lo[ax] || cam[ax] > b.hi[ax] {
                                    t0 = f64::INFINITY;
                                }
                                continue;
                            }
                            let (a, c) = (
                                (b.lo[ax] - cam[ax]) / dir[ax],
                                (b.hi[ax] - cam[ax]) / dir[ax],
                            );
                            t0 = t0.max(a.min(c));
                            t1 = t1.min(a.max(c));
                        }
                        if t0 <= t1 && t0 > 0.0 {
                            best = best.min(t0);
                        }
                    }
                    // Depth along the optical axis is t (the ray's z component is 1).
                    if best.is_finite() && best < 60000.0 {
                        data[(v * w + u) as usize] = best.round() as u16;
                    }
                }
            }
            let intr = Intrinsics {
                width: w,
                height: h,
                fx: self.f_px,
                fy: self.f_px,
                cx,
                cy,
            };
            (DepthImage::new(w, h, 0.001, data).unwrap(), intr)
        }
    }

    /// Table 450 mm below a camera pitched 25° down, a near wall 100 mm to its left, three blocks.
    pub(crate) fn wall_scene() -> TableScene {
        TableScene {
            height_mm: 450.0,
            pitch_deg: 25.0,
            roll_deg: 0.0,
            table_half_x_mm: 700.0,
            table_y_mm: [0.0, 1400.0],
            floor_mm: 740.0,
            wall_x_mm: Some(-100.0),
            blocks: vec![
                Block {
                    lo: [40.0, 420.0, 0.0],
                    hi: [110.0, 490.0, 120.0],
                },
                Block {
                    lo: [200.0, 600.0, 0.0],
                    hi: [280.0, 680.0, 90.0],
                },
                Block {
                    lo: [-60.0, 700.0, 0.0],
                    hi: [20.0, 760.0, 150.0],
                },
            ],
            width: 640,
            height: 480,
            f_px: 600.0,
        }
    }

    fn up_angle_deg(n: [f64; 3], up: [f64; 3]) -> f64 {
        (n[0] * up[0] + n[1] * up[1] + n[2] * up[2])
            .clamp(-1.0, 1.0)
            .acos()
            .to_degrees()
    }

    fn run(scene: &TableScene, cfg: DetectConfig, up: Option<[f64; 3]>) -> (f64, Detector) {
        let (depth, intr) = scene.render();
        let mut det = Detector::new(cfg).unwrap();
        det.set_up_hint(up).unwrap();
        let r = det.detect(&depth, &intr, &mut NoClock).unwrap();
        assert_eq!(r.status, Status::Ok, "{:?}", r.reason);
        let n = r.plane.unwrap().plane.normal;
        (up_angle_deg(n, scene.up_camera()), det)
    }

    #[test]
    fn a_subsampled_search_finds_the_plane_of_the_whole_cloud() {
        // Decimation 2: ~60k points, the search runs on every 3rd block row and column.
        let scene = wall_scene();
        let (depth, intr) = scene.render();
        let mut fits = Vec::new();
        for max_points in [8534, 0] {
            let mut cfg = DetectConfig::default();
            cfg.cloud.decimation = 2;
            cfg.cloud.range_adaptive = false;
            cfg.prosac.max_points = max_points;
            let mut det = Detector::new(cfg).unwrap();
            let r = det.detect(&depth, &intr, &mut NoClock).unwrap();
            assert_eq!(r.status, Status::Ok, "{:?}", r.reason);
            assert!(r.points > 3 * 8534, "{} points", r.points);
            let fit = r.plane.unwrap();
            // The support is counted on the whole cloud either way.
            assert_eq!(
                fit.inliers,
                crate::prosac::support(
                    &det.cloud().x,
                    &det.cloud().y,
                    &det.cloud().z,
                    &fit.plane,
                    10.0,
                    0
                )
            );
            fits.push((
                fit,
                r.clusters.len(),
                up_angle_deg(fit.plane.normal, scene.up_camera()),
            ));
        }
        let ((a, ka, ua), (b, kb, ub)) = (fits[0], fits[1]);
        assert!(ua < 2.0 && ub < 2.0, "{ua}° / {ub}° from up");
        assert!((a.plane.d_mm - b.plane.d_mm).abs() < 3.0, "{a:?} vs {b:?}");
        assert!(
            a.inliers.abs_diff(b.inliers) * 50 < b.inliers,
            "{a:?} vs {b:?}"
        );
        assert_eq!(ka, kb);
    }

    #[test]
    fn the_wall_wins_the_paper_rule_and_the_table_the_support_rule() {
        let scene = wall_scene();
        let mut paper = DetectConfig::default();
        paper.plane.rule = PlaneRule::Largest;
        let (a_paper, _) = run(&scene, paper, None);
        // The near wall is densest and largest: the paper's single plane is the wall (normal
        // horizontal, 90° from up).
        assert!(a_paper > 80.0, "paper rule plane {a_paper}° from up");
        let (a, det) = run(&scene, DetectConfig::default(), None);
        assert!(a < 2.0, "support plane {a}° from up");
        let (cands, chosen) = det.plane_candidates();
        assert!(chosen > 0 && cands.len() >= 2, "{cands:?}");
        // The wall rises above the table: background, not an object; the target is a block.
        assert!(cands[0].rise_mm > 300.0, "{cands:?}");
        let (depth, intr) = scene.render();
        let mut det = Detector::new(DetectConfig::default()).unwrap();
        let r = det.detect(&depth, &intr, &mut NoClock).unwrap();
        let t = r.target.unwrap().centroid_mm;
        assert!(t[0] > -40.0, "target {t:?} on the wall at x = -100 mm");
    }

    #[test]
    fn a_rolled_camera_needs_the_imu_up() {
        let mut scene = wall_scene();
        scene.roll_deg = 75.0;
        let (a, _) = run(&scene, DetectConfig::default(), Some(scene.up_camera()));
        assert!(a < 2.0, "with the IMU's up: {a}°");
    }

    #[test]
    fn the_table_not_the_floor_nor_an_empty_box_top() {
        // Camera high above a small table: the floor around it outnumbers the table top.
        let mut scene = wall_scene();
        scene.wall_x_mm = None;
        scene.height_mm = 700.0;
        scene.pitch_deg = 60.0;
        scene.table_half_x_mm = 180.0;
        scene.table_y_mm = [250.0, 650.0];
        scene.floor_mm = 450.0;
        scene.blocks = vec![
            Block {
                lo: [-60.0, 350.0, 0.0],
                hi: [10.0, 420.0, 110.0],
            },
            Block {
                lo: [40.0, 480.0, 0.0],
                hi: [120.0, 560.0, 80.0],
            },
        ];
        let chosen_d = |det: &Detector| {
            let (c, k) = det.plane_candidates();
            c[k].fit.plane.d_mm
        };
        let (a, det) = run(&scene, DetectConfig::default(), None);
        assert!(a < 2.0, "{a}°");
        let d = chosen_d(&det);
        assert!(
            (d - 700.0).abs() < 10.0,
            "plane {d} mm from the camera, table at 700"
        );
        // The paper's rule takes the floor.
        let mut paper = DetectConfig::default();
        paper.plane.rule = PlaneRule::Largest;
        let (_, det) = run(&scene, paper, None);
        let d = chosen_d(&det);
        assert!(
            (d - 1150.0).abs() < 10.0,
            "paper rule: plane {d} mm, floor at 1150"
        );
    }
}
