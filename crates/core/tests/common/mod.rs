//! Fixture loading shared by the integration tests and the benches.

use exograsp_core::DepthImage;

/// A 16-bit PNG depth fixture (millimetres) under `fixtures/`, by its path from there.
pub fn load_fixture(relative: &str) -> DepthImage {
    let path = format!("{}/../../fixtures/{relative}", env!("CARGO_MANIFEST_DIR"));
    let file = std::fs::File::open(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let mut r = png::Decoder::new(std::io::BufReader::new(file))
        .read_info()
        .expect("png header");
    let mut buf = vec![0; r.output_buffer_size()];
    let info = r.next_frame(&mut buf).expect("png data");
    let data = buf[..info.buffer_size()]
        .chunks_exact(2)
        .map(|c| u16::from_be_bytes([c[0], c[1]]))
        .collect();
    DepthImage::new(info.width, info.height, 0.001, data).expect("depth")
}

/// Intrinsics of the ClearGrasp D435 fixtures (`fixtures/cleargrasp_real_d435/intrinsics.json`).
#[allow(dead_code)] // Not every test crate including this module uses it.
pub fn cleargrasp_intrinsics() -> exograsp_core::Intrinsics {
    exograsp_core::Intrinsics {
        width: 1280,
        height: 720,
        fx: 921.0,
        fy: 921.0,
        cx: 642.0,
        cy: 359.0,
    }
}

/// Intrinsics of the UOIS lab fixtures (`fixtures/uois_lab_tabletop/camera_params.json`).
#[allow(dead_code)] // Not every test crate including this module uses it.
pub fn uois_intrinsics() -> exograsp_core::Intrinsics {
    exograsp_core::Intrinsics {
        width: 640,
        height: 480,
        fx: 612.937,
        fy: 613.173,
        cx: 322.549,
        cy: 248.158,
    }
}
