//! Fuzz target: any bytes through `msg::decode_png16` (the PNG inside `compressedDepth`
//! messages). It must never panic; accepted values are `width × height` of them, and where
//! `exograsp_io::depth::decode_png_depth` (the frame-file decoder) also accepts the bytes, both
//! give the same size and pixels.
#![no_main]

use exograsp_io::depth::decode_png_depth;
use exograsp_recording::msg::decode_png16;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok((w, h, values)) = decode_png16(data) else {
        return;
    };
    assert_eq!(values.len(), w as usize * h as usize);
    if let Ok(other) = decode_png_depth(data) {
        assert_eq!((other.width, other.height), (w, h));
        assert!(
            other.data == values,
            "the two PNG decoders disagree on the pixels"
        );
    }
});
