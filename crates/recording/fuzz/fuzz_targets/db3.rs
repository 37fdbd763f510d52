//! Fuzz target: any bytes as a ROS 2 `.db3` (SQLite) file through `ros2::Db3Source` (open, then every
//! depth frame). It must never panic or loop forever; every frame it yields has the size of the
//! stream's camera info, `width × height` values and a positive depth unit.
#![no_main]

#[path = "common.rs"]
mod common;

use exograsp_recording::ros2::Db3Source;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = common::scratch_file(data, "db3");
    let mut source = match Db3Source::open(&path) {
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
