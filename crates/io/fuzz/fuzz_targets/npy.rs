//! Fuzz target: any bytes through `decode_npy` and `decode_npy_depth` (no unit override, and a
//! 1 mm override). Neither may panic. An accepted array has `width × height` values; a `<u2`
//! array re-encoded with `encode_npy_u16` decodes to the same array; `decode_npy_depth` accepts
//! exactly what `decode_npy` accepts (except float depth out of 16-bit range) and gives an image
//! of the array's size with a positive unit.
#![no_main]

use exograsp_io::depth::decode_npy_depth;
use exograsp_io::npy::{decode_npy, encode_npy_u16, NpyValues};
use exograsp_io::FormatError;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let array = decode_npy(data);
    for unit in [None, Some(0.001)] {
        let depth = decode_npy_depth(data, unit);
        match (&array, &depth) {
            (Ok(a), Ok((image, _info))) => {
                assert_eq!((image.width, image.height), (a.width, a.height));
                assert_eq!(image.data.len(), a.width as usize * a.height as usize);
                assert!(image.depth_unit_m.is_finite() && image.depth_unit_m > 0.0);
            }
            (Ok(a), Err(e)) => assert!(
                matches!(a.values, NpyValues::F32(_) | NpyValues::F64(_))
                    && matches!(e, FormatError::DepthRange { .. }),
                "decode_npy accepted it but decode_npy_depth said: {e}"
            ),
            (Err(_), Ok(_)) => panic!("decode_npy_depth accepted what decode_npy refused"),
            (Err(_), Err(_)) => {}
        }
    }
    let Ok(array) = array else {
        return;
    };
    let n = array.width as usize * array.height as usize;
    let len = match &array.values {
        NpyValues::U16(v) => v.len(),
        NpyValues::F32(v) => v.len(),
        NpyValues::F64(v) => v.len(),
    };
    assert_eq!(len, n);
    if let NpyValues::U16(v) = &array.values {
        let bytes = encode_npy_u16(array.width, array.height, v).expect("a decoded <u2 re-encodes");
        let again = decode_npy(&bytes).expect("a re-encoded <u2 decodes");
        assert_eq!(again, array);
    }
});
