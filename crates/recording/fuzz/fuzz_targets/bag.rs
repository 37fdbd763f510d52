//! Fuzz target: any bytes as a ROS 1 `.bag` file through `ros1::BagSource` (open, then every
//! depth frame). It must never panic or loop forever; every frame it yields has the size of the
//! stream's camera info, `width × height` values and a positive depth unit.
#![no_main]

#[path = "common.rs"]
#[macro_use]
mod common;

use exograsp_recording::ros1::BagSource;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    recording_target!(data, "bag", BagSource::open);
});
