//! Fuzz target: any bytes through `lz4::decompress_frame`, with a size hint of 0 and of the
//! input's length. It must never panic; both hints give the same result (the hint only reserves
//! memory), and a content-checksum error leaves no data.
#![no_main]

use exograsp_recording::lz4::decompress_frame;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let a = decompress_frame(data, 0);
    let b = decompress_frame(data, data.len());
    assert!(a.data == b.data, "the size hint changed the output");
    assert_eq!(a.error, b.error);
    if let Some(e) = &a.error {
        if e.detail.starts_with("content checksum") {
            assert!(a.data.is_empty());
        }
    }
});
