//! The camera publisher and the host's subscriber in one process, on loopback (feature
//! `zenoh`): frames arrive whole with their metadata, the newest wins, the end of the stream
//! and a camera node that goes away are told apart, an unreachable node is a clear error.
#![cfg(feature = "zenoh")]
#![allow(clippy::unwrap_used)] // A test: a failed unwrap is a failed test, with its place.

use std::time::Duration;

use exograsp_core::{DepthImage, Intrinsics};
use exograsp_io::source::Frame;
use exograsp_net::camera::{CameraPublisher, ZenohCamera};
use exograsp_net::codec::Codec;
use exograsp_net::NetConfig;
use exograsp_recording::live::supervisor::{CameraBackend, CameraError};

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

fn configs(port: u16) -> (NetConfig, NetConfig) {
    let mut cam = NetConfig::default();
    cam.set("listen", &format!("tcp/127.0.0.1:{port}")).unwrap();
    let mut host = NetConfig::default();
    host.set("connect", &format!("tcp/127.0.0.1:{port}"))
        .unwrap();
    host.peer_timeout_s = 10.0;
    (cam, host)
}

fn frame(n: u64) -> Frame {
    let data: Vec<u16> = (0..64u16 * 48)
        .map(|i| if i % 7 == 0 { 0 } else { 400 + i + n as u16 })
        .collect();
    Frame {
        depth: DepthImage::new(64, 48, 0.001, data).unwrap(),
        intrinsics: Intrinsics {
            width: 64,
            height: 48,
            fx: 60.0,
            fy: 61.0,
            cx: 32.0,
            cy: 24.0,
        },
        color: None,
        frame_number: n,
        timestamp_s: n as f64 / 30.0,
        origin: "test".into(),
    }
}

#[test]
fn frames_arrive_whole_and_the_end_is_told() {
    let port = free_port();
    let (cam_cfg, host_cfg) = configs(port);
    let mut publisher = CameraPublisher::open(&cam_cfg, "test/depth", Codec::Rvl, 30.0).unwrap();
    let mut host = ZenohCamera::new("test/depth", host_cfg).unwrap();
    // Subscribe (the first open waits for a frame: publish once a subscriber matches).
    let handle = std::thread::spawn(move || {
        assert!(publisher
            .wait_for_subscriber(Duration::from_secs(20))
            .unwrap());
        std::thread::sleep(Duration::from_millis(300));
        for n in 0..5 {
            publisher.publish(&frame(n)).unwrap();
            std::thread::sleep(Duration::from_millis(100));
        }
        publisher.end(5).unwrap();
        std::thread::sleep(Duration::from_millis(500));
        publisher
    });
    let info = host.open().unwrap();
    assert_eq!(info.intrinsics, frame(0).intrinsics);
    assert_eq!(info.fps, 30.0);
    let mut got = Vec::new();
    loop {
        match host.wait_frame(Duration::from_secs(5)) {
            Ok(raw) => got.push(raw),
            Err(CameraError::EndOfStream) => break,
            Err(e) => panic!("{e}"),
        }
    }
    let numbers: Vec<u64> = got.iter().map(|r| r.frame_number).collect();
    assert_eq!(numbers, vec![0, 1, 2, 3, 4]);
    for r in &got {
        let f = frame(r.frame_number);
        assert_eq!(r.data, f.depth.data);
        assert_eq!((r.width, r.height, r.depth_unit_m), (64, 48, 0.001));
        assert!((r.timestamp_ms - f.timestamp_s * 1000.0).abs() < 1e-9);
        assert!(exograsp_net::camera::published_ns_of(r.frame_number).is_some());
    }
    drop(handle.join().unwrap());
}

#[test]
fn the_newest_frame_wins_and_a_vanished_node_is_a_disconnect() {
    let port = free_port();
    let (cam_cfg, host_cfg) = configs(port);
    let mut publisher = CameraPublisher::open(&cam_cfg, "test/newest", Codec::Raw, 0.0).unwrap();
    let mut host = ZenohCamera::new("test/newest", host_cfg).unwrap();
    let handle = std::thread::spawn(move || {
        assert!(publisher
            .wait_for_subscriber(Duration::from_secs(20))
            .unwrap());
        std::thread::sleep(Duration::from_millis(300));
        publisher.publish(&frame(0)).unwrap();
        std::thread::sleep(Duration::from_millis(300));
        for n in 1..=3 {
            publisher.publish(&frame(n)).unwrap();
        }
        std::thread::sleep(Duration::from_millis(500));
        // The node goes away: its session closes, its token ends.
        drop(publisher);
    });
    host.open().unwrap();
    assert_eq!(
        host.wait_frame(Duration::from_secs(5))
            .unwrap()
            .frame_number,
        0
    );
    std::thread::sleep(Duration::from_millis(600));
    // Frames 1 and 2 were overwritten by 3.
    assert_eq!(
        host.wait_frame(Duration::from_secs(5))
            .unwrap()
            .frame_number,
        3
    );
    assert_eq!(host.counts(), (4, 2));
    handle.join().unwrap();
    match host.wait_frame(Duration::from_secs(10)) {
        Err(CameraError::Disconnected(m)) => assert!(m.contains("went away"), "{m}"),
        other => panic!("{other:?}"),
    }
}

#[test]
fn an_unreachable_camera_node_is_a_clear_error() {
    let port = free_port();
    let (_, mut host_cfg) = configs(port);
    host_cfg.peer_timeout_s = 0.5;
    let mut host = ZenohCamera::new("test/nobody", host_cfg).unwrap();
    match host.open() {
        Err(CameraError::NotFound(m)) => {
            assert!(m.contains("no frame on `test/nobody` within 500 ms"), "{m}");
            assert!(m.contains(&format!("connect tcp/127.0.0.1:{port}")), "{m}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_host_started_before_its_camera_node_connects_when_the_node_comes_up() {
    let port = free_port();
    let (cam_cfg, host_cfg) = configs(port);
    // The host's session first: nothing listens on the port yet.
    let mut host = ZenohCamera::new("test/late", host_cfg).unwrap();
    let handle = std::thread::spawn(move || {
        std::thread::sleep(Duration::from_millis(1500));
        let mut publisher = CameraPublisher::open(&cam_cfg, "test/late", Codec::Rvl, 0.0).unwrap();
        assert!(publisher
            .wait_for_subscriber(Duration::from_secs(30))
            .unwrap());
        std::thread::sleep(Duration::from_millis(300));
        publisher.publish(&frame(7)).unwrap();
        std::thread::sleep(Duration::from_millis(500));
        publisher
    });
    // The first open waits the peer timeout (10 s) for the first frame.
    let info = host.open().unwrap();
    assert_eq!(info.intrinsics, frame(7).intrinsics);
    assert_eq!(
        host.wait_frame(Duration::from_secs(5))
            .unwrap()
            .frame_number,
        7
    );
    drop(handle.join().unwrap());
}
