//! The ground-truth target of a frame: the paper's rule (eq. 14) applied to the true
//! segmentation, among the objects the detector could pick.
//!
//! Each object is a [`Candidate`]: its pixel count and its centroid c in the camera frame. The
//! target is the candidate with the smallest ‖c‖₂ among those with at least `min_px` pixels
//! (ties: the lower object index) — [`pick_target`]. `min_px` follows the detector configuration
//! being scored (`exograsp_sim::min_target_px`: `target.min_cluster_points × cloud.decimation²`,
//! the fewest pixels that can give a cluster the detector may choose), so the truth asks "which
//! object would eq. 14 pick on a perfect segmentation, among those this detector can pick".
//! [`pick_target`] also implements the alternative the paper's text describes ("closest to the
//! camera optical axis", `target.rule = "optical_axis"` in the detector): the smallest
//! √(x² + y²).
//!
//! Candidates come from the simulator's ground-truth JSON (`visible_px` and the noise-free
//! `visible_centroid_mm`) or, without one (real sets such as mOSD), from the labels: scored pixels
//! back-projected with the intrinsics (eq. 3: x = (u − c_x) z / f_x, y = (v − c_y) z / f_y) from
//! their measured depth ([`label_candidates`]).

use exograsp_core::config::TargetRule;
use exograsp_core::{DepthImage, Intrinsics};

use crate::convention::{TruthImage, CODE_OBJECT0};

/// Centroid (mm, camera frame) of each object's scored pixels; `None` for objects without any.
/// `depth` must be the frame the truth was built from.
pub fn object_centroids_mm(
    truth: &TruthImage,
    depth: &DepthImage,
    intrinsics: &Intrinsics,
) -> Vec<Option<[f64; 3]>> {
    let n = truth.objects();
    let mut sum = vec![[0.0f64; 3]; n];
    let mut count = vec![0usize; n];
    let w = truth.width as usize;
    let mm_per_unit = depth.depth_unit_m * 1000.0;
    for (i, (&c, &d)) in truth.codes.iter().zip(&depth.data).enumerate() {
        if c < CODE_OBJECT0 || d == 0 {
            continue;
        }
        let j = usize::from(c - CODE_OBJECT0);
        let z = f64::from(d) * mm_per_unit;
        let u = (i % w) as f64;
        let v = (i / w) as f64;
        sum[j][0] += (u - intrinsics.cx) * z / intrinsics.fx;
        sum[j][1] += (v - intrinsics.cy) * z / intrinsics.fy;
        sum[j][2] += z;
        count[j] += 1;
    }
    sum.iter()
        .zip(&count)
        .map(|(s, &c)| (c > 0).then(|| [s[0] / c as f64, s[1] / c as f64, s[2] / c as f64]))
        .collect()
}

/// Per object: how many of the cloud's points (their pixel indices, `PointCloud::pixel`) lie on
/// its true pixels.
pub fn cloud_points_per_object(truth: &TruthImage, pixels: &[u32]) -> Vec<usize> {
    let mut n = vec![0usize; truth.objects()];
    for &p in pixels {
        let Some(&c) = truth.codes.get(p as usize) else {
            continue;
        };
        if c >= CODE_OBJECT0 {
            if let Some(k) = n.get_mut(usize::from(c - CODE_OBJECT0)) {
                *k += 1;
            }
        }
    }
    n
}

/// One possible true target: an object's pixel count and centroid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Candidate {
    /// Pixels of the object (the simulator's noise-free `visible_px`, else its scored pixels).
    pub px: usize,
    /// Centroid of those pixels' 3-D points, camera frame, mm (`None`: no pixel).
    pub centroid_mm: Option<[f64; 3]>,
}

/// Candidates from the labels: each object's scored pixels and the centroid of their
/// back-projected measured depth.
pub fn label_candidates(
    truth: &TruthImage,
    depth: &DepthImage,
    intrinsics: &Intrinsics,
) -> Vec<Candidate> {
    object_centroids_mm(truth, depth, intrinsics)
        .into_iter()
        .zip(&truth.object_px)
        .map(|(centroid_mm, &px)| Candidate { px, centroid_mm })
        .collect()
}

/// The distance `rule` minimises for a centroid `c` (mm): ‖c‖₂ (eq. 14) or √(x² + y²).
pub fn rule_distance_mm(c: [f64; 3], rule: TargetRule) -> f64 {
    match rule {
        TargetRule::Norm => (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt(),
        TargetRule::OpticalAxis => c[0].hypot(c[1]),
    }
}

/// The true target by `rule` (see the module documentation): [`TargetRule::Norm`] minimises
/// ‖c‖₂ (eq. 14), [`TargetRule::OpticalAxis`] minimises √(x² + y²), over candidates with at least
/// `min_px` pixels (at least 1). Returns the candidate's index.
pub fn pick_target(candidates: &[Candidate], rule: TargetRule, min_px: usize) -> Option<usize> {
    let key = |c: [f64; 3]| rule_distance_mm(c, rule);
    candidates
        .iter()
        .enumerate()
        .filter(|(_, c)| c.px >= min_px.max(1))
        .filter_map(|(j, c)| c.centroid_mm.map(|m| (j, key(m))))
        .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)))
        .map(|(j, _)| j)
}

/// Eq. 14 on the true segmentation from the labels alone: index of the object with the nearest
/// visible centroid among those with at least `min_object_px` scored pixels.
pub fn true_target_eq14(
    truth: &TruthImage,
    depth: &DepthImage,
    intrinsics: &Intrinsics,
    min_object_px: usize,
) -> Option<usize> {
    true_target(truth, depth, intrinsics, min_object_px, TargetRule::Norm)
}

/// The true target by `rule` from the labels alone ([`label_candidates`], [`pick_target`]).
pub fn true_target(
    truth: &TruthImage,
    depth: &DepthImage,
    intrinsics: &Intrinsics,
    min_object_px: usize,
    rule: TargetRule,
) -> Option<usize> {
    pick_target(
        &label_candidates(truth, depth, intrinsics),
        rule,
        min_object_px,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::convention::LabelConvention;

    fn intr(w: u32, h: u32) -> Intrinsics {
        Intrinsics {
            width: w,
            height: h,
            fx: 100.0,
            fy: 100.0,
            cx: (w as f64 - 1.0) / 2.0,
            cy: (h as f64 - 1.0) / 2.0,
        }
    }

    #[test]
    fn nearest_centroid_wins_and_small_objects_are_skipped() {
        // Row of 8: object 2 (labels 20) far at 900 mm, object 3 near at 500 mm but 1 px only,
        // object 4 at 600 mm with 3 px.
        let labels = [20, 20, 20, 1, 30, 40, 40, 40];
        let d = [900, 900, 900, 800, 500, 600, 600, 600];
        let depth = DepthImage::new(8, 1, 0.001, d.to_vec()).unwrap();
        let t =
            TruthImage::from_labels(8, 1, &labels, &d, LabelConvention::Mosd, &[], "x").unwrap();
        assert_eq!(true_target_eq14(&t, &depth, &intr(8, 1), 1), Some(1));
        assert_eq!(true_target_eq14(&t, &depth, &intr(8, 1), 2), Some(2));
        assert_eq!(true_target_eq14(&t, &depth, &intr(8, 1), 4), None);
        let c = object_centroids_mm(&t, &depth, &intr(8, 1));
        // Object 4: pixels u = 5, 6, 7, cx = 3.5, z = 600 → x = 9, 15, 21 mm, mean 15 mm.
        let c4 = c[2].unwrap();
        assert!((c4[0] - 15.0).abs() < 1e-9, "{c4:?}");
        assert!((c4[2] - 600.0).abs() < 1e-9);
    }

    #[test]
    fn off_axis_object_can_lose_to_a_deeper_central_one() {
        // ‖c‖₂, not z: an object at z = 500 mm but 1000 mm off-axis is farther than one at 700 mm
        // on the axis.
        let w = 201;
        let mut labels = vec![1u16; w];
        let mut d = vec![800u16; w];
        labels[100] = 10; // on the axis
        d[100] = 700;
        labels[0] = 11; // u = 0 → x = −100·z/100 = −z
        d[0] = 500;
        let depth = DepthImage::new(w as u32, 1, 0.001, d.clone()).unwrap();
        let t = TruthImage::from_labels(w as u32, 1, &labels, &d, LabelConvention::Sim, &[], "x")
            .unwrap();
        assert_eq!(true_target_eq14(&t, &depth, &intr(w as u32, 1), 1), Some(0));
        // By the optical-axis rule the centred one wins too; move it off-axis and the rules part.
        let opt = |t: &TruthImage, d: &DepthImage| {
            true_target(t, d, &intr(w as u32, 1), 1, TargetRule::OpticalAxis)
        };
        assert_eq!(opt(&t, &depth), Some(0));
        let mut labels2 = vec![1u16; w];
        let mut d2 = vec![800u16; w];
        labels2[150] = 10; // 50 px off-axis at 300 mm: ‖c‖ ≈ 304 mm, axis distance 150 mm
        d2[150] = 300;
        labels2[101] = 11; // 1 px off-axis at 700 mm: ‖c‖ ≈ 700 mm, axis distance 7 mm
        d2[101] = 700;
        let depth2 = DepthImage::new(w as u32, 1, 0.001, d2.clone()).unwrap();
        let t2 =
            TruthImage::from_labels(w as u32, 1, &labels2, &d2, LabelConvention::Sim, &[], "x")
                .unwrap();
        assert_eq!(
            true_target_eq14(&t2, &depth2, &intr(w as u32, 1), 1),
            Some(0)
        );
        assert_eq!(opt(&t2, &depth2), Some(1));
    }
}
