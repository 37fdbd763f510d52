//! Algorithm 1 end to end, with buffers reused from frame to frame.

use crate::cloud::PointCloud;
use crate::config::{CloudConfig, ClusterMeasure, DetectConfig};
use crate::dbscan::{Dbscan, NOISE};
use crate::density::Density;
use crate::error::CoreError;
use crate::frame::{ColorView, DepthView, Intrinsics};
use crate::grid::Grid;
use crate::pca::{dot, moments, sym_eigen};
use crate::prosac::Prosac;
use crate::scene::{Cluster, Detection, Edge, StageTimes, Status};
use crate::separate::{SeparationInput, Separator};
use crate::support::{unit, SupportSearch};
use crate::target::{control_state, select_target_weighted};
use crate::{LABEL_CLUSTER0, LABEL_NOISE, LABEL_NONE, LABEL_PLANE};

/// A monotonic clock supplied by the caller (the core reads no clock of its own).
pub trait Clock {
    /// Nanoseconds since an arbitrary origin.
    fn now_ns(&mut self) -> u64;
}

/// A clock that always reads 0 (timings come out as 0).
#[derive(Debug, Default, Clone, Copy)]
pub struct NoClock;

impl Clock for NoClock {
    fn now_ns(&mut self) -> u64 {
        0
    }
}

/// Runs Algorithm 1 frame after frame, reusing its buffers.
#[derive(Debug)]
pub struct Detector {
    config: DetectConfig,
    cloud: PointCloud,
    grid: Grid,
    density: Density,
    prosac: Prosac,
    support: SupportSearch,
    /// Up direction from an IMU (camera frame, unit), replacing `plane.up` while set.
    up_hint: Option<[f64; 3]>,
    dbscan: Dbscan,
    separator: Separator,
    separated: bool,
    occupied: Vec<bool>,
    min_points: Vec<u32>,
    stride: usize,
    subset_of: Vec<u32>,
    block_sub: Vec<u32>,
    px: Vec<f32>,
    py: Vec<f32>,
    pz: Vec<f32>,
    plane_cfg: DetectConfig,
    cells: Vec<u32>,
    /// Depth histogram of the range-adaptive rule.
    depth_hist: Vec<u32>,
    /// ε of the last frame, mm (`density.epsilon_mm`, or the range-adaptive one).
    epsilon_mm: f64,
    /// Label of each point of the last frame.
    point_labels: Vec<u16>,
    /// Indices (into the cloud) of the residual H_t.
    residual: Vec<u32>,
    hx: Vec<f32>,
    hy: Vec<f32>,
    hz: Vec<f32>,
    /// Per-cluster point lists, flattened.
    members: Vec<u32>,
    member_start: Vec<u32>,
    fill: Vec<u32>,
    depths: Vec<f32>,
}

/// The [`crate::scene::NEAR_SURFACE_QUANTILE`] nearest-rank percentile of `depths`
/// (reordered), mm; 0 if empty.
fn near_quantile(depths: &mut [f32]) -> f64 {
    if depths.is_empty() {
        return 0.0;
    }
    let n = depths.len();
    let rank = ((crate::scene::NEAR_SURFACE_QUANTILE * n as f64).ceil() as usize).clamp(1, n);
    let (_, v, _) = depths.select_nth_unstable_by(rank - 1, f32::total_cmp);
    f64::from(*v)
}

fn ms(a: u64, b: u64) -> f64 {
    b.saturating_sub(a) as f64 / 1e6
}

impl Detector {
    /// A detector with a validated configuration.
    pub fn new(config: DetectConfig) -> Result<Self, CoreError> {
        config.validate()?;
        Ok(Self {
            config,
            cloud: PointCloud::default(),
            grid: Grid::default(),
            density: Density::default(),
            prosac: Prosac::default(),
            support: SupportSearch::default(),
            up_hint: None,
            dbscan: Dbscan::default(),
            separator: Separator::default(),
            separated: false,
            occupied: Vec::new(),
            min_points: Vec::new(),
            stride: 1,
            subset_of: Vec::new(),
            block_sub: Vec::new(),
            px: Vec::new(),
            py: Vec::new(),
            pz: Vec::new(),
            plane_cfg: DetectConfig::default(),
            cells: Vec::new(),
            depth_hist: Vec::new(),
            epsilon_mm: 0.0,
            point_labels: Vec::new(),
            residual: Vec::new(),
            hx: Vec::new(),
            hy: Vec::new(),
            hz: Vec::new(),
            members: Vec::new(),
            member_start: Vec::new(),
            fill: Vec::new(),
            depths: Vec::new(),
        })
    }

    /// The configuration in use.
    pub fn config(&self) -> &DetectConfig {
        &self.config
    }

    /// Sets the up direction (camera frame: x right, y down, z forward) for the following frames,
    /// e.g. minus the gravity an IMU's accelerometer measures (a D435i/D455 `accel` stream at
    /// rest reads +9.81 m/s² along up); `None` returns to `plane.up`. A zero or non-finite
    /// vector is refused.
    pub fn set_up_hint(&mut self, up: Option<[f64; 3]>) -> Result<(), CoreError> {
        self.up_hint = match up {
            None => None,
            Some(v) => Some(unit(v).filter(|_| v.iter().all(|c| c.is_finite())).ok_or(
                CoreError::InvalidConfig {
                    field: "up hint",
                    expected: "a finite, non-zero vector [x, y, z] (camera frame)",
                    value: format!("{v:?}"),
                },
            )?),
        };
        Ok(())
    }

    /// The plane candidates of the support search of the last frame (the first is PROSAC's π*
    /// on the whole cloud) and the index of the chosen one.
    pub fn plane_candidates(&self) -> (&[crate::support::Candidate], usize) {
        (&self.support.candidates, self.support.chosen)
    }

    /// The decimation and ε (mm) the last frame was processed with: the configured ones, or
    /// those of the range-adaptive rule ([`crate::cloud::adaptive_sampling`]).
    pub fn sampling(&self) -> (u32, f64) {
        (self.cloud.decimation(), self.epsilon_mm)
    }

    /// The point cloud of the last frame.
    pub fn cloud(&self) -> &PointCloud {
        &self.cloud
    }

    /// Label of each point of the last frame (same codes as [`Detector::label_image`]).
    pub fn point_labels(&self) -> &[u16] {
        &self.point_labels
    }

    /// Confidence w_i (eq. 5) of point `i` of the last frame (0 when the frame stopped before
    /// step 2).
    /// With `prosac.max_points` subsampling, a point's confidence is that of the subsampled point
    /// of its s × s block group (0 when that block has no point).
    pub fn confidence(&self, i: usize) -> f64 {
        match self.subset_of.get(i) {
            None if self.stride <= 1 => self.density.confidence(i),
            Some(&j) if j != u32::MAX => self.density.confidence(j as usize),
            _ => 0.0,
        }
    }

    /// Runs Algorithm 1 on one frame: eq. 3 → eq. 4–5 → eq. 6–9 → H_t → DBSCAN → PCA / G_t →
    /// eq. 14 → eq. 15 (with motor_state on). Errors only for a frame that does not match its
    /// intrinsics; frames the algorithm cannot work with get a non-`ok` [`Status`].
    ///
    /// `depth` is a `&DepthImage` or a [`DepthView`] of memory the caller owns (read in place).
    pub fn detect<'a>(
        &mut self,
        depth: impl Into<DepthView<'a>>,
        intrinsics: &Intrinsics,
        clock: &mut dyn Clock,
    ) -> Result<Detection, CoreError> {
        self.detect_frame(depth.into(), None, intrinsics, clock)
    }

    /// [`Detector::detect`] with the frame's colour, registered to `depth` (same size and pixel
    /// grid; an error otherwise), for the steps that use colour; `None` is a depth-only frame,
    /// exactly as [`Detector::detect`].
    pub fn detect_with_color<'a, 'b>(
        &mut self,
        depth: impl Into<DepthView<'a>>,
        color: Option<ColorView<'b>>,
        intrinsics: &Intrinsics,
        clock: &mut dyn Clock,
    ) -> Result<Detection, CoreError> {
        let depth = depth.into();
        if let Some(c) = &color {
            c.check_registered(&depth)?;
        }
        self.detect_frame(depth, color, intrinsics, clock)
    }

    fn detect_frame(
        &mut self,
        depth: DepthView<'_>,
        _color: Option<ColorView<'_>>,
        intrinsics: &Intrinsics,
        clock: &mut dyn Clock,
    ) -> Result<Detection, CoreError> {
        depth.check_intrinsics(intrinsics)?;
        if depth.data.len() != depth.width as usize * depth.height as usize {
            return Err(CoreError::DepthSize {
                width: depth.width,
                height: depth.height,
                len: depth.data.len(),
            });
        }
        let cfg = &self.config;
        let mut times = StageTimes::default();
        let t0 = clock.now_ns();

        // Step 1 (eq. 3).
        self.density.clear();
        self.support.candidates.clear();
        // Range-adaptive decimation and ε (`cloud.range_adaptive`).
        let (decimation, eps_mm, z_med_mm) = crate::cloud::adaptive_sampling(
            depth,
            intrinsics,
            &cfg.cloud,
            cfg.density.epsilon_mm,
            &mut self.depth_hist,
        );
        let cloud_cfg = CloudConfig {
            decimation,
            ..cfg.cloud.clone()
        };
        self.epsilon_mm = eps_mm;
        self.cloud.build(depth, intrinsics, &cloud_cfg);
        let n = self.cloud.len();
        self.point_labels.clear();
        self.point_labels.resize(n, LABEL_NONE);
        let t1 = clock.now_ns();
        times.cloud = ms(t0, t1);
        let mut det = Detection {
            status: Status::Ok,
            reason: None,
            points: n,
            plane: None,
            clusters: Vec::new(),
            edges: Vec::new(),
            target: None,
            control_state: crate::target::STOP,
            timing_ms: times,
            // With voxels a point is a voxel's centroid, not a block: each counts once.
            point_weight: match cfg.target.min_cluster_measure {
                ClusterMeasure::Pixels if cfg.cloud.voxel_mm == 0.0 => {
                    (f64::from(decimation) / f64::from(cfg.cloud.decimation.max(1))).powi(2)
                }
                _ => 1.0,
            },
        };
        if n < cfg.min_valid_points {
            det.status = Status::InvalidFrame;
            det.reason = Some(format!(
                "{n} points with depth in [{}, {}] mm; at least min_valid_points = {} are needed",
                cfg.cloud.z_min_mm, cfg.cloud.z_max_mm, cfg.min_valid_points
            ));
            det.timing_ms.total = ms(t0, clock.now_ns());
            return Ok(det);
        }

        // Steps 2–3b on every k-th point (`prosac.max_points`).
        // The subsample keeps the points of every s-th block row and column,
        // s = ⌈√(N / max_points)⌉, so it stays uniform over the image; `stride` = s² scales the
        // point counts of these steps.
        let s_blocks = if cfg.prosac.max_points == 0 || n <= cfg.prosac.max_points || decimation < 2
        {
            1
        } else {
            ((n as f64 / cfg.prosac.max_points as f64).sqrt().ceil() as u32).max(1)
        };
        let stride = (s_blocks * s_blocks) as usize;
        self.stride = stride;
        self.subset_of.clear();
        if stride > 1 {
            self.px.clear();
            self.py.clear();
            self.pz.clear();
            let (w, h) = self.cloud.image_size();
            let dcm = self.cloud.decimation();
            let cols = w.div_ceil(dcm);
            self.block_sub.clear();
            self.block_sub
                .resize((cols * h.div_ceil(dcm)) as usize, u32::MAX);
            for i in 0..n {
                let px = self.cloud.pixel[i];
                let (bx, by) = ((px % w) / dcm, (px / w) / dcm);
                if bx % s_blocks == 0 && by % s_blocks == 0 {
                    self.block_sub[(by * cols + bx) as usize] = self.px.len() as u32;
                    self.px.push(self.cloud.x[i]);
                    self.py.push(self.cloud.y[i]);
                    self.pz.push(self.cloud.z[i]);
                }
            }
            // Each point's stand-in for its confidence: the subsampled point of its s × s group.
            for i in 0..n {
                let px = self.cloud.pixel[i];
                let (bx, by) = ((px % w) / dcm, (px / w) / dcm);
                let (rx, ry) = (bx - bx % s_blocks, by - by % s_blocks);
                self.subset_of
                    .push(self.block_sub[(ry * cols + rx) as usize]);
            }
            // Point counts of these steps are counts of the subsample.
            self.plane_cfg.clone_from(cfg);
            self.plane_cfg.prosac.min_support = (cfg.prosac.min_support / stride).max(3);
            self.plane_cfg.plane.min_standing_points =
                (cfg.plane.min_standing_points / stride).max(1);
        }
        let (px, py, pz, pcfg) = if stride > 1 {
            (&self.px, &self.py, &self.pz, &self.plane_cfg)
        } else {
            (&self.cloud.x, &self.cloud.y, &self.cloud.z, cfg)
        };

        // Step 2 (eq. 4–5). On a subsample, ε follows its spacing as the range rule does.
        let eps = if stride > 1 && cfg.cloud.range_adaptive {
            let f = 0.5 * (intrinsics.fx + intrinsics.fy);
            let spacing = z_med_mm * f64::from(decimation * s_blocks) / f;
            eps_mm.max(cfg.cloud.spacing_ratio * spacing) as f32
        } else {
            eps_mm as f32
        };
        self.grid.build(px, py, pz, eps);
        self.density.compute(&mut self.grid);
        let t2 = clock.now_ns();
        times.density = ms(t1, t2);

        // Step 3 (eq. 6–9).
        let fit = self
            .prosac
            .fit(px, py, pz, &self.density.order, &pcfg.prosac);
        let t3 = clock.now_ns();
        times.prosac = ms(t2, t3);
        let Some(fit) = fit else {
            det.status = Status::NoPlane;
            det.reason = Some(format!(
                "no plane with at least prosac.min_support = {} points within prosac.tau_mm = {} mm",
                cfg.prosac.min_support, cfg.prosac.tau_mm
            ));
            times.total = ms(t0, t3);
            det.timing_ms = times;
            return Ok(det);
        };
        // Step 3b: the support plane among several hypotheses (`plane.rule`).
        let mut fit = self.support.choose(
            px,
            py,
            pz,
            &self.density.order,
            fit,
            self.up_hint,
            pcfg,
            &mut self.prosac,
        );
        if stride > 1 {
            // The support over the whole cloud.
            fit.inliers = crate::prosac::support(
                &self.cloud.x,
                &self.cloud.y,
                &self.cloud.z,
                &fit.plane,
                cfg.prosac.tau_mm as f32,
                0,
            );
        }
        let t3 = clock.now_ns();
        times.prosac = ms(t2, t3);
        det.plane = Some(fit);

        // Step 4: H_t = P \ π* (and, optionally, without the far side of the plane).
        let tau = cfg.prosac.tau_mm as f32;
        let pl = fit.plane;
        let (a, b, c, d) = (
            pl.normal[0] as f32,
            pl.normal[1] as f32,
            pl.normal[2] as f32,
            pl.d_mm as f32,
        );
        self.residual.clear();
        self.hx.clear();
        self.hy.clear();
        self.hz.clear();
        let drop_far = cfg.residual.drop_far_side;
        for i in 0..n {
            let (x, y, z) = (self.cloud.x[i], self.cloud.y[i], self.cloud.z[i]);
            let s = a * x + b * y + c * z + d;
            if s.abs() <= tau {
                self.point_labels[i] = LABEL_PLANE;
            } else if (s < 0.0 && drop_far) || self.support.is_background_at(x, y, z, tau) {
                self.point_labels[i] = LABEL_NONE;
            } else {
                self.residual.push(i as u32);
                self.hx.push(x);
                self.hy.push(y);
                self.hz.push(z);
            }
        }
        let t4 = clock.now_ns();
        times.residual = ms(t3, t4);

        // Step 5: DBSCAN (ε, μ) on H_t.
        let eps_dbscan = (cfg.dbscan_epsilon_mm() * eps_mm / cfg.density.epsilon_mm) as f32;
        let min_points = if cfg.dbscan.range_adaptive_mu {
            // μ_i = clamp(round(μ · (ε / (r · s_i))²), mu_min, μ), s_i = z_i · d / f.
            let f = 0.5 * (intrinsics.fx + intrinsics.fy);
            let s_ref = f64::from(eps_dbscan) / cfg.cloud.spacing_ratio;
            let k_mm2 = (s_ref * f / f64::from(self.cloud.decimation())).powi(2);
            let (mu, lo) = (cfg.dbscan.mu as f64, cfg.dbscan.mu_min as f64);
            self.min_points.clear();
            self.min_points.extend(
                self.hz
                    .iter()
                    .map(|&z| (mu * k_mm2 / f64::from(z).powi(2)).round().clamp(lo, mu) as u32),
            );
            Some(self.min_points.as_slice())
        } else {
            None
        };
        let k = self.dbscan.run_with_min_points(
            &self.hx,
            &self.hy,
            &self.hz,
            eps_dbscan,
            cfg.dbscan.mu,
            min_points,
        );
        // Step 5b: touching and stacked objects split at concave creases.
        let k = if cfg.separation.enabled && cfg.cloud.voxel_mm == 0.0 && k > 0 {
            let (w, h) = self.cloud.image_size();
            let dcm = self.cloud.decimation();
            let (cols, rows) = (w.div_ceil(dcm), h.div_ceil(dcm));
            let cell_of = |px: u32| (px / w / dcm) * cols + (px % w) / dcm;
            self.occupied.clear();
            self.occupied.resize((cols * rows) as usize, false);
            for &px in &self.cloud.pixel {
                self.occupied[cell_of(px) as usize] = true;
            }
            self.cells.clear();
            self.cells.extend(
                self.residual
                    .iter()
                    .map(|&i| cell_of(self.cloud.pixel[i as usize])),
            );
            let input = SeparationInput {
                x: &self.hx,
                y: &self.hy,
                z: &self.hz,
                cell: &self.cells,
                cols,
                rows,
                occupied: &self.occupied,
                focal_px: 0.5 * (intrinsics.fx + intrinsics.fy),
                decimation: dcm,
                epsilon_mm: eps_dbscan,
                plane: fit.plane,
            };
            let k2 = self
                .separator
                .run(&input, self.dbscan.labels(), k, &cfg.separation);
            self.separated = true;
            k2
        } else {
            self.separated = false;
            k
        };
        let t5 = clock.now_ns();
        times.dbscan = ms(t4, t5);

        // Step 6: per-cluster PCA → G_t.
        let labels = if self.separated {
            self.separator.labels()
        } else {
            self.dbscan.labels()
        };
        self.member_start.clear();
        self.member_start.resize(k + 1, 0);
        for &l in labels {
            if l != NOISE {
                self.member_start[l as usize + 1] += 1;
            }
        }
        for j in 0..k {
            self.member_start[j + 1] += self.member_start[j];
        }
        self.members.clear();
        self.members.resize(self.member_start[k] as usize, 0);
        {
            let fill = &mut self.fill;
            fill.clear();
            fill.extend_from_slice(&self.member_start[..k]);
            for (h, &l) in labels.iter().enumerate() {
                let pi = self.residual[h];
                if l == NOISE {
                    self.point_labels[pi as usize] = LABEL_NOISE;
                } else {
                    self.point_labels[pi as usize] = LABEL_CLUSTER0.saturating_add(l as u16);
                    let slot = &mut fill[l as usize];
                    self.members[*slot as usize] = pi;
                    *slot += 1;
                }
            }
        }
        let (w, dcm) = (depth.width, self.cloud.decimation());
        for j in 0..k {
            let idx =
                &self.members[self.member_start[j] as usize..self.member_start[j + 1] as usize];
            let (x, y, z) = (&self.cloud.x, &self.cloud.y, &self.cloud.z);
            let m = moments(x, y, z, idx.iter().map(|&i| i as usize));
            let (vals, axes) = sym_eigen(m.cov);
            let mut lo = [f64::INFINITY; 3];
            let mut hi = [f64::NEG_INFINITY; 3];
            let mut bb = [u32::MAX, u32::MAX, 0u32, 0u32];
            self.depths.clear();
            for &i in idx {
                let p = self.cloud.point(i as usize);
                self.depths.push(p[2] as f32);
                let q = [p[0] - m.mean[0], p[1] - m.mean[1], p[2] - m.mean[2]];
                for ax in 0..3 {
                    let s = dot(q, axes[ax]);
                    lo[ax] = lo[ax].min(s);
                    hi[ax] = hi[ax].max(s);
                }
                let px = self.cloud.pixel[i as usize];
                let (u, v) = (px % w, px / w);
                bb[0] = bb[0].min(u);
                bb[1] = bb[1].min(v);
                bb[2] = bb[2].max(u);
                bb[3] = bb[3].max(v);
            }
            // With decimation a point stands for its whole block.
            bb[2] = (bb[2] / dcm * dcm + dcm - 1).min(w - 1);
            bb[3] = (bb[3] / dcm * dcm + dcm - 1).min(depth.height - 1);
            bb[0] = bb[0] / dcm * dcm;
            bb[1] = bb[1] / dcm * dcm;
            det.clusters.push(Cluster {
                id: j as u32,
                points: idx.len(),
                centroid_mm: m.mean,
                axes,
                eigenvalues_mm2: [vals[0].max(0.0), vals[1].max(0.0), vals[2].max(0.0)],
                extent_mm: [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]],
                bbox_px: bb,
                near_mm: near_quantile(&mut self.depths),
            });
        }
        for i in 0..det.clusters.len() {
            for j in i + 1..det.clusters.len() {
                let (p, q) = (det.clusters[i].centroid_mm, det.clusters[j].centroid_mm);
                let dd =
                    ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt();
                det.edges.push(Edge {
                    a: i as u32,
                    b: j as u32,
                    distance_mm: dd,
                });
            }
        }

        // Step 7: eq. 14 and eq. 15.
        det.target = select_target_weighted(&det.clusters, &cfg.target, det.point_weight);
        det.control_state = control_state(det.target.as_ref(), &cfg.control, true);
        if det.target.is_none() {
            det.status = Status::NoObjects;
            let at = if det.point_weight == 1.0 {
                String::new()
            } else {
                format!(
                    " ({} at this frame's decimation {})",
                    crate::target::min_points_at(cfg.target.min_cluster_points, det.point_weight),
                    self.cloud.decimation()
                )
            };
            det.reason = Some(format!(
                "{} clusters above the plane, none with at least target.min_cluster_points = {} points{at}",
                det.clusters.len(),
                cfg.target.min_cluster_points
            ));
        }
        let t6 = clock.now_ns();
        times.scene = ms(t5, t6);
        times.total = ms(t0, t6);
        det.timing_ms = times;
        Ok(det)
    }

    /// Per-pixel labels of the last frame, `depth` being that frame: 0 no point / filtered,
    /// 1 plane, 2 DBSCAN noise, 3 + k cluster k. With decimation or voxels every valid pixel a
    /// point stands for carries its label. `out` is resized to width × height.
    pub fn label_image<'a>(&self, depth: impl Into<DepthView<'a>>, out: &mut Vec<u16>) {
        self.cloud
            .pixel_image(depth, &self.point_labels, LABEL_NONE, out);
    }
}

#[cfg(test)]
mod tests {
    use super::near_quantile;

    #[test]
    fn near_quantile_is_the_nearest_rank_fifth_percentile() {
        assert_eq!(near_quantile(&mut []), 0.0);
        assert_eq!(near_quantile(&mut [412.0]), 412.0);
        // 20 values: rank ⌈0.05 · 20⌉ = 1, the smallest.
        let mut v: Vec<f32> = (0..20).rev().map(|i| 300.0 + i as f32).collect();
        assert_eq!(near_quantile(&mut v), 300.0);
        // 100 values: rank 5 (one flying pixel at 50 mm and three at 100 mm are passed over).
        let mut v: Vec<f32> = (0..96).map(|i| 400.0 + i as f32).collect();
        v.extend([50.0, 100.0, 100.0, 100.0]);
        assert_eq!(near_quantile(&mut v), 400.0);
    }
}
