//! Step 1: depth image + intrinsics → point cloud P (eq. 3).

use std::collections::HashMap;

use crate::config::CloudConfig;
use crate::frame::{DepthView, Intrinsics};
use crate::grid::NONE;

/// The point cloud P = {p_i} in camera coordinates, millimetres (x right, y down, z forward),
/// kept in structure-of-arrays form, with the pixel each point came from.
#[derive(Debug, Default, Clone)]
pub struct PointCloud {
    /// x of each point, mm.
    pub x: Vec<f32>,
    /// y of each point, mm.
    pub y: Vec<f32>,
    /// z of each point, mm.
    pub z: Vec<f32>,
    /// Representative pixel of each point, `v * width + u`.
    pub pixel: Vec<u32>,
    width: u32,
    height: u32,
    decimation: u32,
    /// For each decimation block, its (pre-voxel) point or NONE.
    block_point: Vec<u32>,
    /// For each pre-voxel point, its voxel (final point); empty when voxels are off.
    voxel_of: Vec<u32>,
    /// Valid raw depth range and crop, to decide which pixels a label covers.
    raw_min: u16,
    raw_max: u16,
    crop: u32,
    // Scratch.
    col: Vec<f32>,
    row: Vec<f32>,
    voxel_ids: HashMap<u64, u32>,
    sums: Vec<[f64; 3]>,
    counts: Vec<u32>,
}

/// Range-adaptive sampling (not in the paper): the decimation d and neighbourhood radius ε for
/// a frame, from its median depth z̃ (valid pixels in `[z_min_mm, z_max_mm]`, sampled on a
/// 4-pixel lattice) and focal length f (the mean of f_x, f_y), with s(d) = z̃·d / f the spacing of
/// neighbouring points at z̃:
///
/// * d_range = max(1, ⌊ε·f / (r·z̃)⌋), the largest d with s(d) ≤ ε / r (r = `spacing_ratio`);
/// * d_budget = max(`decimation`, ⌈√(W·H / `max_points`)⌉), the coarsest d for the point budget;
/// * d = min(d_range, d_budget); ε' = max(ε, r·s(d)) (ε grows only when even d = 1 is too
///   sparse, beyond z̃ = ε·f / r ≈ 5 m for f = 525).
///
/// A 640×480 frame at 0.3–0.9 m keeps d = 6 (f ≈ 615, ε = 20 mm); at 2 m d = 2; a 1280×720 D435
/// frame at 0.6 m keeps d = 6 (d = 11 with `max_points` = 8534). With `range_adaptive` off, or no valid pixel, it returns
/// (`decimation`, ε); with `decimation` = 1 (exact mode) d stays 1. Returns (d, ε' mm, z̃ mm).
pub fn adaptive_sampling<'a>(
    depth: impl Into<DepthView<'a>>,
    intrinsics: &Intrinsics,
    cfg: &CloudConfig,
    epsilon_mm: f64,
    hist: &mut Vec<u32>,
) -> (u32, f64, f64) {
    if !cfg.range_adaptive {
        return (cfg.decimation.max(1), epsilon_mm, 0.0);
    }
    let depth = depth.into();
    let mm_per_unit = depth.depth_unit_m * 1000.0;
    let raw_min = (cfg.z_min_mm / mm_per_unit).ceil().clamp(1.0, 65535.0) as u16;
    let raw_max = (cfg.z_max_mm / mm_per_unit).floor().clamp(0.0, 65535.0) as u16;
    // Median by a histogram of 10 mm bins.
    const BIN_MM: f64 = 10.0;
    let bins = (cfg.z_max_mm / BIN_MM) as usize + 1;
    hist.clear();
    hist.resize(bins, 0);
    let (w, h) = (depth.width as usize, depth.height as usize);
    let mut count = 0u32;
    for v in (0..h).step_by(4) {
        for u in (0..w).step_by(4) {
            let raw = depth.data[v * w + u];
            if raw >= raw_min && raw <= raw_max {
                let b = ((f64::from(raw) * mm_per_unit / BIN_MM) as usize).min(bins - 1);
                hist[b] += 1;
                count += 1;
            }
        }
    }
    if count == 0 {
        return (cfg.decimation.max(1), epsilon_mm, 0.0);
    }
    let mut acc = 0u32;
    let mut z_med = cfg.z_max_mm;
    for (b, &c) in hist.iter().enumerate() {
        acc += c;
        if 2 * acc >= count {
            z_med = (b as f64 + 0.5) * BIN_MM;
            break;
        }
    }
    let f = 0.5 * (intrinsics.fx + intrinsics.fy);
    let r = cfg.spacing_ratio;
    let d = if cfg.decimation <= 1 {
        // Exact mode stays exact.
        1
    } else {
        let d_range = ((epsilon_mm * f / (r * z_med)).floor() as u32).clamp(1, 64);
        let budget = ((w * h) as f64 / cfg.max_points as f64).sqrt().ceil() as u32;
        d_range.min(cfg.decimation.max(budget).clamp(1, 64))
    };
    let eps = epsilon_mm.max(r * z_med * f64::from(d) / f);
    (d, eps, z_med)
}

impl PointCloud {
    /// Number of points N.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// Whether the cloud is empty.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Point `i` as `[x, y, z]` mm.
    #[inline]
    pub fn point(&self, i: usize) -> [f64; 3] {
        [
            f64::from(self.x[i]),
            f64::from(self.y[i]),
            f64::from(self.z[i]),
        ]
    }

    /// Image size the cloud was built from.
    pub fn image_size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// Decimation block edge in pixels.
    pub fn decimation(&self) -> u32 {
        self.decimation
    }

    /// Per-pixel image of per-point values: `out[v·w + u] = point_values[p]` for the point p
    /// that stands for pixel (u, v) ([`PointCloud::point_of_pixel`]), `empty` elsewhere; `out`
    /// is resized to width × height of `depth`. Returns false, leaving every pixel `empty`, when
    /// `depth` is not the frame the cloud was built from or `point_values` has not one value per
    /// point. (The label image of `exograsp detect --labels-out` is this with the point labels.)
    pub fn pixel_image<'a>(
        &self,
        depth: impl Into<DepthView<'a>>,
        point_values: &[u16],
        empty: u16,
        out: &mut Vec<u16>,
    ) -> bool {
        let depth = depth.into();
        let (w, h) = (depth.width, depth.height);
        out.clear();
        out.resize(w as usize * h as usize, empty);
        if self.image_size() != (w, h) || point_values.len() != self.len() {
            return false;
        }
        for v in 0..h {
            for u in 0..w {
                if let Some(p) = self.point_of_pixel(depth, u, v) {
                    out[(v * w + u) as usize] = point_values[p];
                }
            }
        }
        true
    }

    /// The point that stands for pixel (u, v), if the pixel has a valid depth that became (part
    /// of) a point: with decimation, every valid pixel of a block maps to the block's point; with
    /// voxels, to its voxel's point.
    pub fn point_of_pixel<'a>(
        &self,
        depth: impl Into<DepthView<'a>>,
        u: u32,
        v: u32,
    ) -> Option<usize> {
        let depth = depth.into();
        if u < self.crop
            || v < self.crop
            || u + self.crop >= self.width
            || v + self.crop >= self.height
        {
            return None;
        }
        let d = depth.at(u, v);
        if d == 0 || d < self.raw_min || d > self.raw_max {
            return None;
        }
        let bw = self.width.div_ceil(self.decimation);
        let b = (v / self.decimation) * bw + u / self.decimation;
        let p = *self.block_point.get(b as usize)?;
        if p == NONE {
            return None;
        }
        if self.voxel_of.is_empty() {
            Some(p as usize)
        } else {
            Some(self.voxel_of[p as usize] as usize)
        }
    }

    /// Rebuilds the cloud from a depth frame (eq. 3):
    /// Z = M_t(u, v)·unit, X = (u − c_x)·Z / f_x, Y = (v − c_y)·Z / f_y,
    /// keeping pixels with z in `[z_min_mm, z_max_mm]`, outside the border crop, one per
    /// decimation block, then optionally merged per voxel.
    ///
    /// The caller checks that `intrinsics` match the image size.
    pub fn build<'a>(
        &mut self,
        depth: impl Into<DepthView<'a>>,
        intrinsics: &Intrinsics,
        cfg: &CloudConfig,
    ) {
        let depth = depth.into();
        let (w, h) = (depth.width, depth.height);
        let d = cfg.decimation.max(1);
        self.width = w;
        self.height = h;
        self.decimation = d;
        self.crop = cfg.border_crop_px;
        self.x.clear();
        self.y.clear();
        self.z.clear();
        self.pixel.clear();
        self.voxel_of.clear();
        let mm_per_unit = depth.depth_unit_m * 1000.0;
        // Raw-unit range equivalent to [z_min_mm, z_max_mm].
        let raw_min = (cfg.z_min_mm / mm_per_unit).ceil().clamp(1.0, 65535.0) as u16;
        let raw_max_f = (cfg.z_max_mm / mm_per_unit).floor();
        let raw_max = raw_max_f.clamp(0.0, 65535.0) as u16;
        self.raw_min = raw_min;
        self.raw_max = raw_max;
        self.col.clear();
        self.col
            .extend((0..w).map(|u| ((f64::from(u) - intrinsics.cx) / intrinsics.fx) as f32));
        self.row.clear();
        self.row
            .extend((0..h).map(|v| ((f64::from(v) - intrinsics.cy) / intrinsics.fy) as f32));
        let bw = w.div_ceil(d);
        let bh = h.div_ceil(d);
        self.block_point.clear();
        self.block_point.resize((bw * bh) as usize, NONE);
        let crop = self.crop;
        if 2 * crop >= w || 2 * crop >= h || raw_min > raw_max {
            return;
        }
        let (u0, u1, v0, v1) = (crop, w - crop, crop, h - crop);
        let scale = mm_per_unit as f32;
        let data = depth.data;
        for by in 0..bh {
            let vs = (by * d).max(v0);
            let ve = ((by + 1) * d).min(v1);
            if vs >= ve {
                continue;
            }
            for bx in 0..bw {
                let us = (bx * d).max(u0);
                let ue = ((bx + 1) * d).min(u1);
                if us >= ue {
                    continue;
                }
                // First valid pixel of the block, row-major.
                'block: for v in vs..ve {
                    let rowi = (v * w) as usize;
                    for u in us..ue {
                        let raw = data[rowi + u as usize];
                        if raw >= raw_min && raw <= raw_max {
                            let zmm = f32::from(raw) * scale;
                            self.block_point[(by * bw + bx) as usize] = self.x.len() as u32;
                            self.x.push(self.col[u as usize] * zmm);
                            self.y.push(self.row[v as usize] * zmm);
                            self.z.push(zmm);
                            self.pixel.push(v * w + u);
                            break 'block;
                        }
                    }
                }
            }
        }
        if cfg.voxel_mm > 0.0 {
            self.voxelise(cfg.voxel_mm);
        }
    }

    /// Voxel-grid downsampling: the points of each voxel of edge `voxel_mm` become their centroid;
    /// the voxel keeps the pixel of its first point. Voxels are numbered in order of first point.
    fn voxelise(&mut self, voxel_mm: f64) {
        let n = self.x.len();
        self.voxel_ids.clear();
        self.sums.clear();
        self.counts.clear();
        self.voxel_of.clear();
        self.voxel_of.reserve(n);
        let mut rep_pixel: Vec<u32> = Vec::new();
        let inv = 1.0 / voxel_mm;
        for i in 0..n {
            let p = [
                f64::from(self.x[i]),
                f64::from(self.y[i]),
                f64::from(self.z[i]),
            ];
            let k = |c: f64| ((c * inv).floor() as i64 + (1 << 20)) as u64 & ((1 << 21) - 1);
            let key = (k(p[2]) << 42) | (k(p[1]) << 21) | k(p[0]);
            let next = self.sums.len() as u32;
            let id = *self.voxel_ids.entry(key).or_insert(next);
            if id == next {
                self.sums.push([0.0; 3]);
                self.counts.push(0);
                rep_pixel.push(self.pixel[i]);
            }
            let s = &mut self.sums[id as usize];
            s[0] += p[0];
            s[1] += p[1];
            s[2] += p[2];
            self.counts[id as usize] += 1;
            self.voxel_of.push(id);
        }
        self.x.clear();
        self.y.clear();
        self.z.clear();
        for (s, &c) in self.sums.iter().zip(&self.counts) {
            let c = f64::from(c);
            self.x.push((s[0] / c) as f32);
            self.y.push((s[1] / c) as f32);
            self.z.push((s[2] / c) as f32);
        }
        self.pixel = rep_pixel;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::DepthImage;
    use crate::support::tests::{Block, TableScene};

    /// A table seen at 45° from `range_mm` (to the look point), three 80 × 80 × 120 mm blocks
    /// (half that below 600 mm, to stay in view) around the look point, 640×480 at f = 600 px.
    fn scene_at(range_mm: f64) -> TableScene {
        let h = range_mm * 45f64.to_radians().sin();
        let y = h;
        let s = (range_mm / 600.0).min(1.0);
        let block = |x: f64, dy: f64| Block {
            lo: [(x - 40.0) * s, y + (dy - 40.0) * s, 0.0],
            hi: [(x + 40.0) * s, y + (dy + 40.0) * s, 120.0 * s],
        };
        TableScene {
            height_mm: h,
            pitch_deg: 45.0,
            roll_deg: 0.0,
            table_half_x_mm: 4000.0,
            table_y_mm: [0.0, 8000.0],
            floor_mm: 740.0,
            wall_x_mm: None,
            blocks: vec![block(-150.0, 0.0), block(0.0, 150.0), block(150.0, -100.0)],
            width: 640,
            height: 480,
            f_px: 600.0,
        }
    }

    /// Clusters of at least 30 points with the configuration `cfg`.
    fn objects(scene: &TableScene, cfg: crate::DetectConfig) -> (usize, u32, f64) {
        let (depth, intr) = scene.render();
        let mut det = crate::Detector::new(cfg).unwrap();
        let r = det.detect(&depth, &intr, &mut crate::NoClock).unwrap();
        let n = r.clusters.iter().filter(|c| c.points >= 30).count();
        let (d, eps) = det.sampling();
        (n, d, eps)
    }

    #[test]
    fn range_adaptive_sampling_finds_the_objects_from_0_3_to_3_m() {
        for range_mm in [300.0, 600.0, 1000.0, 2000.0, 3000.0] {
            let s = scene_at(range_mm);
            let (n, d, eps) = objects(&s, crate::DetectConfig::default());
            assert_eq!(
                n, 3,
                "{range_mm} mm: {n} objects at decimation {d}, ε {eps} mm"
            );
        }
        // The paper's fixed decimation 6 loses them at 2–3 m (points ~20–30 mm apart > ε).
        let mut fixed = crate::DetectConfig::default();
        fixed.cloud.range_adaptive = false;
        for range_mm in [2000.0, 3000.0] {
            let (n, ..) = objects(&scene_at(range_mm), fixed.clone());
            assert!(n < 3, "{range_mm} mm, fixed decimation: {n} objects");
        }
    }

    #[test]
    fn the_adaptive_rule() {
        let cfg = CloudConfig::default();
        let mut hist = Vec::new();
        let flat = |w: u32, h: u32, z: u16| {
            DepthImage::new(w, h, 0.001, vec![z; (w * h) as usize]).unwrap()
        };
        let i = |w: u32, h: u32, f: f64| Intrinsics {
            width: w,
            height: h,
            fx: f,
            fy: f,
            cx: f64::from(w) / 2.0,
            cy: f64::from(h) / 2.0,
        };
        // 640×480 at 0.8 m, f = 615: d = 6 as the paper; at 2 m, f = 525: d = 2.
        let (d, e, z) = adaptive_sampling(
            &flat(640, 480, 800),
            &i(640, 480, 615.0),
            &cfg,
            20.0,
            &mut hist,
        );
        assert_eq!((d, e), (6, 20.0), "z {z}");
        let (d, e, _) = adaptive_sampling(
            &flat(640, 480, 2000),
            &i(640, 480, 525.0),
            &cfg,
            20.0,
            &mut hist,
        );
        assert_eq!((d, e), (2, 20.0));
        // 1280×720 D435 at 0.6 m: d = 7 by default; the point budget of a 640×480 frame gives 11.
        let (d, _, _) = adaptive_sampling(
            &flat(1280, 720, 600),
            &i(1280, 720, 921.0),
            &cfg,
            20.0,
            &mut hist,
        );
        assert_eq!(d, 7);
        let small = CloudConfig {
            max_points: 8534,
            ..cfg.clone()
        };
        let (d, _, _) = adaptive_sampling(
            &flat(1280, 720, 600),
            &i(1280, 720, 921.0),
            &small,
            20.0,
            &mut hist,
        );
        assert_eq!(d, 11);
        // 8 m: even d = 1 is sparse, ε grows to keep r spacings per ε.
        let (d, e, _) = adaptive_sampling(
            &flat(640, 480, 8000),
            &i(640, 480, 525.0),
            &cfg,
            20.0,
            &mut hist,
        );
        assert_eq!(d, 1);
        assert!((e - cfg.spacing_ratio * 8005.0 / 525.0).abs() < 0.1, "{e}");
        // Exact mode stays exact; off = the fixed values.
        let exact = CloudConfig {
            decimation: 1,
            ..cfg.clone()
        };
        assert_eq!(
            adaptive_sampling(
                &flat(1280, 720, 600),
                &i(1280, 720, 921.0),
                &exact,
                20.0,
                &mut hist
            )
            .0,
            1
        );
        let off = CloudConfig {
            range_adaptive: false,
            ..cfg
        };
        assert_eq!(
            adaptive_sampling(
                &flat(640, 480, 2000),
                &i(640, 480, 525.0),
                &off,
                20.0,
                &mut hist
            )
            .0,
            6
        );
    }

    fn intr(w: u32, h: u32) -> Intrinsics {
        Intrinsics {
            width: w,
            height: h,
            fx: 500.0,
            fy: 400.0,
            cx: 3.5,
            cy: 2.0,
        }
    }

    #[test]
    fn back_projection_matches_hand_computed_points() {
        // 8x5 image, one pixel at (u=6, v=1) = 1500 units of 0.001 m, one at (0, 4) = 250.
        let mut data = vec![0u16; 40];
        data[8 + 6] = 1500;
        data[4 * 8] = 250;
        let depth = DepthImage::new(8, 5, 0.001, data).unwrap();
        let cfg = CloudConfig {
            decimation: 1,
            ..CloudConfig::default()
        };
        let mut c = PointCloud::default();
        c.build(&depth, &intr(8, 5), &cfg);
        assert_eq!(c.len(), 2);
        // Z = 1500 mm, X = (6 − 3.5)·1500/500 = 7.5, Y = (1 − 2)·1500/400 = −3.75.
        let p = c.point(0);
        assert!(
            (p[0] - 7.5).abs() < 1e-4 && (p[1] + 3.75).abs() < 1e-4 && (p[2] - 1500.0).abs() < 1e-3
        );
        assert_eq!(c.pixel[0], 8 + 6);
        // Z = 250, X = (0 − 3.5)·250/500 = −1.75, Y = (4 − 2)·250/400 = 1.25.
        let q = c.point(1);
        assert!(
            (q[0] + 1.75).abs() < 1e-4 && (q[1] - 1.25).abs() < 1e-4 && (q[2] - 250.0).abs() < 1e-3
        );
    }

    #[test]
    fn range_crop_decimation_and_units() {
        // 0.1 mm units: 1999 → 199.9 mm (below z_min), 2000 → 200 mm (kept).
        let mut data = vec![2000u16; 16];
        data[0] = 1999;
        data[5] = 0;
        let depth = DepthImage::new(4, 4, 0.0001, data).unwrap();
        let mut c = PointCloud::default();
        let cfg = CloudConfig {
            decimation: 1,
            ..CloudConfig::default()
        };
        c.build(&depth, &intr(4, 4), &cfg);
        assert_eq!(c.len(), 14);
        assert!((c.point(0)[2] - 200.0).abs() < 1e-3);
        // Crop 1 px: only the 2x2 centre, one of which is 0.
        let cfg = CloudConfig {
            decimation: 1,
            border_crop_px: 1,
            ..CloudConfig::default()
        };
        c.build(&depth, &intr(4, 4), &cfg);
        assert_eq!(c.len(), 3);
        // Decimation 2: blocks of 2x2, first valid pixel each → 4 points; block 0's first valid
        // pixel is (1, 0) because (0, 0) is out of range.
        let cfg = CloudConfig {
            decimation: 2,
            ..CloudConfig::default()
        };
        c.build(&depth, &intr(4, 4), &cfg);
        assert_eq!(c.len(), 4);
        assert_eq!(c.pixel[0], 1);
        // Every valid pixel of block 0 maps to point 0; the out-of-range and zero ones to none.
        assert_eq!(c.point_of_pixel(&depth, 0, 0), None);
        assert_eq!(c.point_of_pixel(&depth, 1, 1), None);
        assert_eq!(c.point_of_pixel(&depth, 0, 1), Some(0));
        assert_eq!(c.point_of_pixel(&depth, 3, 3), Some(3));
    }

    #[test]
    fn voxels_merge_points_to_centroids() {
        let data = vec![1000u16; 64];
        let depth = DepthImage::new(8, 8, 0.001, data).unwrap();
        let mut c = PointCloud::default();
        let cfg = CloudConfig {
            decimation: 1,
            voxel_mm: 1000.0,
            ..CloudConfig::default()
        };
        let i = Intrinsics {
            width: 8,
            height: 8,
            fx: 1000.0,
            fy: 1000.0,
            cx: 3.5,
            cy: 3.5,
        };
        c.build(&depth, &i, &cfg);
        // All 64 points within a few mm of each other → at most 8 voxels (a voxel boundary may
        // cut through x = 0 / y = 0), centroid z = 1000.
        assert!(c.len() <= 8 && !c.is_empty());
        for k in 0..c.len() {
            assert!((c.point(k)[2] - 1000.0).abs() < 1e-3);
        }
        for u in 0..8 {
            assert!(c.point_of_pixel(&depth, u, 2).is_some());
        }
    }
}
