//! Snapshot of a small label overlay: the rendering is deterministic, and any change to how an
//! overlay looks shows up here. Regenerate after an intended change with
//! `EXOGRASP_UPDATE_SNAPSHOTS=1 cargo test -p exograsp-viz --test overlay_snapshot` and look
//! at the new PNG before committing it.
#![allow(clippy::unwrap_used)] // A test: a failed unwrap is a failed test, with its place.

use exograsp_core::{
    Cluster, DepthImage, Detection, Edge, Intrinsics, Plane, PlaneFit, StageTimes, Status, Target,
};
use exograsp_viz::{render_overlay, OverlayInfo, OverlayStyle, RgbImage};

const SNAPSHOT: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/snapshots/overlay_96x72.png"
);

/// A 96×72 frame: a tilted table, two boxes (ids 0 and 1) with known labels, a hole, noise.
fn scene() -> (DepthImage, Intrinsics, Vec<u16>, Detection) {
    let (w, h) = (96u32, 72u32);
    let k = Intrinsics {
        width: w,
        height: h,
        fx: 90.0,
        fy: 90.0,
        cx: 47.5,
        cy: 35.5,
    };
    let mut depth = vec![0u16; (w * h) as usize];
    let mut labels = vec![0u16; (w * h) as usize];
    for v in 0..h {
        for u in 0..w {
            let i = (v * w + u) as usize;
            // Table: farther at the top of the image.
            depth[i] = 900 - 3 * v as u16;
            labels[i] = 1;
            if (20..40).contains(&u) && (30..50).contains(&v) {
                depth[i] -= 80;
                labels[i] = 3;
            }
            if (58..80).contains(&u) && (20..34).contains(&v) {
                depth[i] -= 120;
                labels[i] = 4;
            }
            if (u + 2 * v) % 37 == 0 {
                labels[i] = 2;
            }
            if (5..10).contains(&u) && (60..66).contains(&v) {
                depth[i] = 0;
                labels[i] = 0;
            }
        }
    }
    let centroid = |u: f64, v: f64, z: f64| [(u - k.cx) * z / k.fx, (v - k.cy) * z / k.fy, z];
    let c0 = centroid(29.5, 39.5, 700.0);
    let c1 = centroid(68.5, 26.5, 700.0);
    let cluster = |id, c: [f64; 3], bbox| Cluster {
        id,
        points: 300,
        centroid_mm: c,
        axes: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        eigenvalues_mm2: [100.0, 50.0, 10.0],
        extent_mm: [40.0, 30.0, 20.0],
        bbox_px: bbox,
        near_mm: 0.0,
    };
    let dist = (c0[0] * c0[0] + c0[1] * c0[1] + c0[2] * c0[2]).sqrt();
    let det = Detection {
        status: Status::Ok,
        reason: None,
        points: 6000,
        plane: Some(PlaneFit {
            plane: Plane {
                normal: [0.0, -0.6, -0.8],
                d_mm: 700.0,
            },
            inliers: 5000,
            iterations: 7,
        }),
        clusters: vec![
            cluster(0, c0, [20, 30, 39, 49]),
            cluster(1, c1, [58, 20, 79, 33]),
        ],
        edges: vec![Edge {
            a: 0,
            b: 1,
            distance_mm: 300.0,
        }],
        target: Some(Target {
            id: 0,
            centroid_mm: c0,
            distance_mm: dist,
            z_mm: c0[2],
            axis_distance_mm: (c0[0] * c0[0] + c0[1] * c0[1]).sqrt(),
        }),
        control_state: 90,
        timing_ms: StageTimes::default(),
        point_weight: 1.0,
    };
    (DepthImage::new(w, h, 0.001, depth).unwrap(), k, labels, det)
}

fn render() -> RgbImage {
    let (depth, k, labels, det) = scene();
    let info = OverlayInfo {
        title: "SNAP".into(),
        tau_mm: Some(400.0),
    };
    let style = OverlayStyle {
        text_scale: 1,
        ..OverlayStyle::default()
    };
    render_overlay(&depth, &k, &labels, &det, &info, &style).unwrap()
}

#[test]
fn overlay_matches_committed_snapshot() {
    let img = render();
    let png = img.encode_png().unwrap();
    assert_eq!(render().encode_png().unwrap(), png, "two renders differ");
    if std::env::var_os("EXOGRASP_UPDATE_SNAPSHOTS").is_some() {
        std::fs::write(SNAPSHOT, &png).unwrap();
        return;
    }
    let committed = std::fs::read(SNAPSHOT).unwrap_or_else(|e| {
        panic!("{SNAPSHOT}: {e}; create it with EXOGRASP_UPDATE_SNAPSHOTS=1 and inspect it")
    });
    let expected = RgbImage::decode_png(&committed).unwrap();
    assert_eq!((img.width, img.height), (expected.width, expected.height));
    let differing = img
        .data
        .chunks(3)
        .zip(expected.data.chunks(3))
        .filter(|(a, b)| a != b)
        .count();
    assert_eq!(differing, 0, "{differing} pixels differ from {SNAPSHOT}");
}

#[test]
fn overlay_shows_what_the_labels_say() {
    let (depth, k, labels, det) = scene();
    let img = render();
    // Inside the target box, away from outline, centroid marker and text: orange-tinted
    // cluster 0 (red > blue), and the plane elsewhere is blue-tinted (blue > red).
    let px = |u: i64, v: i64| img.get(u, v).unwrap().0;
    let c = px(23, 46);
    assert!(c[0] > c[2] + 30, "cluster pixel {c:?}");
    let p = px(50, 60);
    assert!(p[2] > p[0] + 20, "plane pixel {p:?}");
    // The hole has no label and stays the no-depth colour.
    assert_eq!(px(7, 63), exograsp_viz::Rgb::NONE.0);
    // The target's outline is yellow.
    assert_eq!(img.get(25, 49).unwrap(), exograsp_viz::Rgb::TARGET);
    let _ = (depth, k, labels, det);
}
