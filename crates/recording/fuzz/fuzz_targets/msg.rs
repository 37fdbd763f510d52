//! Fuzz target: any bytes through every message decoder of `msg`, in both serialisations (ROS 1
//! and CDR): `image` (then `image_depth`), `compressed_image` (then `compressed_depth`),
//! `camera_info`, `string`, `float32`, `ros1_stream_info`, `ros1_key_value`. None may panic;
//! depth values, when accepted, are `width × height` of them.
#![no_main]

use exograsp_recording::msg::{self, Serialization};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    for ser in [Serialization::Ros1, Serialization::Cdr] {
        if let Ok(img) = msg::image(ser, data) {
            assert!(img.data.len() <= data.len());
            if let Ok(depth) = msg::image_depth(&img) {
                assert_eq!(depth.len(), img.width as usize * img.height as usize);
            }
        }
        if let Ok(img) = msg::compressed_image(ser, data) {
            if let Ok((w, h, depth)) = msg::compressed_depth(&img) {
                assert_eq!(depth.len(), w as usize * h as usize);
            }
        }
        if let Ok(ci) = msg::camera_info(ser, data) {
            assert!(ci.d.len() * 8 <= data.len());
        }
        let _ = msg::string(ser, data);
        let _ = msg::float32(ser, data);
    }
    let _ = msg::ros1_stream_info(data);
    let _ = msg::ros1_key_value(data);
});
