//! Fuzz target: any bytes, when valid UTF-8, through `IntrinsicsFile::parse`. It must never
//! panic; an accepted file has at least one entry, every entry's intrinsics validate, a depth unit
//! is finite and positive, and looking an entry up for a frame name never panics (single-camera
//! forms match every frame).
#![no_main]

use std::path::Path;

use exograsp_io::intrinsics::{glob_match, IntrinsicsForm};
use exograsp_io::IntrinsicsFile;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(file) = IntrinsicsFile::parse("fuzz.json", text) else {
        return;
    };
    assert!(!file.entries.is_empty());
    for e in &file.entries {
        assert!(e.intrinsics.validate().is_ok(), "{:?}", e.intrinsics);
        if let Some(u) = e.depth_unit_m {
            assert!(u.is_finite() && u > 0.0, "depth unit {u}");
        }
        if let Some(glob) = &e.files {
            // A glob always matches the text it is made of when it has no wildcards.
            if !glob.contains(['*', '?']) {
                assert!(glob_match(glob, glob), "{glob:?}");
            }
        }
    }
    for frame in ["image_0000_depth.png", "a.npy", ""] {
        let found = file.entry_for(Path::new(frame));
        if file.form != IntrinsicsForm::Shared {
            assert!(found.is_ok());
        }
    }
});
