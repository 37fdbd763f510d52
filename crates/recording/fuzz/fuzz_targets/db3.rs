//! Fuzz target: any bytes as a ROS 2 `.db3` (SQLite) file through `ros2::Db3Source` (open, then every
//! depth frame). It must never panic or loop forever; every frame it yields has the size of the
//! stream's camera info, `width × height` values and a positive depth unit.
#![no_main]

#[path = "common.rs"]
#[macro_use]
mod common;

use exograsp_recording::ros2::Db3Source;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    recording_target!(data, "db3", Db3Source::open);
});
