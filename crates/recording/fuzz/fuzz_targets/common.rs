//! Shared by the `bag` and `db3` targets: the input as a file, and reading a recording to its end.

use std::path::PathBuf;

use exograsp_io::source::Frame;
use exograsp_recording::RecordingError;

/// Most `next_frame` calls a reader may take before it must have said "end": far more than the
/// messages any input of `-max_len` bytes can hold (a reader that never ends is a hang).
const MAX_CALLS: usize = 1_000_000;

/// Writes `data` to this process's scratch file (the readers open paths) and returns its path.
pub fn scratch_file(data: &[u8], ext: &str) -> PathBuf {
    let path = std::env::temp_dir().join(format!(
        "exograsp-fuzz-{}-{}.{ext}",
        ext,
        std::process::id()
    ));
    std::fs::write(&path, data).expect("write the fuzz input to the scratch file");
    path
}

/// Reads frames until `Ok(None)`, checking each; returns (frames, errors).
pub fn drain(
    mut next: impl FnMut() -> Result<Option<Frame>, RecordingError>,
    width: u32,
    height: u32,
) -> (usize, usize) {
    let (mut frames, mut errors) = (0, 0);
    for _ in 0..MAX_CALLS {
        match next() {
            Ok(Some(f)) => {
                frames += 1;
                assert_eq!((f.depth.width, f.depth.height), (width, height));
                assert_eq!((f.intrinsics.width, f.intrinsics.height), (width, height));
                assert_eq!(f.depth.data.len(), width as usize * height as usize);
                assert!(f.depth.depth_unit_m.is_finite() && f.depth.depth_unit_m > 0.0);
            }
            Ok(None) => return (frames, errors),
            Err(_) => errors += 1,
        }
    }
    panic!("the reader did not end after {MAX_CALLS} calls ({frames} frames, {errors} errors)");
}

/// Prints what an input gave when `EXOGRASP_FUZZ_VERBOSE` is set (to check the seeds).
pub fn report(what: &str, outcome: &dyn std::fmt::Debug) {
    if std::env::var_os("EXOGRASP_FUZZ_VERBOSE").is_some() {
        eprintln!("{what}: {outcome:?}");
    }
}

/// The whole of a recording target: `data` written to a scratch `.EXT` file, opened with `OPEN`
/// (a reader with `info()` and `next_frame()`), its stream's size checked against its camera
/// info, then every frame read and checked ([`drain`]).
macro_rules! recording_target {
    ($data:expr, $ext:literal, $open:path) => {{
        let path = common::scratch_file($data, $ext);
        let mut source = match $open(&path) {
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
    }};
}
