//! Fuzz target: any bytes through `decode_label_png`. It must never panic; an accepted image is
//! 8- or 16-bit, has `width × height` labels, and 8-bit labels are at most 255.
#![no_main]

use exograsp_io::labels::decode_label_png;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(img) = decode_label_png(data) else {
        return;
    };
    assert!(img.width > 0 && img.height > 0);
    assert_eq!(img.labels.len(), img.width as usize * img.height as usize);
    match img.bit_depth {
        8 => assert!(img.labels.iter().all(|&l| l <= 255)),
        16 => {}
        other => panic!("bit depth {other}"),
    }
});
