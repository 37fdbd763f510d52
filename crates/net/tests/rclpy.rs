//! exograsp's CDR messages against ROS 2's own serialiser: every message type the nodes publish
//! (`Image` at several sizes, a real depth frame among them, `CameraInfo` with every field set
//! and as the camera node fills it, `JointState` with empty and full sequences), encoded here and
//! checked by `scripts/ros2/rclpy_cdr_check.py` with rclpy (`rclpy.serialization`, Fast-CDR
//! through rmw_fastrtps_cpp on the real `sensor_msgs` types):
//!
//! - rclpy deserialises each payload into a message equal, field for field, to the one encoded;
//! - rclpy's serialisation of that message equals exograsp's byte for byte outside the
//!   alignment padding (computed from the XCDR1 rules; Fast-CDR leaves padding uninitialised,
//!   exograsp writes zeros, which is checked too);
//! - each type's RIHS01 hash equals the one ROS 2's generator computes from the `.msg` files;
//! - exograsp's decoder reads rclpy's serialisation (its padding uninitialised) back into the
//!   message encoded.
//!
//! Needs `EXOGRASP_ROS2_PYTHON`, a Python with ROS 2's wheels (`scripts/ros2/venv.sh` makes one;
//! `scripts/ci/zenoh.sh` sets it). Without it the test says it skipped, unless
//! `EXOGRASP_ROS2_REQUIRED` is set (CI), when that is a failure.
#![allow(clippy::unwrap_used)] // A test: a failed unwrap is a failed test, with its place.

use std::process::Command;

use exograsp_net::cdr::{CameraInfoMsg, DepthImageMsg, Header, JointStateMsg, Time};
use exograsp_net::ros2::{RosType, CAMERA_INFO, IMAGE, JOINT_STATE};
use serde_json::{json, Value};

const ROOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");

/// exograsp's decoder on a payload: whether it gives back the message encoded.
type DecodesBack = Box<dyn Fn(&[u8]) -> Result<bool, String>>;

/// One message: its encoding, and its fields as rclpy names them.
struct Case {
    name: String,
    ty: RosType,
    payload: Vec<u8>,
    fields: Value,
    /// exograsp's decoder on rclpy's bytes gives back the message encoded.
    decodes_back: DecodesBack,
}

fn hex(b: &[u8]) -> Value {
    let s: String = b.iter().map(|x| format!("{x:02x}")).collect();
    json!({ "hex": s })
}

fn header_json(h: &Header) -> Value {
    json!({"stamp": {"sec": h.stamp.sec, "nanosec": h.stamp.nanosec}, "frame_id": h.frame_id})
}

fn header(sec: i32, nanosec: u32, frame_id: &str) -> Header {
    Header {
        stamp: Time { sec, nanosec },
        frame_id: frame_id.into(),
    }
}

fn image_case(name: &str, m: DepthImageMsg) -> Case {
    let bytes: Vec<u8> = m.data.iter().flat_map(|v| v.to_le_bytes()).collect();
    let fields = json!({
        "header": header_json(&m.header), "height": m.height, "width": m.width,
        "encoding": "16UC1", "is_bigendian": 0, "step": m.width * 2, "data": hex(&bytes),
    });
    let payload = m.encode();
    Case {
        name: name.into(),
        ty: IMAGE,
        payload,
        fields,
        decodes_back: Box::new(move |b| {
            DepthImageMsg::decode(b)
                .map(|d| d == m)
                .map_err(|e| e.to_string())
        }),
    }
}

fn camera_info_case(name: &str, m: CameraInfoMsg) -> Case {
    let fields = json!({
        "header": header_json(&m.header), "height": m.height, "width": m.width,
        "distortion_model": m.distortion_model, "d": m.d, "k": m.k, "r": m.r, "p": m.p,
        "binning_x": m.binning_x, "binning_y": m.binning_y,
        "roi": {"x_offset": m.roi[0], "y_offset": m.roi[1], "height": m.roi[2],
                "width": m.roi[3], "do_rectify": m.roi_do_rectify},
    });
    let payload = m.encode();
    Case {
        name: name.into(),
        ty: CAMERA_INFO,
        payload,
        fields,
        decodes_back: Box::new(move |b| {
            CameraInfoMsg::decode(b)
                .map(|d| d == m)
                .map_err(|e| e.to_string())
        }),
    }
}

fn joint_state_case(name: &str, m: JointStateMsg) -> Case {
    let fields = json!({
        "header": header_json(&m.header), "name": m.name, "position": m.position,
        "velocity": m.velocity, "effort": m.effort,
    });
    let payload = m.encode();
    Case {
        name: name.into(),
        ty: JOINT_STATE,
        payload,
        fields,
        decodes_back: Box::new(move |b| {
            JointStateMsg::decode(b)
                .map(|d| d == m)
                .map_err(|e| e.to_string())
        }),
    }
}

/// Depth values that are not all alike (both bytes of each value vary).
fn ramp(n: usize, seed: u32) -> Vec<u16> {
    (0..n as u32)
        .map(|i| (i.wrapping_mul(2654435761).wrapping_add(seed) >> 13) as u16)
        .collect()
}

fn image(w: u32, h: u32, frame_id: &str, stamp: (i32, u32)) -> DepthImageMsg {
    DepthImageMsg {
        header: header(stamp.0, stamp.1, frame_id),
        height: h,
        width: w,
        data: ramp((w * h) as usize, w + 31 * h),
    }
}

fn cases() -> Vec<Case> {
    let mut c = Vec::new();
    // Images: empty, odd and even sizes, frame ids of every length mod 4 (the string's end moves
    // the alignment of what follows), extreme stamps, a non-ASCII frame id.
    let sizes = [(0, 0), (1, 1), (3, 1), (1, 3), (2, 2), (5, 3), (7, 5)];
    let ids = [
        "",
        "a",
        "ab",
        "abc",
        "exograsp_depth_optical_frame",
        "caméra",
    ];
    for (i, (w, h)) in sizes.iter().enumerate() {
        let id = ids[i % ids.len()];
        let stamp = [(0, 0), (1, 2), (i32::MAX, 999_999_999), (-1, 5)][i % 4];
        c.push(image_case(
            &format!("image_{w}x{h}_id{}", id.len()),
            image(*w, *h, id, stamp),
        ));
    }
    // A real frame: the first of the UOIS fixture folder, 640 × 480, as the camera node sends it.
    let png = std::fs::read(format!(
        "{ROOT}/fixtures/uois_lab_tabletop/image_0000_depth.png"
    ))
    .expect("the fixture frame");
    let d = exograsp_io::depth::decode_png_depth(&png).expect("a 16-bit PNG");
    c.push(image_case(
        "image_uois_0000_640x480",
        DepthImageMsg {
            header: header(1_700_000_000, 123_456_789, "exograsp_depth_optical_frame"),
            height: d.height,
            width: d.width,
            data: d.data,
        },
    ));
    // CameraInfo: as the camera node fills it, and with every field set (non-zero, negative,
    // fractional, extreme doubles; D of 0, 5, 8 and 14 values; strings of every length mod 4).
    c.push(camera_info_case(
        "camera_info_pinhole",
        CameraInfoMsg::pinhole(
            header(12, 34, "exograsp_depth_optical_frame"),
            640,
            480,
            612.937,
            613.173,
            322.549,
            248.158,
        ),
    ));
    let every = |d: Vec<f64>, model: &str, id: &str| CameraInfoMsg {
        header: header(-7, 999_999_999, id),
        height: 720,
        width: 1280,
        distortion_model: model.into(),
        d,
        k: [911.5, -0.25, 640.125, 0.0, 910.75, 360.5, 1e-300, -0.0, 1.0],
        r: [
            0.999, -0.01, 0.02, 0.0101, 0.9998, -0.003, -0.0199, 0.0032, 0.9997,
        ],
        p: [
            911.5,
            0.0,
            640.125,
            -45.6,
            0.0,
            910.75,
            360.5,
            0.125,
            0.0,
            0.0,
            1.0,
            f64::MAX,
        ],
        binning_x: 2,
        binning_y: 4,
        roi: [10, 20, 300, 400],
        roi_do_rectify: true,
    };
    c.push(camera_info_case(
        "camera_info_every_field_rational",
        every(
            vec![0.1, -0.2, 1e-3, -4e-4, 0.05, 0.9, -1.5, 2.25],
            "rational_polynomial",
            "x",
        ),
    ));
    c.push(camera_info_case(
        "camera_info_every_field_plumb_bob",
        every(
            vec![-0.0, 0.3, f64::MIN_POSITIVE, -1e10, 7.0],
            "plumb_bob",
            "cam",
        ),
    ));
    c.push(camera_info_case(
        "camera_info_every_field_no_d",
        every(vec![], "equidistant", "ab"),
    ));
    c.push(camera_info_case(
        "camera_info_every_field_14_d",
        every(
            (0..14).map(|i| f64::from(i) * 0.37 - 2.0).collect(),
            "x",
            "",
        ),
    ));
    // JointState: empty, the glove node's (one joint, position only), full, and lengths that
    // differ per sequence.
    c.push(joint_state_case(
        "joint_state_empty",
        JointStateMsg::default(),
    ));
    c.push(joint_state_case(
        "joint_state_glove_node",
        JointStateMsg {
            header: header(1_766_000_000, 500_000_000, ""),
            name: vec!["exograsp_glove_servo".into()],
            position: vec![90.0],
            velocity: vec![],
            effort: vec![],
        },
    ));
    c.push(joint_state_case(
        "joint_state_full",
        JointStateMsg {
            header: header(3, 4, "hand"),
            name: vec!["a".into(), "bc".into(), "def".into()],
            position: vec![0.5, -1.25, 180.0],
            velocity: vec![0.0, 2.5, -3.75],
            effort: vec![1e-9, -1e9, 0.125],
        },
    ));
    c.push(joint_state_case(
        "joint_state_uneven",
        JointStateMsg {
            header: header(0, 1, "abc"),
            name: vec!["wxyz".into(), String::new()],
            position: vec![],
            velocity: vec![1.0],
            effort: vec![2.0, 3.0, 4.0],
        },
    ));
    c
}

#[test]
fn every_message_round_trips_through_rclpy_and_equals_its_serialisation_outside_padding() {
    let Some(python) = std::env::var_os("EXOGRASP_ROS2_PYTHON") else {
        assert!(
            std::env::var_os("EXOGRASP_ROS2_REQUIRED").is_none(),
            "EXOGRASP_ROS2_REQUIRED is set but EXOGRASP_ROS2_PYTHON is not: the rclpy check \
             cannot run (scripts/ros2/venv.sh makes the Python)"
        );
        eprintln!(
            "skipped: EXOGRASP_ROS2_PYTHON is not set (a Python with rclpy and the ROS 2 \
             wheels; scripts/ros2/venv.sh makes one, scripts/ci/zenoh.sh sets it)"
        );
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let cases = cases();
    let mut list = Vec::new();
    for c in &cases {
        let file = format!("{}.cdr", c.name);
        std::fs::write(dir.path().join(&file), &c.payload).unwrap();
        list.push(json!({
            "name": c.name, "type": c.ty.name, "dds_name": c.ty.dds_name, "type_hash": c.ty.hash,
            "file": file, "fields": c.fields,
        }));
    }
    std::fs::write(
        dir.path().join("cases.json"),
        serde_json::to_vec(&Value::Array(list)).unwrap(),
    )
    .unwrap();
    let out = Command::new(python)
        .arg(format!("{ROOT}/scripts/ros2/rclpy_cdr_check.py"))
        .arg(dir.path())
        .output()
        .expect("run the rclpy check");
    let stdout = String::from_utf8_lossy(&out.stdout);
    println!("{stdout}");
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains(&format!("ok: {} messages", cases.len())),
        "{stdout}"
    );
    // exograsp's decoder on rclpy's bytes.
    for c in &cases {
        let path = dir.path().join(format!("{}.rclpy.cdr", c.name));
        let b = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert_eq!((c.decodes_back)(&b), Ok(true), "{}: rclpy's bytes", c.name);
    }
}
