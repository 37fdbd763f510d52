//! Step 7: the target (eq. 14) and the control state S_{t+1} (eq. 15).

use crate::config::{ControlGate, ControlLawConfig, TargetConfig, TargetRule};
use crate::scene::{Cluster, Target};

/// The servo command that keeps the motor stationary (eq. 15).
pub const STOP: u8 = 90;

/// Whether `cluster` has at least `min_points` points, each counting `point_weight` (see
/// [`crate::Detection::point_weight`]).
pub fn has_size(cluster: &Cluster, min_points: usize, point_weight: f64) -> bool {
    cluster.points >= min_points_at(min_points, point_weight)
}

/// `min_points` in the points of a frame whose points each count `point_weight`:
/// ⌈min_points / point_weight⌉, the fewest that [`has_size`] accepts.
pub fn min_points_at(min_points: usize, point_weight: f64) -> usize {
    // The tolerance keeps exact quotients (30 / 0.25 = 120) from rounding up.
    (min_points as f64 / point_weight - 1e-9).ceil().max(0.0) as usize
}

/// Eq. 14: the node of G_t chosen as target, among clusters with at least
/// `min_cluster_points` points: argmin‖g_k‖₂ ([`TargetRule::Norm`]) or argmin √(x² + y²)
/// ([`TargetRule::OpticalAxis`]). Ties go to the lower cluster id.
pub fn select_target(clusters: &[Cluster], cfg: &TargetConfig) -> Option<Target> {
    select_target_weighted(clusters, cfg, 1.0)
}

/// [`select_target`] with each point counting `point_weight` against `min_cluster_points`
/// (see [`crate::config::ClusterMeasure`]).
pub fn select_target_weighted(
    clusters: &[Cluster],
    cfg: &TargetConfig,
    point_weight: f64,
) -> Option<Target> {
    let key = |c: &Cluster| {
        let [x, y, z] = c.centroid_mm;
        match cfg.rule {
            TargetRule::Norm => (x * x + y * y + z * z).sqrt(),
            TargetRule::OpticalAxis => (x * x + y * y).sqrt(),
        }
    };
    let best = clusters
        .iter()
        .filter(|c| has_size(c, cfg.min_cluster_points, point_weight))
        .min_by(|a, b| key(a).total_cmp(&key(b)).then(a.id.cmp(&b.id)))?;
    let [x, y, z] = best.centroid_mm;
    Some(Target {
        id: best.id,
        centroid_mm: best.centroid_mm,
        distance_mm: (x * x + y * y + z * z).sqrt(),
        z_mm: z,
        axis_distance_mm: (x * x + y * y).sqrt(),
    })
}

/// Eq. 15 with Algorithm 1's motor_state gating: S_{t+1} = v when motor_state is on and the
/// target's gating distance (z_o, or ‖c‖₂ — see [`ControlGate`]) is below τ; otherwise 90.
pub fn control_state(target: Option<&Target>, cfg: &ControlLawConfig, motor_state: bool) -> u8 {
    let Some(t) = target else {
        return STOP;
    };
    let d = match cfg.gate {
        ControlGate::Z => t.z_mm,
        ControlGate::Norm => t.distance_mm,
    };
    if motor_state && d < cfg.tau_mm {
        cfg.v
    } else {
        STOP
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cluster(id: u32, points: usize, c: [f64; 3]) -> Cluster {
        Cluster {
            id,
            points,
            centroid_mm: c,
            axes: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            eigenvalues_mm2: [1.0; 3],
            extent_mm: [1.0; 3],
            bbox_px: [0; 4],
            near_mm: 0.0,
        }
    }

    #[test]
    fn rules_and_min_size() {
        let cs = vec![
            cluster(0, 100, [300.0, 0.0, 500.0]), // ‖‖ 583, axis 300
            cluster(1, 100, [0.0, 10.0, 700.0]),  // ‖‖ 700, axis 10
            cluster(2, 5, [0.0, 0.0, 250.0]),     // too small
        ];
        let mut cfg = TargetConfig::default();
        let t = select_target(&cs, &cfg).unwrap();
        assert_eq!(t.id, 0);
        assert!((t.distance_mm - (300f64.powi(2) + 500f64.powi(2)).sqrt()).abs() < 1e-9);
        assert_eq!(t.z_mm, 500.0);
        cfg.rule = TargetRule::OpticalAxis;
        assert_eq!(select_target(&cs, &cfg).unwrap().id, 1);
        cfg.min_cluster_points = 1000;
        assert_eq!(select_target(&cs, &cfg), None);
    }

    #[test]
    fn each_point_counts_its_weight() {
        // Decimation 5 for a configured 6: a point stands for 25/36 of one; 30 points need 44.
        let w = 25.0 / 36.0;
        let cs = vec![
            cluster(0, 43, [0.0, 0.0, 400.0]),
            cluster(1, 44, [0.0, 0.0, 500.0]),
        ];
        let cfg = TargetConfig::default();
        assert_eq!(select_target(&cs, &cfg).unwrap().id, 0);
        assert_eq!(select_target_weighted(&cs, &cfg, w).unwrap().id, 1);
        // Decimation 3: exactly 120 points are enough, 119 are not.
        assert!(has_size(&cluster(0, 120, [0.0; 3]), 30, 0.25));
        assert!(!has_size(&cluster(0, 119, [0.0; 3]), 30, 0.25));
        // Against exact integer arithmetic (n · d² ≥ m · 6²) for every decimation and minimum.
        for d in 1..=19usize {
            let w = (d as f64 / 6.0).powi(2);
            for m in 1..=300usize {
                let exact = (m * 36).div_ceil(d * d);
                assert_eq!(min_points_at(m, w), exact, "d {d}, m {m}");
            }
        }
        // Decimation 7 for 1280 × 720: 23 points are enough.
        assert!(has_size(&cluster(0, 23, [0.0; 3]), 30, 49.0 / 36.0));
        assert!(!has_size(&cluster(0, 22, [0.0; 3]), 30, 49.0 / 36.0));
    }

    #[test]
    fn eq15_gates_on_z_or_norm() {
        let t = Target {
            id: 0,
            centroid_mm: [300.0, 0.0, 350.0],
            distance_mm: 461.0,
            z_mm: 350.0,
            axis_distance_mm: 300.0,
        };
        let mut cfg = ControlLawConfig::default(); // τ = 400, gate z
        assert_eq!(control_state(Some(&t), &cfg, true), cfg.v);
        assert_eq!(control_state(Some(&t), &cfg, false), STOP);
        assert_eq!(control_state(None, &cfg, true), STOP);
        cfg.gate = ControlGate::Norm;
        assert_eq!(control_state(Some(&t), &cfg, true), STOP);
        // z = τ exactly: eq. 15 says 90 when z ≥ τ.
        cfg.gate = ControlGate::Z;
        cfg.tau_mm = 350.0;
        assert_eq!(control_state(Some(&t), &cfg, true), STOP);
    }
}
