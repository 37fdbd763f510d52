//! Fuzz target: any bytes through `color::decode_color` (PNG or JPEG by their first bytes). It
//! must never panic; an accepted image has `3 × width × height` bytes and no side past
//! `MAX_COLOR_SIDE_PX`, and registering it onto a grid of half or twice its size (the same
//! aspect ratio) never panics and gives that grid's size. An accepted PNG re-encoded with
//! `encode_color_png` decodes to the same image.
#![no_main]

use exograsp_io::color::{decode_color, encode_color_png, register_to, MAX_COLOR_SIDE_PX};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(img) = decode_color(data) else {
        return;
    };
    assert!(img.width > 0 && img.height > 0);
    assert!(img.width <= MAX_COLOR_SIDE_PX && img.height <= MAX_COLOR_SIDE_PX);
    assert_eq!(img.data.len(), 3 * img.width as usize * img.height as usize);
    if img.width * img.height <= 1 << 16 {
        for (w, h) in [(img.width * 2, img.height * 2), (img.width.div_ceil(2), img.height.div_ceil(2))] {
            if let Ok(r) = register_to(img.clone(), w, h) {
                assert_eq!((r.width, r.height, r.data.len()), (w, h, 3 * (w * h) as usize));
            }
        }
    }
    if data.starts_with(b"\x89PNG") {
        let again = decode_color(&encode_color_png(&img).expect("re-encode")).expect("re-decode");
        assert_eq!(again, img);
    }
});
