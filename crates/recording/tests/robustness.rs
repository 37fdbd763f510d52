//! The decoders never panic: random bytes into every message decoder and the LZ4 frame decoder,
//! random mutations and cuts of the fixture recordings into the full readers.
#![allow(clippy::unwrap_used)] // A test: a failed unwrap is a failed test, with its place.

use std::path::{Path, PathBuf};

use exograsp_recording::msg::{self, Serialization};
use exograsp_recording::{lz4, Recording};
use proptest::prelude::*;

fn fixture(name: &str) -> Vec<u8> {
    std::fs::read(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../fixtures/recordings")
            .join(name),
    )
    .unwrap()
}

/// Reads a recording to its end; returns the number of frames. Must not panic or loop forever.
fn drain(path: &Path) -> usize {
    let Ok(mut rec) = Recording::open(path) else {
        return 0;
    };
    let mut n = 0;
    while let Ok(Some(_)) = rec.read_frame() {
        n += 1;
        assert!(n <= 9, "more frames than were recorded");
    }
    n
}

fn write_temp(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    path
}

proptest! {
    #[test]
    fn message_decoders_take_any_bytes(bytes in prop::collection::vec(any::<u8>(), 0..512)) {
        for ser in [Serialization::Ros1, Serialization::Cdr] {
            if let Ok(img) = msg::image(ser, &bytes) {
                let _ = msg::image_depth(&img);
            }
            if let Ok(img) = msg::compressed_image(ser, &bytes) {
                let _ = msg::compressed_depth(&img);
            }
            let _ = msg::camera_info(ser, &bytes);
            let _ = msg::string(ser, &bytes);
            let _ = msg::float32(ser, &bytes);
        }
        let _ = msg::ros1_stream_info(&bytes);
        let _ = msg::ros1_key_value(&bytes);
        let _ = msg::decode_png16(&bytes);
    }

    #[test]
    fn lz4_frames_take_any_bytes(
        tail in prop::collection::vec(any::<u8>(), 0..2048),
        flg in any::<u8>(),
        bd in any::<u8>(),
    ) {
        let mut frame = vec![0x04, 0x22, 0x4D, 0x18, flg, bd];
        frame.extend_from_slice(&tail);
        let _ = lz4::decompress_frame(&frame, 1 << 20);
        let _ = lz4::decompress_frame(&tail, 0);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    #[test]
    fn mutated_bags_never_panic(
        edits in prop::collection::vec((0.0f64..1.0, any::<u8>()), 1..8),
        cut in 0.0f64..1.0,
    ) {
        let mut bytes = fixture("uois_lab_tabletop_9frames.bag");
        for (at, value) in edits {
            let i = (at * bytes.len() as f64) as usize;
            bytes[i] = value;
        }
        let dir = tempfile::tempdir().unwrap();
        drain(&write_temp(dir.path(), "m.bag", &bytes));
        let len = (cut * bytes.len() as f64) as usize;
        drain(&write_temp(dir.path(), "c.bag", &bytes[..len]));
    }

    #[test]
    fn mutated_db3_never_panic(
        edits in prop::collection::vec((0.0f64..1.0, any::<u8>()), 1..8),
        cut in 0.0f64..1.0,
    ) {
        let mut bytes = fixture("uois_lab_tabletop_9frames.db3");
        for (at, value) in edits {
            let i = (at * bytes.len() as f64) as usize;
            bytes[i] = value;
        }
        let dir = tempfile::tempdir().unwrap();
        drain(&write_temp(dir.path(), "m.db3", &bytes));
        let len = (cut * bytes.len() as f64) as usize;
        drain(&write_temp(dir.path(), "c.db3", &bytes[..len]));
    }
}
