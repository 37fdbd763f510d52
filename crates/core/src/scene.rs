//! Results of Algorithm 1: plane, clusters with their PCA (step 6), the scene graph G_t and the
//! target (eq. 14).

use serde::{Deserialize, Serialize};

/// A plane n·p + d = 0 in camera coordinates (mm) with unit normal `n` oriented towards the
/// camera (so the camera centre has signed distance `d_mm` ≥ 0).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Plane {
    /// Unit normal (A, B, C)/‖(A, B, C)‖ of eq. 7, pointing to the camera side.
    pub normal: [f64; 3],
    /// Offset D/‖(A, B, C)‖, mm.
    pub d_mm: f64,
}

impl Plane {
    /// Signed distance of `p` (mm) to the plane, positive on the camera side (eq. 9 without |·|).
    #[inline]
    pub fn signed_distance_mm(&self, p: [f64; 3]) -> f64 {
        self.normal[0] * p[0] + self.normal[1] * p[1] + self.normal[2] * p[2] + self.d_mm
    }

    /// Angle between two planes' normals, degrees (orientation-insensitive).
    pub fn angle_deg(&self, other: &Plane) -> f64 {
        let c = (self.normal[0] * other.normal[0]
            + self.normal[1] * other.normal[1]
            + self.normal[2] * other.normal[2])
            .abs()
            .min(1.0);
        c.acos().to_degrees()
    }
}

/// The table found by PROSAC (step 3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlaneFit {
    /// π*.
    pub plane: Plane,
    /// Its support I (points within `prosac.tau_mm`).
    pub inliers: usize,
    /// Hypotheses drawn.
    pub iterations: usize,
}

/// One DBSCAN cluster with its PCA (step 6): a node g_k of G_t.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Cluster {
    /// Cluster id k (0-based, ordered by each cluster's first point in image row-major order).
    pub id: u32,
    /// Number of points.
    pub points: usize,
    /// PCA centroid (mean), mm, camera frame.
    pub centroid_mm: [f64; 3],
    /// Principal axes, unit vectors, largest variance first.
    pub axes: [[f64; 3]; 3],
    /// Covariance eigenvalues, mm², matching `axes`.
    pub eigenvalues_mm2: [f64; 3],
    /// Extent along each principal axis (max − min of the projections), mm.
    pub extent_mm: [f64; 3],
    /// Pixel bounding box `[u_min, v_min, u_max, v_max]`, inclusive.
    pub bbox_px: [u32; 4],
}

/// An edge of the scene graph G_t: the distance between two cluster centroids.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Edge {
    /// Cluster id of one end.
    pub a: u32,
    /// Cluster id of the other end (`b > a`).
    pub b: u32,
    /// ‖g_a − g_b‖₂, mm.
    pub distance_mm: f64,
}

/// The chosen target (eq. 14).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Target {
    /// Cluster id.
    pub id: u32,
    /// Its centroid (x_o, y_o, z_o), mm.
    pub centroid_mm: [f64; 3],
    /// ‖g‖₂, mm (Algorithm 1's `distance_to_camera`).
    pub distance_mm: f64,
    /// z_o, mm (eq. 15).
    pub z_mm: f64,
    /// √(x² + y²), distance to the optical axis, mm.
    pub axis_distance_mm: f64,
}

/// Outcome of a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// A plane and at least one target-eligible cluster.
    Ok,
    /// No plane with enough support.
    NoPlane,
    /// A plane but no cluster eligible as target.
    NoObjects,
    /// Too few valid points to work with.
    InvalidFrame,
}

/// Wall time of each stage, ms, as measured by the caller's clock.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct StageTimes {
    /// Step 1: back-projection, cropping, downsampling.
    pub cloud: f64,
    /// Step 2: densities and sorting.
    pub density: f64,
    /// Step 3: PROSAC and refit.
    pub prosac: f64,
    /// Step 4: residual.
    pub residual: f64,
    /// Step 5: DBSCAN.
    pub dbscan: f64,
    /// Steps 6–7: PCA, graph, target, control law.
    pub scene: f64,
    /// All of the above.
    pub total: f64,
}

/// Everything Algorithm 1 says about one frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Detection {
    /// Outcome.
    pub status: Status,
    /// Why the status is not `ok`, in words.
    pub reason: Option<String>,
    /// Points after step 1 (N).
    pub points: usize,
    /// π*, if found.
    pub plane: Option<PlaneFit>,
    /// Clusters (nodes of G_t).
    pub clusters: Vec<Cluster>,
    /// Pairwise centroid distances (edges of G_t).
    pub edges: Vec<Edge>,
    /// Target of eq. 14, if any.
    pub target: Option<Target>,
    /// S_{t+1} of eq. 15 (90 = stop, or v), with motor_state = true.
    pub control_state: u8,
    /// Per-stage wall time.
    pub timing_ms: StageTimes,
    /// What one point of this frame counts for in the cluster size thresholds
    /// (`target.min_cluster_points`, the tracker's): (d / `cloud.decimation`)² with
    /// `target.min_cluster_measure = "pixels"` and range-adaptive decimation d, else 1.
    #[serde(default = "one")]
    pub point_weight: f64,
}

fn one() -> f64 {
    1.0
}

impl Detection {
    /// Whether `cluster` is at least `min_points` in size, each of its points counting
    /// [`Detection::point_weight`].
    pub fn has_size(&self, cluster: &Cluster, min_points: usize) -> bool {
        crate::target::has_size(cluster, min_points, self.point_weight)
    }
}
