//! All parameters of Algorithm 1 in one place, named as in the paper, with documented defaults.
//!
//! Load from TOML with [`DetectConfig::from_toml_str`]; every field is optional in the file
//! (missing fields take the defaults below) and unknown fields are rejected.
//!
//! Where the paper is ambiguous the choice is a named option:
//! * τ is both the PROSAC plane threshold (`prosac.tau_mm`) and the trigger distance of eq. 15
//!   (`control.tau_mm`); the two are separate parameters here.
//! * The target rule: eq. 14 writes argmin‖g_k‖₂ ([`TargetRule::Norm`], default) while the text says
//!   "closest to the camera optical axis" ([`TargetRule::OpticalAxis`]).
//! * Eq. 15 gates on z_o while Algorithm 1 uses ‖c‖₂ ([`ControlGate::Z`], default, follows eq. 15).
//! * The paper gives no PROSAC stopping rule: Chum & Matas (2005) non-randomness + maximality
//!   ([`StopRule::ChumMatas`], default) or a fixed number of iterations ([`StopRule::MaxIterations`]).
//! * One ε serves eq. 4 and DBSCAN in the paper; `dbscan.epsilon_mm` may override it for DBSCAN.

use serde::{Deserialize, Serialize};

use crate::error::CoreError;

/// Step 1 (eq. 3): which pixels become points.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CloudConfig {
    /// Nearest valid depth, mm. Paper: 200 mm (RealSense D415 visible range).
    pub z_min_mm: f64,
    /// Farthest valid depth, mm. Paper: 10000 mm.
    pub z_max_mm: f64,
    /// Pixels ignored along each image border (0 = none).
    pub border_crop_px: u32,
    /// Keep one pixel of each `decimation` × `decimation` block (1 = every pixel). The kept
    /// pixel is the block's first valid one in row-major order; labels are drawn back on the
    /// whole block. Default 6 (640×480 → at most 8 534 points), chosen for the 3 ms budget;
    /// 1 is the exact, no-downsampling configuration.
    pub decimation: u32,
    /// Voxel-grid downsampling edge, mm (0 = off): points of a voxel are replaced by their
    /// centroid, applied after decimation.
    pub voxel_mm: f64,
    /// Range-adaptive sampling ([`crate::cloud::adaptive_sampling`]): the decimation and ε follow
    /// the scene's median depth so that neighbouring points stay at most ε / `spacing_ratio`
    /// apart (0.3–3 m scenes), and frames larger than 640×480 keep about `max_points` points.
    /// Default on; off = the fixed `decimation` and `density.epsilon_mm` (the paper's form).
    pub range_adaptive: bool,
    /// Range-adaptive: ε over the largest allowed point spacing at the median depth. Default 2.5:
    /// a surface then has π·2.5² ≈ 20 points within ε facing the camera and ≈ 10 (DBSCAN's μ)
    /// at 60° from facing it (2 gave 12 and 6: the sides of boxes at 1 m broke up).
    pub spacing_ratio: f64,
    /// Range-adaptive: the point budget that sets the coarsest decimation of a large frame,
    /// ⌈√(W·H / max_points)⌉ when that exceeds `decimation`. Default 22000 (1280×720 gets
    /// decimation 7, 1920×1080 gets 10): on ClearGrasp 000000153-opaque the two touching bottles
    /// come apart (one cluster at decimation 6), and the 1280×720 frames meet the 3 ms median on
    /// one core. 18000 (decimation 8) or 8534 (640×480 at 6: decimation 11) are faster still but
    /// lose the only target of ClearGrasp 000000153-transparent.
    pub max_points: usize,
}

impl Default for CloudConfig {
    fn default() -> Self {
        Self {
            z_min_mm: 200.0,
            z_max_mm: 10000.0,
            border_crop_px: 0,
            decimation: 6,
            voxel_mm: 0.0,
            range_adaptive: true,
            spacing_ratio: 2.5,
            max_points: 22000,
        }
    }
}

/// Step 2 (eq. 4–5): the ε-neighbourhood.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DensityConfig {
    /// Neighbourhood radius ε, mm (eq. 4). Default 20 mm, Open3D's usual DBSCAN `eps = 0.02`.
    pub epsilon_mm: f64,
}

impl Default for DensityConfig {
    fn default() -> Self {
        Self { epsilon_mm: 20.0 }
    }
}

/// How PROSAC decides it has found "a plane model with sufficient support".
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopRule {
    /// Chum & Matas (2005): stop once the best model is non-random and maximal
    /// (probability of having missed a better one below `eta0`), or at `max_iterations`.
    ChumMatas,
    /// Always run `max_iterations` hypotheses (Open3D's `segment_plane` behaviour).
    MaxIterations,
}

/// Which sampling-set sizes n the Chum & Matas maximality criterion may use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NStar {
    /// n* = N: the bound holds for the plane with the largest support over the whole cloud, as
    /// the paper's π* ("the plane model with the maximum support") requires. Default: on
    /// tabletop frames the densest points lie on object faces, so the published rule stops on
    /// an object face after one or two hypotheses.
    Global,
    /// n* minimising k_n over all n (Chum & Matas 2005 as published); trusts the confidence
    /// order to rank the wanted plane's points first.
    MinOverN,
}

/// Step 3 (eq. 6–9): PROSAC plane fit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ProsacConfig {
    /// Initial sampling range m₀ (eq. 6): hypotheses are drawn from the top m(n) = min(N, m₀ + n)
    /// points by confidence. Default 2000 (about 1/4 of a default 640×480 cloud): the densest points of a tabletop frame are object faces and plane intersections, so the table must be within reach of the first samples.
    pub m0: usize,
    /// m₀ scaled to the cloud: the initial sampling range is max(`m0`, ⌈`m0_fraction` · N⌉)
    /// (0 = the fixed `m0`, the paper's form). Default 0.25: `m0` = 2000 was sized for the
    /// ~8.5k points of a decimated 640×480 frame (a quarter of them); with `cloud.decimation=1`
    /// (~300k points) or 1280×720 frames the 2000 densest points all lie on one object face and
    /// PROSAC never samples the table before `max_iterations`.
    pub m0_fraction: f64,
    /// Plane threshold τ of eq. 1 ("PROSAC threshold"), mm: a point supports a plane when its
    /// distance (eq. 9) is at most this. Default 10 mm (Open3D's `distance_threshold = 0.01`).
    pub tau_mm: f64,
    /// Hard cap on hypotheses. Default 1000 (Open3D's `num_iterations`).
    pub max_iterations: usize,
    /// Steps 2–3b (density, PROSAC, the support search) run on the points of every s-th
    /// decimation block row and column, s = ⌈√(N / `max_points`)⌉, of a cloud of N points; the
    /// plane's support and every later step use all N.
    /// Default 8534, the point count of a 640×480 frame at decimation 6: a frame the range rule
    /// samples more densely (objects at 1 m, 1280×720 frames, far scenes) fits its plane at the
    /// same cost. A cloud at decimation 1 (exact mode, scenes beyond ~2 m) is not subsampled:
    /// on the TUM desk frame (248k points) the search on a 1-in-36 subsample took the floor for
    /// the desk. 0 = every point (the paper's form).
    pub max_points: usize,
    /// Stopping rule; see [`StopRule`].
    pub stop_rule: StopRule,
    /// Sampling-set sizes allowed for n* in the maximality criterion; see [`NStar`].
    pub n_star: NStar,
    /// Maximality: accepted probability of having missed a better model (Chum & Matas η₀). 0.05.
    pub eta0: f64,
    /// Non-randomness: accepted probability that the support arose by chance (Chum & Matas ψ). 0.05.
    pub psi: f64,
    /// Probability that a point supports a random wrong plane (Chum & Matas β). 0.05.
    pub beta: f64,
    /// A plane needs at least this many supporting points, else the frame is `no_plane`. 500.
    pub min_support: usize,
    /// Least-squares refit of the best plane on its support, then support recomputed. Default on.
    pub refit: bool,
    /// Seed of the sampling RNG: same frame + same seed → same plane.
    pub seed: u64,
}

impl Default for ProsacConfig {
    fn default() -> Self {
        Self {
            m0: 2000,
            m0_fraction: 0.25,
            tau_mm: 10.0,
            max_iterations: 1000,
            max_points: 8534,
            stop_rule: StopRule::ChumMatas,
            n_star: NStar::Global,
            eta0: 0.05,
            psi: 0.05,
            beta: 0.05,
            min_support: 500,
            refit: true,
            seed: 0,
        }
    }
}

/// Which plane is the table (step 3b, [`crate::support`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlaneRule {
    /// The surface the objects stand on, among `plane.candidates` sequential PROSAC planes:
    /// horizontal (by the image's up or an IMU's), with something standing on it, nearest the
    /// camera. Default.
    Support,
    /// The paper's rule: the single PROSAC plane of maximum support π*.
    Largest,
}

/// Step 3b: choosing the support plane among several plane hypotheses ([`crate::support`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlaneConfig {
    /// See [`PlaneRule`]. Default `support`.
    pub rule: PlaneRule,
    /// Planes fitted in sequence, each by PROSAC on the points the earlier ones leave. Default 3
    /// (table, wall, floor).
    pub candidates: usize,
    /// Up in the image when no IMU gives gravity, `[x, y, 0]` in the camera frame (x right,
    /// y down; z is ignored): default `[0, -1, 0]`, the image's top (a camera held upright, at any
    /// pitch). A camera mounted rotated by 90° on the wrist gives `[1, 0, 0]` or `[-1, 0, 0]`.
    pub up: [f64; 3],
    /// Without an IMU, a support plane's normal points, in the image, within this angle of
    /// `up`, degrees. Default 45 (the camera's roll; a side wall is at ~90°).
    pub max_roll_deg: f64,
    /// With an IMU's up ([`crate::Detector::set_up_hint`]), a support plane's normal is within
    /// this angle of it, degrees. Default 30.
    pub max_tilt_deg: f64,
    /// Candidates with less support than this fraction of the largest horizontal one are not
    /// support planes (a box top, a book). Default 0.1.
    pub min_support_ratio: f64,
    /// Height band above a plane in which points count as standing on it, mm (and the height
    /// above the support beyond which a rejected plane is background). Default 300.
    pub stand_height_mm: f64,
    /// A plane holds objects when at least this many points stand on it. Default 30 (the
    /// smallest target's `target.min_cluster_points`, counted in the frame's own points).
    pub min_standing_points: usize,
    /// The support surface ([`crate::surface`]): the largest bend of the sensor's depth across
    /// the image that is taken out of the support plane, mm — points within it of the plane
    /// fit the bend, and the bend is clamped to it. Default 25 mm: a RealSense D435 bends a
    /// table by 3–15 mm across the image at 0.7–1 m (ClearGrasp D435 frames), and twice the
    /// plane band leaves room for the objects' feet to be told from it. 0 = the plane alone.
    pub max_bend_mm: f64,
}

impl Default for PlaneConfig {
    fn default() -> Self {
        Self {
            rule: PlaneRule::Support,
            candidates: 3,
            up: [0.0, -1.0, 0.0],
            max_roll_deg: 45.0,
            max_tilt_deg: 30.0,
            min_support_ratio: 0.1,
            stand_height_mm: 300.0,
            min_standing_points: 30,
            max_bend_mm: 25.0,
        }
    }
}

/// Step 4: the residual H_t = P \ π*.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ResidualConfig {
    /// Also drop points beyond the plane as seen from the camera (the floor under a table,
    /// the wall behind it). Default on.
    pub drop_far_side: bool,
}

impl Default for ResidualConfig {
    fn default() -> Self {
        Self {
            drop_far_side: true,
        }
    }
}

/// Step 5: DBSCAN (ε, μ).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DbscanConfig {
    /// DBSCAN radius, mm; `None` (default) uses the paper's single ε (`density.epsilon_mm`).
    pub epsilon_mm: Option<f64>,
    /// μ: a core point has at least μ points (itself included) within ε. Default 10
    /// (Open3D's usual `min_points = 10`).
    pub mu: usize,
    /// μ follows the depth of each point (not in the paper): a depth camera's points on a
    /// surface are z·d / f apart, so a surface beyond the depth the sampling was set for
    /// (ε = `cloud.spacing_ratio` spacings) has fewer than μ points within ε and is all noise
    /// (a bowl at the far end of a table seen from 1 m). Point i's minimum is
    /// μ_i = clamp(round(μ · (ε / (r · s_i))²), `mu_min`, μ), s_i its spacing, r =
    /// `cloud.spacing_ratio`: μ up to that depth, the same density of a surface beyond.
    /// Default on; off = μ for every point.
    pub range_adaptive_mu: bool,
    /// Smallest μ_i of `range_adaptive_mu`. Default 4.
    pub mu_min: usize,
}

impl Default for DbscanConfig {
    fn default() -> Self {
        Self {
            epsilon_mm: None,
            mu: 10,
            range_adaptive_mu: true,
            mu_min: 4,
        }
    }
}

/// Which cluster is the target (eq. 14).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TargetRule {
    /// argmin‖g_k‖₂: the centroid nearest the camera centre (eq. 14, Algorithm 1).
    Norm,
    /// argmin √(x² + y²): the centroid nearest the optical axis Z (the text around eq. 14).
    OpticalAxis,
}

/// What `target.min_cluster_points` counts (not in the paper, which has no minimum).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ClusterMeasure {
    /// Points at the configured `cloud.decimation`: when range-adaptive sampling picks another
    /// decimation d for a frame, each of its points stands for (d / `cloud.decimation`)² of
    /// them, so the smallest target keeps the same image area (30 × 6² = 1080 px by default)
    /// whatever the sampling. With voxels (`cloud.voxel_mm` > 0) a point is a voxel and counts
    /// once.
    Pixels,
    /// Points of the frame as sampled: the minimum area grows when the frame is sampled
    /// coarser and shrinks when finer.
    Points,
}

/// Step 6–7: scene graph and target.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TargetConfig {
    /// Target rule; see [`TargetRule`].
    pub rule: TargetRule,
    /// Clusters smaller than this are reported but never chosen as target (counted as
    /// `min_cluster_measure` says). Default 30.
    pub min_cluster_points: usize,
    /// How a cluster's size is counted against `min_cluster_points`; see [`ClusterMeasure`].
    /// Default `pixels`.
    pub min_cluster_measure: ClusterMeasure,
}

impl Default for TargetConfig {
    fn default() -> Self {
        Self {
            rule: TargetRule::Norm,
            min_cluster_points: 30,
            min_cluster_measure: ClusterMeasure::Pixels,
        }
    }
}

/// Step 5b: splitting clusters of touching or stacked objects along concave creases
/// ([`crate::separate`]; not in the paper).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SeparationConfig {
    /// Whether DBSCAN's clusters are split. Default on; off = the paper's clusters.
    pub enabled: bool,
    /// Smallest fold angle of a concave crease, degrees (0° = a straight line). Default 60°:
    /// the valley where a box stands on another is 90°, between two convex objects 60–120°; a
    /// bowl's inside folds ~30° over the 40 mm chord (and is merged back as a cavity), sensor
    /// noise on a flat face a few degrees.
    pub concavity_deg: f64,
    /// Half chord of the crease test, mm (the grid step is chosen per point from its depth).
    /// Default 20 mm, the DBSCAN ε.
    pub baseline_mm: f64,
    /// Depth noise at 0 m, mm; the crease's depth must exceed noise_mm · (1 + (z / 1 m)²).
    /// Default 1.5 mm (D415 and Kinect-class sensors at 0.5–1 m).
    pub noise_mm: f64,
    /// Fewest points of a segment that may become its own cluster; smaller pieces join a
    /// neighbour. Default 20.
    pub min_segment_points: usize,
    /// Widen every crease by one grid cell, closing the cut where a valley bends round a
    /// corner (a low box against a taller, wider one). Default off: on mOSD learn it raises
    /// instance recall 0.902 → 0.938 and leaves the synthetic sets as they are, but it cuts a
    /// mug into rim, body and handle (the PCL mug frame).
    pub dilate: bool,
    /// Occlusion bands (the second pass, [`crate::separate`] step 5): a point whose grid
    /// neighbours either side along a row, column or diagonal, one nearer and one farther, lie
    /// within this angle of its viewing ray is on a stereo camera's smoothed depth edge.
    /// Default 30°: `cloud.spacing_ratio` samples faces up to 60° from facing the camera, a
    /// steeper one is an edge. 0 = no occlusion bands.
    pub occlusion_deg: f64,
    /// Smallest depth jump across an occlusion band, mm: the points a crease chord away either
    /// side differ along the ray by at least this much. Default 20 mm, the default ε
    /// (`density.epsilon_mm`): a gap DBSCAN would have cut but for the smoothing.
    pub occlusion_jump_mm: f64,
    /// Foot band: points less than this height above the support plane, mm, where objects
    /// side by side touch. Default 15 mm (the plane's inliers reach `prosac.tau_mm` = 10 mm).
    /// 0 = no foot band.
    pub foot_mm: f64,
    /// A split the bands make stands only between parts of at least this area, mm² (each point
    /// counting its grid spacing squared; a mug's visible side is ~6000 mm², its handle
    /// ~1100 mm²), of which fewer than half the points are band points. Default 3000 mm².
    pub band_min_segment_mm2: f64,
    /// Step 5d ([`crate::stack`]): an object standing on another's top face (a horizontal
    /// face above `foot_mm`, the object rising from within its footprint) becomes a cluster
    /// of its own. Default on; off = the clusters of steps 1–5.
    pub stacks: bool,
}

impl Default for SeparationConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            concavity_deg: 60.0,
            baseline_mm: 20.0,
            noise_mm: 1.5,
            min_segment_points: 20,
            dilate: false,
            occlusion_deg: 30.0,
            occlusion_jump_mm: 20.0,
            foot_mm: 15.0,
            band_min_segment_mm2: 3000.0,
            stacks: true,
        }
    }
}

/// Whether step 5c uses the frame's colour (`color.mode`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ColorCue {
    /// Colour is not used: depth only, the paper's mode.
    #[default]
    Off,
    /// Clusters are split along colour-geometry boundaries ([`crate::color_split`]).
    Boundary,
}

impl ColorCue {
    /// Whether step 5c runs.
    pub fn is_on(self) -> bool {
        self != Self::Off
    }
}

/// Step 5c: colour as a cue for separation ([`crate::color_split`]; not in the paper). A
/// cluster is split where both its colour and its surface change: a concave fold too shallow for
/// the crease rule of [`SeparationConfig`] with a colour change across it. Needs a frame's
/// registered colour (`Detector::detect_with_color`); a depth-only frame is left as it is.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ColorConfig {
    /// Whether the step runs: `off` (default: depth only, the paper's mode) or `boundary`.
    pub mode: ColorCue,
    /// Smallest colour difference across a boundary, CIE L*a*b* units (ΔE*ab with lightness
    /// weighted by `lightness_weight`): the colours a chord away on either side, and the mean
    /// colours of the two parts, must differ by at least this much. 2.3 is a just noticeable
    /// difference; two objects of different colour differ by 15–60. Default 5: the colour test
    /// alone would pass on JPEG noise and print; the fold test (`concavity_deg`, and the chord
    /// passing in front of the point by more than the depth noise) is what keeps texture inside
    /// one object from cutting it.
    pub delta_e: f64,
    /// Weight of the lightness difference ΔL* in `delta_e` (1 = ΔE*ab). Default 0.5: shading
    /// and shadows change mostly lightness, an object's paint its hue and chroma (the CIE94
    /// weighting for textiles uses 1/2 too).
    pub lightness_weight: f64,
    /// Smallest concave fold at a boundary, degrees (0° = a straight line). Default 20°: the
    /// crease rule (`separation.concavity_deg`, 60°) misses the shallow valley where a canister
    /// stands on a can of almost its diameter; sensor noise on a flat face folds a few degrees.
    pub concavity_deg: f64,
    /// Half chord of the fold and colour tests, mm (the grid step chosen per point from its
    /// depth). Default 10 mm: a boundary's colours are sampled on either side, beyond the
    /// blur of the colour camera and its registration (a few pixels, 2–4 mm at 0.6 m).
    pub baseline_mm: f64,
    /// Smallest part a boundary may cut off, mm² (each point counting its grid spacing
    /// squared). Default 3000 mm², as `separation.band_min_segment_mm2`: a mug's visible side
    /// is ~6000 mm², a label or a patch of print smaller.
    pub min_part_mm2: f64,
    /// Neighbouring clusters (within the DBSCAN ε on the image grid) whose mean colours differ
    /// by less than this are merged first, CIE L*a*b* units as `delta_e`: a cut that geometry
    /// alone made where the colour does not change is not taken as a boundary between objects.
    /// 0 = no merging. Default 12.
    pub merge_delta_e: f64,
    /// Fewest neighbouring point pairs two clusters must share to be merged. Default 2.
    pub merge_min_contact: u32,
}

impl Default for ColorConfig {
    fn default() -> Self {
        Self {
            mode: ColorCue::Off,
            delta_e: 5.0,
            lightness_weight: 0.5,
            concavity_deg: 20.0,
            baseline_mm: 10.0,
            min_part_mm2: 3000.0,
            merge_delta_e: 12.0,
            merge_min_contact: 2,
        }
    }
}

impl ColorConfig {
    /// Checks every parameter of the section; the error names the field and the accepted range.
    pub fn validate(&self) -> Result<(), CoreError> {
        check(
            finite_pos(self.delta_e),
            "color.delta_e",
            "a finite colour difference > 0 (CIE L*a*b* units)",
            self.delta_e,
        )?;
        check(
            self.lightness_weight.is_finite() && (0.0..=1.0).contains(&self.lightness_weight),
            "color.lightness_weight",
            "a weight in [0, 1]",
            self.lightness_weight,
        )?;
        check(
            self.concavity_deg.is_finite()
                && self.concavity_deg > 0.0
                && self.concavity_deg < 180.0,
            "color.concavity_deg",
            "an angle in (0, 180) degrees",
            self.concavity_deg,
        )?;
        check(
            finite_pos(self.baseline_mm),
            "color.baseline_mm",
            "a finite value > 0",
            self.baseline_mm,
        )?;
        check(
            self.merge_delta_e.is_finite() && self.merge_delta_e >= 0.0,
            "color.merge_delta_e",
            "a finite colour difference >= 0 (0 = no merging)",
            self.merge_delta_e,
        )?;
        check(
            self.min_part_mm2.is_finite() && self.min_part_mm2 >= 0.0,
            "color.min_part_mm2",
            "a finite value >= 0",
            self.min_part_mm2,
        )
    }
}

/// Which distance of the target gates eq. 15.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ControlGate {
    /// z_o, the target's depth along the optical axis (eq. 15).
    Z,
    /// ‖c_G*‖₂, `distance_to_camera` of Algorithm 1.
    Norm,
}

/// Eq. 15: S_{t+1} = v if the target is nearer than τ, else 90 (stop).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ControlLawConfig {
    /// Trigger distance τ, mm, within the paper's (200, 10000). Default 400 mm (the paper's banana
    /// grasping distance).
    pub tau_mm: f64,
    /// Servo command v while closing (0–180, 90 = stop). Default 180 (full speed, closing).
    pub v: u8,
    /// Distance that gates the law; see [`ControlGate`].
    pub gate: ControlGate,
}

impl Default for ControlLawConfig {
    fn default() -> Self {
        Self {
            tau_mm: 400.0,
            v: 180,
            gate: ControlGate::Z,
        }
    }
}

/// Every parameter of Algorithm 1.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DetectConfig {
    /// Step 1, eq. 3.
    pub cloud: CloudConfig,
    /// Step 2, eq. 4–5.
    pub density: DensityConfig,
    /// Step 3, eq. 6–9.
    pub prosac: ProsacConfig,
    /// Step 3b: which plane is the table.
    pub plane: PlaneConfig,
    /// Step 4.
    pub residual: ResidualConfig,
    /// Step 5.
    pub dbscan: DbscanConfig,
    /// Step 5b: splitting touching and stacked objects.
    pub separation: SeparationConfig,
    /// Step 5c: colour as a cue for separation.
    pub color: ColorConfig,
    /// Steps 6–7, eq. 14.
    pub target: TargetConfig,
    /// Eq. 15.
    pub control: ControlLawConfig,
    /// Frames with fewer points than this after step 1 are `invalid_frame`. Default 1000.
    pub min_valid_points: usize,
}

fn check(
    ok: bool,
    field: &'static str,
    expected: &'static str,
    value: impl ToString,
) -> Result<(), CoreError> {
    if ok {
        Ok(())
    } else {
        Err(CoreError::InvalidConfig {
            field,
            expected,
            value: value.to_string(),
        })
    }
}

fn finite_pos(x: f64) -> bool {
    x.is_finite() && x > 0.0
}

fn prob(x: f64) -> bool {
    x.is_finite() && x > 0.0 && x < 1.0
}

impl DetectConfig {
    /// Parses a TOML document; missing fields keep their defaults. The result is validated.
    pub fn from_toml_str(text: &str) -> Result<Self, String> {
        let cfg: DetectConfig = toml_de(text)?;
        cfg.validate().map_err(|e| e.to_string())?;
        Ok(cfg)
    }

    /// Parses a TOML document (may be empty) and applies `overrides`, each `section.key=value`
    /// with a TOML value (`prosac.m0=500`, `target.rule="optical_axis"`, `dbscan.epsilon_mm=15`;
    /// a bare word such as `optical_axis` is taken as a string). The result is validated. An
    /// override's error reads "override `KEY=VALUE`: what is wrong".
    pub fn from_toml_with_overrides(text: &str, overrides: &[String]) -> Result<Self, String> {
        Self::from_toml_with_overrides_at(text, overrides).map_err(|e| match e.index {
            Some(i) => format!("override `{}`: {}", overrides[i], e.message),
            None => e.message,
        })
    }

    /// [`Self::from_toml_with_overrides`], saying which override (if any) is at fault, so that a
    /// caller can name the flag it came from.
    pub fn from_toml_with_overrides_at(
        text: &str,
        overrides: &[String],
    ) -> Result<Self, OverrideError> {
        let check = |t: toml::Table| -> Result<Self, String> {
            let cfg: Self = t.try_into().map_err(|e: toml::de::Error| one_line(&e))?;
            cfg.validate().map_err(|e| e.to_string())?;
            Ok(cfg)
        };
        let e = match check(merged_document(text, overrides)?) {
            Ok(cfg) => return Ok(cfg),
            Err(e) => e,
        };
        // Say which input is wrong: the text itself, or the first override that breaks it.
        let mut t = merged_document(text, &[])?;
        if let Err(message) = check(t.clone()) {
            return Err(OverrideError {
                index: None,
                message,
            });
        }
        for (i, o) in overrides.iter().enumerate() {
            let at = |message| OverrideError {
                index: Some(i),
                message,
            };
            apply_override(&mut t, o).map_err(at)?;
            check(t.clone()).map_err(at)?;
        }
        // Not reached: applying every override in order rebuilds the merged document.
        Err(OverrideError {
            index: None,
            message: e,
        })
    }

    /// The dotted keys (`prosac.tau_mm`, `min_valid_points`) that `text` and `overrides` give,
    /// merged as [`Self::from_toml_with_overrides`] merges them: what the user set, as opposed
    /// to the defaults.
    pub fn given_keys(text: &str, overrides: &[String]) -> Result<Vec<String>, OverrideError> {
        fn walk(prefix: &str, t: &toml::Table, out: &mut Vec<String>) {
            for (k, v) in t {
                let key = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                match v.as_table() {
                    Some(sub) => walk(&key, sub, out),
                    None => out.push(key),
                }
            }
        }
        let mut out = Vec::new();
        walk("", &merged_document(text, overrides)?, &mut out);
        Ok(out)
    }

    /// The named presets and what each is, for `--preset` help and errors.
    pub const PRESETS: [(&'static str, &'static str); 3] = [
        (
            "default",
            "the defaults (support plane, range-adaptive sampling, ...)",
        ),
        (
            "paper",
            "Algorithm 1 as written, without the departures the defaults make",
        ),
        (
            "exact",
            "the defaults without downsampling: every valid pixel is a point",
        ),
    ];

    /// The overrides (`section.key=value`, as `--set` takes them) that turn the defaults into
    /// preset `name`. `paper` is Algorithm 1 as the paper writes it: the single PROSAC plane of
    /// maximum support (`plane.rule = "largest"`), the fixed decimation and ε
    /// (`cloud.range_adaptive = false`), the fixed m₀ (`prosac.m0_fraction = 0`), no least-squares
    /// refit, no far-side drop, and no minimum sizes beyond what the algorithm itself needs (a
    /// plane of 3 points, a frame of 3 points, a target cluster of 1 point).
    pub fn preset_overrides(name: &str) -> Result<&'static [&'static str], String> {
        match name {
            "default" => Ok(&[]),
            "paper" => Ok(&[
                "plane.rule=\"largest\"",
                "cloud.range_adaptive=false",
                "prosac.m0_fraction=0",
                "prosac.max_points=0",
                "prosac.refit=false",
                "prosac.min_support=3",
                "residual.drop_far_side=false",
                "separation.enabled=false",
                "color.mode=\"off\"",
                "dbscan.range_adaptive_mu=false",
                "target.min_cluster_points=1",
                "target.min_cluster_measure=\"points\"",
                "min_valid_points=3",
                "plane.max_bend_mm=0",
            ]),
            "exact" => Ok(&["cloud.decimation=1"]),
            other => Err(format!(
                "unknown preset `{other}`; expected one of: {}",
                Self::PRESETS
                    .iter()
                    .map(|(n, _)| *n)
                    .collect::<Vec<_>>()
                    .join(", ")
            )),
        }
    }

    /// The DBSCAN radius in effect, mm.
    pub fn dbscan_epsilon_mm(&self) -> f64 {
        self.dbscan.epsilon_mm.unwrap_or(self.density.epsilon_mm)
    }

    /// Checks every parameter; the error names the field and the accepted range.
    pub fn validate(&self) -> Result<(), CoreError> {
        self.check_cloud()?;
        self.check_density_dbscan()?;
        self.check_separation()?;
        self.check_prosac()?;
        self.check_plane()?;
        self.check_control()?;
        self.color.validate()?;
        Ok(())
    }

    /// Checks `cloud.*`.
    fn check_cloud(&self) -> Result<(), CoreError> {
        let c = &self.cloud;
        check(
            finite_pos(c.z_min_mm),
            "cloud.z_min_mm",
            "a finite value > 0",
            c.z_min_mm,
        )?;
        check(
            c.z_max_mm.is_finite() && c.z_max_mm > c.z_min_mm,
            "cloud.z_max_mm",
            "a finite value > cloud.z_min_mm",
            c.z_max_mm,
        )?;
        check(
            c.decimation >= 1 && c.decimation <= 64,
            "cloud.decimation",
            "an integer in 1..=64",
            c.decimation,
        )?;
        check(
            c.voxel_mm.is_finite() && c.voxel_mm >= 0.0,
            "cloud.voxel_mm",
            "a finite value >= 0 (0 = off)",
            c.voxel_mm,
        )?;
        check(
            c.spacing_ratio.is_finite() && c.spacing_ratio >= 1.0 && c.spacing_ratio <= 10.0,
            "cloud.spacing_ratio",
            "a value in 1..=10",
            c.spacing_ratio,
        )?;
        check(
            c.max_points >= 100,
            "cloud.max_points",
            "an integer >= 100",
            c.max_points,
        )?;
        check(
            c.border_crop_px <= 4096,
            "cloud.border_crop_px",
            "at most 4096",
            c.border_crop_px,
        )?;
        Ok(())
    }

    /// Checks `density.*` and `dbscan.*`.
    fn check_density_dbscan(&self) -> Result<(), CoreError> {
        check(
            self.density.epsilon_mm.is_finite() && self.density.epsilon_mm >= 0.1,
            "density.epsilon_mm",
            "a finite value >= 0.1 (mm)",
            self.density.epsilon_mm,
        )?;
        if let Some(e) = self.dbscan.epsilon_mm {
            check(
                e.is_finite() && e >= 0.1,
                "dbscan.epsilon_mm",
                "a finite value >= 0.1 (mm)",
                e,
            )?;
        }
        check(
            self.dbscan.mu >= 1,
            "dbscan.mu",
            "an integer >= 1",
            self.dbscan.mu,
        )?;
        check(
            self.dbscan.mu_min >= 1 && self.dbscan.mu_min <= self.dbscan.mu.max(1),
            "dbscan.mu_min",
            "an integer in 1..=dbscan.mu",
            self.dbscan.mu_min,
        )?;
        Ok(())
    }

    /// Checks `separation.*`.
    fn check_separation(&self) -> Result<(), CoreError> {
        let sp = &self.separation;
        check(
            sp.concavity_deg.is_finite() && sp.concavity_deg > 0.0 && sp.concavity_deg < 180.0,
            "separation.concavity_deg",
            "an angle in (0, 180) degrees",
            sp.concavity_deg,
        )?;
        check(
            finite_pos(sp.baseline_mm),
            "separation.baseline_mm",
            "a finite value > 0",
            sp.baseline_mm,
        )?;
        check(
            sp.noise_mm.is_finite() && sp.noise_mm >= 0.0,
            "separation.noise_mm",
            "a finite value >= 0",
            sp.noise_mm,
        )?;
        check(
            sp.min_segment_points >= 1,
            "separation.min_segment_points",
            "an integer >= 1",
            sp.min_segment_points,
        )?;
        check(
            sp.occlusion_deg.is_finite() && (0.0..90.0).contains(&sp.occlusion_deg),
            "separation.occlusion_deg",
            "an angle in [0, 90) degrees (0 = off)",
            sp.occlusion_deg,
        )?;
        for (value, field) in [
            (sp.occlusion_jump_mm, "separation.occlusion_jump_mm"),
            (sp.foot_mm, "separation.foot_mm"),
            (sp.band_min_segment_mm2, "separation.band_min_segment_mm2"),
        ] {
            check(
                value.is_finite() && value >= 0.0,
                field,
                "a finite value >= 0",
                value,
            )?;
        }
        Ok(())
    }

    /// Checks `prosac.*`.
    fn check_prosac(&self) -> Result<(), CoreError> {
        let p = &self.prosac;
        check(p.m0 >= 3, "prosac.m0", "an integer >= 3", p.m0)?;
        check(
            p.m0_fraction.is_finite() && (0.0..=1.0).contains(&p.m0_fraction),
            "prosac.m0_fraction",
            "a fraction in [0, 1] (0 = the fixed prosac.m0)",
            p.m0_fraction,
        )?;
        check(
            finite_pos(p.tau_mm),
            "prosac.tau_mm",
            "a finite value > 0",
            p.tau_mm,
        )?;
        check(
            p.max_iterations >= 1,
            "prosac.max_iterations",
            "an integer >= 1",
            p.max_iterations,
        )?;
        check(
            prob(p.eta0),
            "prosac.eta0",
            "a probability in (0, 1)",
            p.eta0,
        )?;
        check(prob(p.psi), "prosac.psi", "a probability in (0, 1)", p.psi)?;
        check(
            prob(p.beta),
            "prosac.beta",
            "a probability in (0, 1)",
            p.beta,
        )?;
        check(
            p.min_support >= 3,
            "prosac.min_support",
            "an integer >= 3",
            p.min_support,
        )?;
        Ok(())
    }

    /// Checks `plane.*`.
    fn check_plane(&self) -> Result<(), CoreError> {
        let pl = &self.plane;
        check(
            (1..=8).contains(&pl.candidates),
            "plane.candidates",
            "an integer in 1..=8",
            pl.candidates,
        )?;
        check(
            crate::support::unit([pl.up[0], pl.up[1], 0.0]).is_some()
                && pl.up.iter().all(|c| c.is_finite()),
            "plane.up",
            "a finite vector [x, y, z] with (x, y) non-zero (the image's up, camera frame)",
            format!("{:?}", pl.up),
        )?;
        check(
            pl.max_roll_deg.is_finite() && pl.max_roll_deg > 0.0 && pl.max_roll_deg <= 90.0,
            "plane.max_roll_deg",
            "an angle in (0, 90] degrees",
            pl.max_roll_deg,
        )?;
        check(
            pl.max_tilt_deg.is_finite() && pl.max_tilt_deg > 0.0 && pl.max_tilt_deg <= 90.0,
            "plane.max_tilt_deg",
            "an angle in (0, 90] degrees",
            pl.max_tilt_deg,
        )?;
        check(
            pl.min_support_ratio.is_finite() && (0.0..=1.0).contains(&pl.min_support_ratio),
            "plane.min_support_ratio",
            "a fraction in [0, 1]",
            pl.min_support_ratio,
        )?;
        check(
            finite_pos(pl.stand_height_mm),
            "plane.stand_height_mm",
            "a finite value > 0 (mm)",
            pl.stand_height_mm,
        )?;
        check(
            pl.max_bend_mm.is_finite() && (0.0..=200.0).contains(&pl.max_bend_mm),
            "plane.max_bend_mm",
            "a value in 0..=200 mm (0 = the plane alone)",
            pl.max_bend_mm,
        )?;
        Ok(())
    }

    /// Checks `control.*` and `min_valid_points`.
    fn check_control(&self) -> Result<(), CoreError> {
        let l = &self.control;
        check(
            l.tau_mm.is_finite() && l.tau_mm >= 200.0 && l.tau_mm <= 10000.0,
            "control.tau_mm",
            "a value in the paper's range 200..=10000 mm",
            l.tau_mm,
        )?;
        check(l.v <= 180, "control.v", "a servo command in 0..=180", l.v)?;
        check(
            self.min_valid_points >= 3,
            "min_valid_points",
            "an integer >= 3",
            self.min_valid_points,
        )?;
        Ok(())
    }
}

impl Default for DetectConfig {
    fn default() -> Self {
        Self {
            cloud: CloudConfig::default(),
            density: DensityConfig::default(),
            prosac: ProsacConfig::default(),
            plane: PlaneConfig::default(),
            residual: ResidualConfig::default(),
            dbscan: DbscanConfig::default(),
            separation: SeparationConfig::default(),
            color: ColorConfig::default(),
            target: TargetConfig::default(),
            control: ControlLawConfig::default(),
            min_valid_points: 1000,
        }
    }
}

fn toml_de(text: &str) -> Result<DetectConfig, String> {
    toml::from_str(text).map_err(|e| e.to_string())
}

/// A TOML error on one line ("unknown field `x`, expected … in `prosac`").
fn one_line(e: &dyn std::fmt::Display) -> String {
    e.to_string()
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
}

/// Why a configuration text with overrides is refused.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OverrideError {
    /// The override at fault (index into the overrides), or `None`: the text itself, or the
    /// merged result (a parameter out of range, named in the message).
    pub index: Option<usize>,
    /// What is wrong.
    pub message: String,
}

/// `text` parsed, then `overrides` applied in order.
fn merged_document(text: &str, overrides: &[String]) -> Result<toml::Table, OverrideError> {
    // A syntax error in the text keeps toml's snippet with its caret.
    let mut doc: toml::Table = toml::from_str(text).map_err(|e| OverrideError {
        index: None,
        message: e.to_string(),
    })?;
    for (i, o) in overrides.iter().enumerate() {
        apply_override(&mut doc, o).map_err(|message| OverrideError {
            index: Some(i),
            message,
        })?;
    }
    Ok(doc)
}

/// Sets `key=value` (a dotted key; the value in TOML syntax, else taken as a string) in `doc`.
fn apply_override(doc: &mut toml::Table, o: &str) -> Result<(), String> {
    let (key, value) = o.split_once('=').ok_or_else(|| {
        "expected KEY=VALUE, e.g. prosac.tau_mm=8 or min_valid_points=500".to_string()
    })?;
    let value = value.trim();
    let parsed: toml::Value = toml::from_str::<toml::Table>(&format!("v = {value}"))
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(value.to_string()));
    let path: Vec<&str> = key.trim().split('.').collect();
    let mut table = doc;
    for part in &path[..path.len() - 1] {
        let entry = table
            .entry(part.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        table = entry
            .as_table_mut()
            .ok_or_else(|| format!("`{part}` is not a section"))?;
    }
    table.insert(path[path.len() - 1].to_string(), parsed);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_validate_and_toml_round_trips() {
        let d = DetectConfig::default();
        d.validate().unwrap();
        let text = toml::to_string(&d).unwrap();
        assert_eq!(DetectConfig::from_toml_str(&text).unwrap(), d);
        assert_eq!(DetectConfig::from_toml_str("").unwrap(), d);
    }

    #[test]
    fn bad_values_name_the_field() {
        let e = DetectConfig::from_toml_str("[prosac]\nm0 = 1\n").unwrap_err();
        assert!(e.contains("prosac.m0"), "{e}");
        let e = DetectConfig::from_toml_str("[control]\ntau_mm = 50.0\n").unwrap_err();
        assert!(e.contains("control.tau_mm") && e.contains("200"), "{e}");
        let e = DetectConfig::from_toml_str("[density]\nepsilon_mm = -1.0\n").unwrap_err();
        assert!(e.contains("density.epsilon_mm"), "{e}");
        let e = DetectConfig::from_toml_str("[prosac]\nbogus = 1\n").unwrap_err();
        assert!(e.contains("bogus"), "{e}");
        for (line, field) in [
            ("occlusion_deg = 90.0", "separation.occlusion_deg"),
            ("occlusion_jump_mm = -1.0", "separation.occlusion_jump_mm"),
            ("foot_mm = nan", "separation.foot_mm"),
            (
                "band_min_segment_mm2 = -5.0",
                "separation.band_min_segment_mm2",
            ),
        ] {
            let e = DetectConfig::from_toml_str(&format!("[separation]\n{line}\n")).unwrap_err();
            assert!(e.contains(field), "{line}: {e}");
        }
    }

    #[test]
    fn the_paper_preset_is_algorithm_1_as_written() {
        let o: Vec<String> = DetectConfig::preset_overrides("paper")
            .unwrap()
            .iter()
            .map(|s| s.to_string())
            .collect();
        let c = DetectConfig::from_toml_with_overrides("", &o).unwrap();
        assert_eq!(c.plane.rule, PlaneRule::Largest);
        assert!(!c.cloud.range_adaptive && !c.prosac.refit && !c.residual.drop_far_side);
        assert_eq!(c.prosac.m0_fraction, 0.0);
        assert_eq!(c.prosac.m0, 2000);
        assert_eq!(
            (
                c.prosac.min_support,
                c.target.min_cluster_points,
                c.min_valid_points
            ),
            (3, 1, 3)
        );
        assert_eq!(c.target.min_cluster_measure, ClusterMeasure::Points);
        assert!(DetectConfig::preset_overrides("default")
            .unwrap()
            .is_empty());
        let e = DetectConfig::preset_overrides("papr").unwrap_err();
        assert!(e.contains("papr") && e.contains("paper"), "{e}");
    }

    #[test]
    fn overrides_apply() {
        let c = DetectConfig::from_toml_with_overrides(
            "[prosac]\nm0 = 300\n",
            &[
                "prosac.tau_mm=7.5".into(),
                "target.rule=optical_axis".into(),
                "cloud.decimation=2".into(),
            ],
        )
        .unwrap();
        assert_eq!(c.prosac.m0, 300);
        assert_eq!(c.prosac.tau_mm, 7.5);
        assert_eq!(c.target.rule, TargetRule::OpticalAxis);
        assert_eq!(c.cloud.decimation, 2);
        assert!(DetectConfig::from_toml_with_overrides("", &["nokey".into()]).is_err());
        assert!(DetectConfig::from_toml_with_overrides("", &["prosac.m0=0".into()]).is_err());
        // A wrong override is named, on one line; a wrong file is not blamed on an override.
        let e = DetectConfig::from_toml_with_overrides(
            "[prosac]\nm0 = 300\n",
            &["cloud.decimation=2".into(), "prosac.tau_m=3".into()],
        )
        .unwrap_err();
        assert!(
            e.starts_with("override `prosac.tau_m=3`: unknown field `tau_m`") && !e.contains('\n'),
            "{e}"
        );
        let e = DetectConfig::from_toml_with_overrides(
            "[prosac]\nmo = 3\n",
            &["cloud.decimation=2".into()],
        )
        .unwrap_err();
        assert!(e.starts_with("unknown field `mo`"), "{e}");
        let e = DetectConfig::from_toml_with_overrides("", &["prosac.tau_mm".into()]).unwrap_err();
        assert!(e.contains("expected KEY=VALUE"), "{e}");
        // A value out of range is blamed on the override that gave it, not on the file.
        let e = DetectConfig::from_toml_with_overrides_at(
            "[prosac]\nm0 = 300\n",
            &["cloud.decimation=2".into(), "prosac.tau_mm=-1".into()],
        )
        .unwrap_err();
        assert_eq!(e.index, Some(1), "{e:?}");
        assert!(e.message.contains("prosac.tau_mm"), "{e:?}");
        // The keys the user gave, merged, inline tables included.
        let mut k = DetectConfig::given_keys(
            "min_valid_points = 500\n[prosac]\nm0 = 300\n",
            &["control={tau_mm=330}".into(), "prosac.seed=2".into()],
        )
        .unwrap();
        k.sort();
        assert_eq!(
            k,
            [
                "control.tau_mm",
                "min_valid_points",
                "prosac.m0",
                "prosac.seed"
            ]
        );
    }
}
