//! Fuzz target: any bytes through `decode_png_depth`. It must never panic; an accepted image must
//! have `width × height` values, and re-encoding it with `encode_png_depth` (with its stored unit,
//! or the default one) must decode to the same size, pixels and unit.
#![no_main]

use exograsp_io::depth::{decode_png_depth, encode_png_depth, DEFAULT_DEPTH_UNIT_M};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(decoded) = decode_png_depth(data) else {
        return;
    };
    assert!(decoded.width > 0 && decoded.height > 0);
    assert_eq!(
        decoded.data.len(),
        decoded.width as usize * decoded.height as usize
    );
    let unit_m = decoded.stored_unit_m.unwrap_or(DEFAULT_DEPTH_UNIT_M);
    assert!(unit_m.is_finite() && unit_m > 0.0, "stored unit {unit_m}");
    let image = decoded
        .clone()
        .into_image(unit_m)
        .expect("a decoded image with a valid unit builds");
    let png = encode_png_depth(&image).expect("a decoded image re-encodes");
    let again = decode_png_depth(&png).expect("a re-encoded image decodes");
    assert_eq!((again.width, again.height), (decoded.width, decoded.height));
    assert!(
        again.data == decoded.data,
        "pixels changed in the round trip"
    );
    assert_eq!(again.stored_unit_m, Some(unit_m));
});
