//! Fuzz target: any bytes as a ROS 1 `.bag` file through `ros1::BagSource` (open, then every
//! depth frame). It must never panic or loop forever; every frame it yields has the size of the
//! stream's camera info, `width × height` values and a positive depth unit.
#![no_main]

#[path = "common.rs"]
mod common;

use exograsp_recording::ros1::BagSource;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = common::scratch_file(data, "bag");
    let mut source = match BagSource::open(&path) {
        Ok(s) => s,
        Err(e) => return common::report("open", &e.to_string()),
    };
    let (w, h) = (
        source.info().intrinsics.width,
        source.info().intrinsics.height,
    );
    assert_eq!(
        (source.info().stream.width, source.info().stream.height),
        (w, h)
    );
    let outcome = common::drain(|| source.next_frame(), w, h);
    common::report("(frames, errors)", &outcome);
});
