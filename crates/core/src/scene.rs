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
    /// Depth of the cluster's near surface along the optical axis (the direction a wrist
    /// camera's hand approaches in): the [`NEAR_SURFACE_QUANTILE`] nearest-rank percentile of
    /// its points' z, mm (0 = not measured: [`Cluster::near_surface_mm`] then estimates it from
    /// the centroid and the extent). Never below the nearest depth the cloud keeps
    /// (`cloud.z_min_mm`): a surface nearer than that is cut off.
    #[serde(default)]
    pub near_mm: f64,
}

/// Percentile of the points' depths that [`Cluster::near_mm`] reports: the nearest points of
/// the visible surface, robust to a few flying pixels and noisy points (up to 5 % of them).
pub const NEAR_SURFACE_QUANTILE: f64 = 0.05;

impl Cluster {
    /// Depth of the near surface along the optical axis, mm: [`Cluster::near_mm`] when
    /// measured, else the centroid's z less half the cluster's extent along the axis (the
    /// half-depth of its PCA box), never below 0.
    pub fn near_surface_mm(&self) -> f64 {
        if self.near_mm.is_finite() && self.near_mm > 0.0 {
            return self.near_mm;
        }
        let z = self.centroid_mm[2];
        if !z.is_finite() {
            return 0.0;
        }
        let half: f64 = (0..3)
            .map(|k| 0.5 * self.extent_mm[k] * self.axes[k][2].abs())
            .sum();
        (z - half).max(0.0)
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    fn cluster(centroid_mm: [f64; 3], near_mm: f64) -> Cluster {
        Cluster {
            id: 0,
            points: 100,
            centroid_mm,
            axes: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            eigenvalues_mm2: [1.0; 3],
            extent_mm: [100.0, 60.0, 40.0],
            bbox_px: [0; 4],
            near_mm,
        }
    }

    #[test]
    fn near_surface_is_measured_or_the_centroid_less_half_the_extent_along_the_axis() {
        assert_eq!(cluster([0.0, 0.0, 500.0], 470.0).near_surface_mm(), 470.0);
        // The optical axis is the box's third axis: 500 − 40/2, wherever the centroid.
        assert!((cluster([0.0, 0.0, 500.0], 0.0).near_surface_mm() - 480.0).abs() < 1e-9);
        assert!((cluster([200.0, 0.0, 500.0], f64::NAN).near_surface_mm() - 480.0).abs() < 1e-9);
        // The box turned 45° about y: ½·(100 + 40)·cos 45°.
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let mut c = cluster([0.0, 0.0, 300.0], 0.0);
        c.axes = [[h, 0.0, h], [0.0, 1.0, 0.0], [-h, 0.0, h]];
        assert!((c.near_surface_mm() - (300.0 - 0.5 * 140.0 * h)).abs() < 1e-9);
        assert_eq!(cluster([0.0, 0.0, 10.0], 0.0).near_surface_mm(), 0.0);
    }
}
