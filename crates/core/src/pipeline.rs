//! Algorithm 1 end to end, with buffers reused from frame to frame.

use crate::cloud::PointCloud;
use crate::color_split::{ColorSplitInput, ColorSplitter};
use crate::config::{CloudConfig, ClusterMeasure, DetectConfig};
use crate::dbscan::{Dbscan, NOISE};
use crate::density::Density;
use crate::error::CoreError;
use crate::frame::{ColorView, DepthView, Intrinsics};
use crate::grid::Grid;
use crate::pca::{dot, moments, sym_eigen};
use crate::prosac::Prosac;
use crate::scene::{Cluster, Detection, Edge, Plane, PlaneFit, StageTimes, Status};
use crate::separate::{SeparationInput, Separator};
use crate::stack::{StackCut, StackInput};
use crate::support::{unit, SupportSearch};
use crate::surface::SupportSurface;
use crate::target::{control_state, select_target_weighted};
use crate::{LABEL_CLUSTER0, LABEL_NOISE, LABEL_NONE, LABEL_PLANE};

pub use crate::clock::{Clock, NoClock};

/// Runs Algorithm 1 frame after frame, reusing its buffers.
#[derive(Debug)]
pub struct Detector {
    config: DetectConfig,
    cloud: PointCloud,
    grid: Grid,
    density: Density,
    prosac: Prosac,
    support: SupportSearch,
    surface: SupportSurface,
    stack: StackCut,
    /// Whether step 5c ran on the last frame (its labels are the clusters').
    stacked: bool,
    /// Up direction from an IMU (camera frame, unit), replacing `plane.up` while set.
    up_hint: Option<[f64; 3]>,
    dbscan: Dbscan,
    separator: Separator,
    separated: bool,
    color_split: ColorSplitter,
    /// Whether step 5c made the last frame's labels.
    colored: bool,
    /// Pixel of each residual point (step 5c's input).
    hpix: Vec<u32>,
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
    /// Height of each residual point above the support surface, mm.
    hh: Vec<f32>,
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
    let rank = crate::quantiles::nearest_rank(crate::scene::NEAR_SURFACE_QUANTILE, depths.len());
    let (_, v, _) = depths.select_nth_unstable_by(rank - 1, f32::total_cmp);
    f64::from(*v)
}

fn ms(a: u64, b: u64) -> f64 {
    b.saturating_sub(a) as f64 / 1e6
}

/// What step 1 chose for one frame ([`crate::cloud::adaptive_sampling`]).
#[derive(Debug, Clone, Copy)]
struct Sampling {
    /// Decimation (pixels per block side).
    decimation: u32,
    /// ε, mm.
    epsilon_mm: f64,
    /// Median depth of the frame, mm (0 without the range rule).
    z_median_mm: f64,
}

/// The plane's coefficients (n, d) in f32, as every per-point test uses them.
fn plane_f32(plane: &Plane) -> (f32, f32, f32, f32) {
    (
        plane.normal[0] as f32,
        plane.normal[1] as f32,
        plane.normal[2] as f32,
        plane.d_mm as f32,
    )
}

/// A frame that matches its intrinsics and whose pixel buffer has width × height values.
fn check_frame(depth: DepthView<'_>, intrinsics: &Intrinsics) -> Result<(), CoreError> {
    depth.check_intrinsics(intrinsics)?;
    if depth.data.len() != depth.width as usize * depth.height as usize {
        return Err(CoreError::DepthSize {
            width: depth.width,
            height: depth.height,
            len: depth.data.len(),
        });
    }
    Ok(())
}

/// The scene graph G_t (step 6): an edge between every two cluster centroids, with its length.
fn scene_graph(clusters: &[Cluster]) -> Vec<Edge> {
    let mut edges = Vec::new();
    for i in 0..clusters.len() {
        for j in i + 1..clusters.len() {
            let (p, q) = (clusters[i].centroid_mm, clusters[j].centroid_mm);
            let dd = ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt();
            edges.push(Edge {
                a: i as u32,
                b: j as u32,
                distance_mm: dd,
            });
        }
    }
    edges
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
            surface: SupportSurface::default(),
            stack: StackCut::default(),
            stacked: false,
            up_hint: None,
            dbscan: Dbscan::default(),
            separator: Separator::default(),
            separated: false,
            color_split: ColorSplitter::default(),
            colored: false,
            hpix: Vec::new(),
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
            hh: Vec::new(),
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

    /// The support surface of the last frame (the plane's bend across the image, step 3c).
    pub fn support_surface(&self) -> &SupportSurface {
        &self.surface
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

    /// Algorithm 1 on one frame (with its colour, when given), step by step.
    fn detect_frame(
        &mut self,
        depth: DepthView<'_>,
        color: Option<ColorView<'_>>,
        intrinsics: &Intrinsics,
        clock: &mut dyn Clock,
    ) -> Result<Detection, CoreError> {
        check_frame(depth, intrinsics)?;
        let mut times = StageTimes::default();
        let t0 = clock.now_ns();
        // Step 1 (eq. 3).
        let sampling = self.build_cloud(depth, intrinsics);
        let t1 = clock.now_ns();
        times.cloud = ms(t0, t1);
        let mut det = self.new_detection(sampling.decimation, times);
        if let Some(reason) = self.too_few_points() {
            det.status = Status::InvalidFrame;
            det.reason = Some(reason);
            det.timing_ms.total = ms(t0, clock.now_ns());
            return Ok(det);
        }
        // Steps 2–3b on every k-th point (`prosac.max_points`).
        let s_blocks = self.subsample_for_plane(sampling.decimation);
        // Step 2 (eq. 4–5).
        self.compute_density(intrinsics, sampling, s_blocks);
        let t2 = clock.now_ns();
        times.density = ms(t1, t2);
        // Step 3 (eq. 6–9).
        let fit = self.fit_plane();
        let t3 = clock.now_ns();
        times.prosac = ms(t2, t3);
        let Some(fit) = fit else {
            let cfg = &self.config;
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
        let fit = self.choose_support(fit);
        // Step 3c: the support surface (the plane with the sensor's bend).
        self.fit_surface(&fit.plane);
        let t3 = clock.now_ns();
        times.prosac = ms(t2, t3);
        det.plane = Some(fit);
        // Step 4: H_t.
        self.residual(&fit.plane);
        let t4 = clock.now_ns();
        times.residual = ms(t3, t4);
        // Step 5: DBSCAN (ε, μ) on H_t; 5b: touching and stacked objects split; 5c: split
        // where colour and surface change; 5d: stacks.
        let eps_dbscan = self.dbscan_epsilon_mm(sampling);
        let k = self.cluster(intrinsics, eps_dbscan);
        let k = self.separate(intrinsics, eps_dbscan, k);
        let k = self.split_by_color(color, intrinsics, eps_dbscan, k);
        // 5d: an object standing on another's top face cut off.
        let k = self.cut_stacks(intrinsics, &fit.plane, eps_dbscan, k);
        let t5 = clock.now_ns();
        times.dbscan = ms(t4, t5);
        // Step 6: per-cluster PCA → G_t.
        self.gather_members(k);
        det.clusters = (0..k)
            .map(|j| self.describe_cluster(j, depth.width, depth.height))
            .collect();
        det.edges = scene_graph(&det.clusters);
        // Step 7: eq. 14 and eq. 15.
        self.choose_target(&mut det);
        let t6 = clock.now_ns();
        times.scene = ms(t5, t6);
        times.total = ms(t0, t6);
        det.timing_ms = times;
        Ok(det)
    }

    /// Step 1 (eq. 3): the point cloud, at the range-adaptive decimation and ε
    /// (`cloud.range_adaptive`, [`crate::cloud::adaptive_sampling`]); clears the last frame's
    /// densities, plane candidates and point labels.
    fn build_cloud(&mut self, depth: DepthView<'_>, intrinsics: &Intrinsics) -> Sampling {
        let cfg = &self.config;
        self.density.clear();
        self.support.candidates.clear();
        let (decimation, epsilon_mm, z_median_mm) = crate::cloud::adaptive_sampling(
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
        self.epsilon_mm = epsilon_mm;
        self.cloud.build(depth, intrinsics, &cloud_cfg);
        self.point_labels.clear();
        self.point_labels.resize(self.cloud.len(), LABEL_NONE);
        Sampling {
            decimation,
            epsilon_mm,
            z_median_mm,
        }
    }

    /// The frame's detection before step 2: status `ok`, no plane, no clusters.
    fn new_detection(&self, decimation: u32, times: StageTimes) -> Detection {
        let cfg = &self.config;
        Detection {
            status: Status::Ok,
            reason: None,
            points: self.cloud.len(),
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
        }
    }

    /// Why the cloud is too small for the frame to be processed (`min_valid_points`), if it is.
    fn too_few_points(&self) -> Option<String> {
        let (n, cfg) = (self.cloud.len(), &self.config);
        (n < cfg.min_valid_points).then(|| {
            format!(
                "{n} points with depth in [{}, {}] mm; at least min_valid_points = {} are needed",
                cfg.cloud.z_min_mm, cfg.cloud.z_max_mm, cfg.min_valid_points
            )
        })
    }

    /// The block subsample of steps 2–3b (`prosac.max_points`): the points of every s-th block
    /// row and column, s = ⌈√(N / max_points)⌉, so it stays uniform over the image (not at
    /// decimation 1); `stride` = s² scales the point counts of these steps. Returns s.
    fn subsample_for_plane(&mut self, decimation: u32) -> u32 {
        let (n, cfg) = (self.cloud.len(), &self.config);
        let s_blocks = if cfg.prosac.max_points == 0 || n <= cfg.prosac.max_points || decimation < 2
        {
            1
        } else {
            ((n as f64 / cfg.prosac.max_points as f64).sqrt().ceil() as u32).max(1)
        };
        let stride = (s_blocks * s_blocks) as usize;
        self.stride = stride;
        self.subset_of.clear();
        if stride == 1 {
            return s_blocks;
        }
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
        self.plane_cfg.plane.min_standing_points = (cfg.plane.min_standing_points / stride).max(1);
        s_blocks
    }

    /// Step 2 (eq. 4–5): densities and the confidence order of the points of steps 2–3b. On a
    /// subsample, ε follows its spacing as the range rule does.
    fn compute_density(&mut self, intrinsics: &Intrinsics, sampling: Sampling, s_blocks: u32) {
        let cfg = &self.config;
        let eps = if self.stride > 1 && cfg.cloud.range_adaptive {
            let f = 0.5 * (intrinsics.fx + intrinsics.fy);
            let spacing = sampling.z_median_mm * f64::from(sampling.decimation * s_blocks) / f;
            sampling.epsilon_mm.max(cfg.cloud.spacing_ratio * spacing) as f32
        } else {
            sampling.epsilon_mm as f32
        };
        let (px, py, pz) = if self.stride > 1 {
            (&self.px, &self.py, &self.pz)
        } else {
            (&self.cloud.x, &self.cloud.y, &self.cloud.z)
        };
        self.grid.build(px, py, pz, eps);
        self.density.compute(&mut self.grid);
    }

    /// Step 3 (eq. 6–9): PROSAC's π* on the points of steps 2–3b.
    fn fit_plane(&mut self) -> Option<PlaneFit> {
        let (px, py, pz, pcfg) = if self.stride > 1 {
            (&self.px, &self.py, &self.pz, &self.plane_cfg)
        } else {
            (&self.cloud.x, &self.cloud.y, &self.cloud.z, &self.config)
        };
        self.prosac
            .fit(px, py, pz, &self.density.order, &pcfg.prosac)
    }

    /// Step 3b: the support plane among several hypotheses (`plane.rule`, [`SupportSearch`]),
    /// its support counted on the whole cloud.
    fn choose_support(&mut self, first: PlaneFit) -> PlaneFit {
        let (px, py, pz, pcfg) = if self.stride > 1 {
            (&self.px, &self.py, &self.pz, &self.plane_cfg)
        } else {
            (&self.cloud.x, &self.cloud.y, &self.cloud.z, &self.config)
        };
        let mut fit = self.support.choose(
            px,
            py,
            pz,
            &self.density.order,
            first,
            self.up_hint,
            pcfg,
            &mut self.prosac,
        );
        if self.stride > 1 {
            fit.inliers = crate::prosac::support(
                &self.cloud.x,
                &self.cloud.y,
                &self.cloud.z,
                &fit.plane,
                self.config.prosac.tau_mm as f32,
                0,
            );
        }
        fit
    }

    /// Step 3c ([`crate::surface`]): the sensor's bend of the support plane across the image.
    fn fit_surface(&mut self, plane: &Plane) {
        let (a, b, c, d) = plane_f32(plane);
        let cloud = &self.cloud;
        self.surface.fit(
            cloud.len(),
            cloud.image_size(),
            |i| a * cloud.x[i] + b * cloud.y[i] + c * cloud.z[i] + d,
            |i| cloud.pixel[i],
            self.config.plane.max_bend_mm,
            self.config.prosac.tau_mm,
        );
    }

    /// Step 4: H_t = P \ π* (and, with `residual.drop_far_side`, without the far side of the
    /// plane; without the points of background planes): the plane's inliers labelled, the
    /// residual's indices, coordinates and heights above the support surface gathered.
    fn residual(&mut self, plane: &Plane) {
        let tau = self.config.prosac.tau_mm as f32;
        let (a, b, c, d) = plane_f32(plane);
        self.residual.clear();
        self.hx.clear();
        self.hy.clear();
        self.hz.clear();
        self.hh.clear();
        let drop_far = self.config.residual.drop_far_side;
        let width = self.cloud.image_size().0;
        let bent = self.surface.is_active();
        for i in 0..self.cloud.len() {
            let (x, y, z) = (self.cloud.x[i], self.cloud.y[i], self.cloud.z[i]);
            let mut s = a * x + b * y + c * z + d;
            if bent {
                s -= self.surface.bend_mm(self.cloud.pixel[i], width);
            }
            if s.abs() <= tau {
                self.point_labels[i] = LABEL_PLANE;
            } else if (s < 0.0 && drop_far) || self.support.is_background_at(x, y, z, tau) {
                self.point_labels[i] = LABEL_NONE;
            } else {
                self.residual.push(i as u32);
                self.hx.push(x);
                self.hy.push(y);
                self.hz.push(z);
                self.hh.push(s);
            }
        }
    }

    /// DBSCAN's ε for this frame, mm: `dbscan.epsilon_mm` (or ε) scaled as the range rule
    /// scaled ε.
    fn dbscan_epsilon_mm(&self, sampling: Sampling) -> f32 {
        let cfg = &self.config;
        (cfg.dbscan_epsilon_mm() * sampling.epsilon_mm / cfg.density.epsilon_mm) as f32
    }

    /// Step 5: DBSCAN (ε, μ) on H_t; with `dbscan.range_adaptive_mu` the core test of point i
    /// uses μ_i = clamp(round(μ · (ε / (r · s_i))²), mu_min, μ), s_i = z_i · d / f. Returns the
    /// cluster count.
    fn cluster(&mut self, intrinsics: &Intrinsics, eps_dbscan: f32) -> usize {
        let cfg = &self.config;
        let min_points = if cfg.dbscan.range_adaptive_mu {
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
        self.dbscan.run_with_min_points(
            &self.hx,
            &self.hy,
            &self.hz,
            eps_dbscan,
            cfg.dbscan.mu,
            min_points,
        )
    }

    /// Step 5b (`separation.enabled`, not with voxels): DBSCAN's `k` clusters of touching or
    /// stacked objects split ([`Separator`]). Returns the cluster count.
    fn separate(&mut self, intrinsics: &Intrinsics, eps_dbscan: f32, k: usize) -> usize {
        let cfg = &self.config;
        self.separated = cfg.separation.enabled && cfg.cloud.voxel_mm == 0.0 && k > 0;
        if !self.separated {
            return k;
        }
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
            height_mm: &self.hh,
        };
        self.separator
            .run(&input, self.dbscan.labels(), k, &cfg.separation)
    }

    /// Step 5c (`color.mode = "boundary"`, with a colour frame, not with voxels): clusters split
    /// along colour-geometry boundaries ([`ColorSplitter`]). Returns the cluster count.
    fn split_by_color(
        &mut self,
        color: Option<ColorView<'_>>,
        intrinsics: &Intrinsics,
        eps_dbscan: f32,
        k: usize,
    ) -> usize {
        let cfg = &self.config;
        let color = match color {
            Some(c) if cfg.color.mode.is_on() && cfg.cloud.voxel_mm == 0.0 && k > 0 => c,
            _ => {
                self.colored = false;
                return k;
            }
        };
        let (w, h) = self.cloud.image_size();
        let dcm = self.cloud.decimation();
        let cols = w.div_ceil(dcm);
        self.hpix.clear();
        let pixel = &self.cloud.pixel;
        self.hpix
            .extend(self.residual.iter().map(|&i| pixel[i as usize]));
        if !self.separated {
            // Step 5b made the residual points' grid cells when it ran.
            self.cells.clear();
            self.cells.extend(
                self.hpix
                    .iter()
                    .map(|&px| (px / w / dcm) * cols + (px % w) / dcm),
            );
        }
        let input = ColorSplitInput {
            x: &self.hx,
            y: &self.hy,
            z: &self.hz,
            pixel: &self.hpix,
            cell: &self.cells,
            cols,
            rows: h.div_ceil(dcm),
            focal_px: 0.5 * (intrinsics.fx + intrinsics.fy),
            decimation: dcm,
            epsilon_mm: eps_dbscan,
            noise_mm: cfg.separation.noise_mm,
            color,
        };
        let labels = if self.separated {
            self.separator.labels()
        } else {
            self.dbscan.labels()
        };
        self.colored = true;
        self.color_split.run(&input, labels, k, &cfg.color)
    }

    /// Step 5d (`separation.stacks`, after steps 5b–5c): objects standing on another's top face
    /// cut off ([`StackCut`]). Returns the cluster count.
    fn cut_stacks(&mut self, intrinsics: &Intrinsics, plane: &Plane, eps: f32, k: usize) -> usize {
        self.stacked = self.separated && self.config.separation.stacks;
        if !self.stacked {
            return k;
        }
        let (w, h) = self.cloud.image_size();
        let dcm = self.cloud.decimation();
        let n = plane.normal;
        let input = StackInput {
            x: &self.hx,
            y: &self.hy,
            z: &self.hz,
            cell: &self.cells,
            cols: w.div_ceil(dcm),
            rows: h.div_ceil(dcm),
            occupied: &self.occupied,
            height_mm: &self.hh,
            up: [n[0] as f32, n[1] as f32, n[2] as f32],
            focal_px: 0.5 * (intrinsics.fx + intrinsics.fy),
            decimation: dcm,
            epsilon_mm: eps,
        };
        let labels = if self.colored {
            self.color_split.labels()
        } else {
            self.separator.labels()
        };
        self.stack.run(&input, labels, k, &self.config.separation)
    }

    /// The `k` clusters' point lists (indices into the cloud, flattened) and every residual
    /// point's label (as steps 5–5d left them).
    fn gather_members(&mut self, k: usize) {
        let labels = if self.stacked {
            self.stack.labels()
        } else if self.colored {
            self.color_split.labels()
        } else if self.separated {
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

    /// Step 6: cluster `j`'s PCA (centroid, principal axes, extents) and its pixel box in the
    /// `width` × `height` image (with decimation a point stands for its whole block).
    fn describe_cluster(&mut self, j: usize, width: u32, height: u32) -> Cluster {
        let idx = &self.members[self.member_start[j] as usize..self.member_start[j + 1] as usize];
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
            let (u, v) = (px % width, px / width);
            bb[0] = bb[0].min(u);
            bb[1] = bb[1].min(v);
            bb[2] = bb[2].max(u);
            bb[3] = bb[3].max(v);
        }
        let dcm = self.cloud.decimation();
        bb[2] = (bb[2] / dcm * dcm + dcm - 1).min(width - 1);
        bb[3] = (bb[3] / dcm * dcm + dcm - 1).min(height - 1);
        bb[0] = bb[0] / dcm * dcm;
        bb[1] = bb[1] / dcm * dcm;
        Cluster {
            id: j as u32,
            points: idx.len(),
            centroid_mm: m.mean,
            axes,
            eigenvalues_mm2: [vals[0].max(0.0), vals[1].max(0.0), vals[2].max(0.0)],
            extent_mm: [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]],
            bbox_px: bb,
            near_mm: near_quantile(&mut self.depths),
        }
    }

    /// Step 7: the target (eq. 14) and S_{t+1} (eq. 15); status `no_objects` without a target.
    fn choose_target(&self, det: &mut Detection) {
        let cfg = &self.config;
        det.target = select_target_weighted(&det.clusters, &cfg.target, det.point_weight);
        det.control_state = control_state(det.target.as_ref(), &cfg.control, true);
        if det.target.is_some() {
            return;
        }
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
    use super::*;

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

    fn cluster(id: u32, c: [f64; 3]) -> Cluster {
        Cluster {
            id,
            points: 40,
            centroid_mm: c,
            axes: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            eigenvalues_mm2: [1.0; 3],
            extent_mm: [10.0; 3],
            bbox_px: [0, 0, 1, 1],
            near_mm: c[2],
        }
    }

    #[test]
    fn the_scene_graph_joins_every_pair_of_centroids() {
        let cs = [
            cluster(0, [0.0, 0.0, 500.0]),
            cluster(1, [30.0, 40.0, 500.0]),
            cluster(2, [0.0, 0.0, 620.0]),
        ];
        let e = scene_graph(&cs);
        let got: Vec<(u32, u32, f64)> = e.iter().map(|e| (e.a, e.b, e.distance_mm)).collect();
        assert_eq!(got, [(0, 1, 50.0), (0, 2, 120.0), (1, 2, 130.0)]);
        assert!(scene_graph(&cs[..1]).is_empty());
    }

    #[test]
    fn a_frame_must_match_its_intrinsics_and_its_buffer() {
        let intr = Intrinsics {
            width: 4,
            height: 3,
            fx: 500.0,
            fy: 500.0,
            cx: 2.0,
            cy: 1.5,
        };
        let data = [1000u16; 12];
        fn view(data: &[u16], width: u32) -> DepthView<'_> {
            DepthView {
                width,
                height: 3,
                depth_unit_m: 0.001,
                data,
            }
        }
        assert!(check_frame(view(&data, 4), &intr).is_ok());
        assert!(matches!(
            check_frame(view(&data[..11], 4), &intr),
            Err(CoreError::DepthSize { len: 11, .. })
        ));
        assert!(check_frame(view(&data, 3), &intr).is_err());
    }
}
