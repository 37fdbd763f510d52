//! A [`DepthSource`] reading a directory of depth frames (16-bit PNG / `.npy`).
//!
//! - **Frames**: the directory's depth images ([`crate::frames::list_depth_frames`]), in natural
//!   order, numbered 0, 1, 2 …; or, if `timestamps.txt` names files, exactly those, in its order.
//! - **Intrinsics**: the file given in [`FolderOptions::intrinsics`], else per frame the file
//!   [`crate::intrinsics::find_intrinsics_entry_for`] finds beside it (`NAME.json`,
//!   `intrinsics.json`, …).
//! - **Depth unit**: [`FolderOptions::depth_unit_m`], else the intrinsics entry's (`mm_per_unit`,
//!   `depth_scale`, …), else what the file says ([`crate::depth`]).
//! - **Timestamps**: from `timestamps.txt` in the directory, else `frame_number / fps`.
//! - **Colour** ([`FolderOptions::color`]): the colour image beside each frame
//!   ([`crate::color::find_color_for`]: `NAME_depth.png` → `NAME_color.png|jpg`), registered to
//!   the depth image ([`crate::color::register_to`]: same size as is, same aspect ratio
//!   resampled, another aspect ratio refused).
//!
//! `timestamps.txt`: one line per frame; blank lines and lines starting with `#` are skipped.
//! Either every line is `FILENAME TIMESTAMP_S` (TUM's `TIMESTAMP_S FILENAME` order is also
//! recognised, and `exograsp record`'s `FILENAME FRAME_NUMBER TIMESTAMP_S`), which lists the frames, or every line is a single `TIMESTAMP_S`, which applies to
//! the directory's frames in order and must have one line per frame. Timestamps are seconds and
//! must increase strictly.
//!
//! A listed frame that is missing, one that cannot be read, one without intrinsics or one whose
//! size differs from its intrinsics is a recoverable [`SourceError`] naming the file; so is one
//! whose colour image is unreadable, greyscale or of another aspect ratio, and (with
//! [`ColorMode::Require`]) one without a colour image. The next call goes on with the next frame.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use crate::color::{color_candidates, find_color_for, read_color_registered};
use crate::depth::read_depth;
use crate::error::IoError;
use crate::frames::list_depth_frames;
use crate::intrinsics::{intrinsics_candidates, read_intrinsics, IntrinsicsEntry, IntrinsicsFile};
use crate::source::{ColorMode, DepthSource, Frame, SourceError};

/// Playback rate used for timestamps when neither `fps` nor `timestamps.txt` is given, Hz
/// (the RealSense default depth profile).
pub const DEFAULT_FPS: f64 = 30.0;

/// Name of the optional timestamps file in a frame folder.
pub const TIMESTAMPS_FILE: &str = "timestamps.txt";

/// Options of a [`FolderSource`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FolderOptions {
    /// Intrinsics file for every frame; `None` = look beside each frame.
    pub intrinsics: Option<PathBuf>,
    /// Depth unit override, metres per unit; `None` = from the intrinsics entry or the file.
    pub depth_unit_m: Option<f64>,
    /// Playback rate for timestamps when the folder has no `timestamps.txt`, Hz;
    /// `None` = [`DEFAULT_FPS`].
    pub fps: Option<f64>,
    /// Whether to read each frame's colour image.
    pub color: ColorMode,
}

#[derive(Debug, Clone)]
struct Entry {
    path: PathBuf,
    timestamp_s: Option<f64>,
}

/// A directory of depth frames as a [`DepthSource`].
#[derive(Debug)]
pub struct FolderSource {
    dir: PathBuf,
    frames: Vec<Entry>,
    next: usize,
    intrinsics: Option<IntrinsicsFile>,
    found: HashMap<PathBuf, IntrinsicsFile>,
    options: FolderOptions,
    nominal_fps: f64,
}

impl FolderSource {
    /// Opens a frame folder: lists its frames, reads `timestamps.txt` if present and the
    /// intrinsics file if one is given. Errors here (no frames, a malformed timestamps or
    /// intrinsics file, a bad option) are fatal.
    pub fn open(dir: impl AsRef<Path>, options: FolderOptions) -> Result<Self, IoError> {
        let dir = dir.as_ref().to_path_buf();
        if let Some(fps) = options.fps {
            if !(fps.is_finite() && fps > 0.0) {
                return Err(IoError::Frames {
                    path: dir,
                    message: format!("playback rate {fps} fps; expected a finite value > 0"),
                });
            }
        }
        if let Some(u) = options.depth_unit_m {
            if !(u.is_finite() && u > 0.0) {
                return Err(IoError::Frames {
                    path: dir,
                    message: format!("depth unit {u} m; expected a finite value > 0"),
                });
            }
        }
        let ts_path = dir.join(TIMESTAMPS_FILE);
        let frames = if ts_path.is_file() {
            let text = std::fs::read_to_string(&ts_path).map_err(|source| IoError::Read {
                path: ts_path.clone(),
                source,
            })?;
            match parse_timestamps(&ts_path, &text)? {
                Timestamps::Named(list) => list
                    .into_iter()
                    .map(|(name, t)| Entry {
                        path: dir.join(name),
                        timestamp_s: Some(t),
                    })
                    .collect(),
                Timestamps::Plain(times) => {
                    let paths = list_depth_frames(&dir)?;
                    if paths.len() != times.len() {
                        return Err(IoError::Timestamps {
                            path: ts_path,
                            line: 0,
                            message: format!(
                                "{} timestamps for {} frames; expected one line per frame \
                                 (or `FILENAME TIMESTAMP_S` lines)",
                                times.len(),
                                paths.len()
                            ),
                        });
                    }
                    paths
                        .into_iter()
                        .zip(times)
                        .map(|(path, t)| Entry {
                            path,
                            timestamp_s: Some(t),
                        })
                        .collect()
                }
            }
        } else {
            list_depth_frames(&dir)?
                .into_iter()
                .map(|path| Entry {
                    path,
                    timestamp_s: None,
                })
                .collect::<Vec<_>>()
        };
        let intrinsics = options
            .intrinsics
            .as_ref()
            .map(read_intrinsics)
            .transpose()?;
        let nominal_fps = match options.fps {
            Some(fps) => fps,
            None => match (frames.first(), frames.last()) {
                (
                    Some(Entry {
                        timestamp_s: Some(a),
                        ..
                    }),
                    Some(Entry {
                        timestamp_s: Some(b),
                        ..
                    }),
                ) if frames.len() > 1 && b > a => (frames.len() - 1) as f64 / (b - a),
                _ => DEFAULT_FPS,
            },
        };
        Ok(Self {
            dir,
            frames,
            next: 0,
            intrinsics,
            found: HashMap::new(),
            options,
            nominal_fps,
        })
    }

    /// The folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Number of frames in the stream (including any that will fail to read).
    pub fn len(&self) -> usize {
        self.frames.len()
    }

    /// Whether the stream has no frames (never true for an opened folder).
    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }

    /// The frames' paths, in stream order.
    pub fn frame_paths(&self) -> impl Iterator<Item = &Path> {
        self.frames.iter().map(|e| e.path.as_path())
    }

    fn entry_for(&mut self, frame: &Path) -> Result<IntrinsicsEntry, IoError> {
        if let Some(file) = &self.intrinsics {
            return file.entry_for(frame).cloned();
        }
        let candidates = intrinsics_candidates(frame);
        for c in &candidates {
            if let Some(file) = self.found.get(c) {
                return file.entry_for(frame).cloned();
            }
            if c.is_file() {
                let file = read_intrinsics(c)?;
                let entry = file.entry_for(frame).cloned();
                self.found.insert(c.clone(), file);
                return entry;
            }
        }
        Err(IoError::NoIntrinsicsFile {
            frame: frame.to_path_buf(),
            looked_for: candidates
                .iter()
                .map(|c| c.display().to_string())
                .collect::<Vec<_>>()
                .join(", "),
        })
    }

    fn load(&mut self, index: usize) -> Result<Frame, SourceError> {
        let entry = self.frames[index].clone();
        let origin = entry.path.display().to_string();
        let fail = |message: String| SourceError {
            origin: origin.clone(),
            message,
            recoverable: true,
        };
        if !entry.path.is_file() {
            return Err(fail(format!(
                "frame is missing; expected a depth image here (listed in {TIMESTAMPS_FILE} or \
                 found when the folder was opened)"
            )));
        }
        let k = self
            .entry_for(&entry.path)
            .map_err(|e| fail(format!("no intrinsics: {e}")))?;
        let unit = self.options.depth_unit_m.or(k.depth_unit_m);
        let mut depth = read_depth(&entry.path, unit).map_err(|e| fail(e.to_string()))?;
        depth
            .check_intrinsics(&k.intrinsics)
            .map_err(|e| fail(e.to_string()))?;
        k.mask_invalid(&mut depth);
        let color = self
            .color_for(&entry.path, depth.width, depth.height)
            .map_err(fail)?;
        Ok(Frame {
            depth,
            intrinsics: k.intrinsics,
            color,
            frame_number: index as u64,
            timestamp_s: entry
                .timestamp_s
                .unwrap_or(index as f64 / self.nominal_fps_for_synthesis()),
            origin,
        })
    }

    /// The colour image of the frame at `path`, registered to its `width` × `height` depth.
    fn color_for(
        &self,
        path: &Path,
        width: u32,
        height: u32,
    ) -> Result<Option<exograsp_core::ColorImage>, String> {
        if !self.options.color.wanted() {
            return Ok(None);
        }
        match find_color_for(path) {
            Some(c) => read_color_registered(&c, width, height)
                .map(Some)
                .map_err(|e| format!("colour image: {e}")),
            None if self.options.color == ColorMode::Require => {
                let looked: Vec<String> = color_candidates(path)
                    .iter()
                    .filter_map(|c| c.file_name().map(|n| n.to_string_lossy().into_owned()))
                    .collect();
                Err(format!(
                    "no colour image beside it (colour is required); looked for {}",
                    if looked.is_empty() {
                        "nothing: the file name has no `depth` to replace by `color`".into()
                    } else {
                        looked.join(", ")
                    }
                ))
            }
            None => Ok(None),
        }
    }

    fn nominal_fps_for_synthesis(&self) -> f64 {
        self.options.fps.unwrap_or(DEFAULT_FPS)
    }
}

impl DepthSource for FolderSource {
    fn next_frame(&mut self) -> Result<Option<Frame>, SourceError> {
        if self.next >= self.frames.len() {
            return Ok(None);
        }
        let index = self.next;
        self.next += 1;
        self.load(index).map(Some)
    }

    /// The `fps` option, else the mean rate of `timestamps.txt`, else [`DEFAULT_FPS`].
    fn nominal_fps(&self) -> Option<f64> {
        Some(self.nominal_fps)
    }
}

enum Timestamps {
    Named(Vec<(String, f64)>),
    Plain(Vec<f64>),
}

fn parse_timestamps(path: &Path, text: &str) -> Result<Timestamps, IoError> {
    let bad = |line: usize, message: String| IoError::Timestamps {
        path: path.to_path_buf(),
        line,
        message,
    };
    let number = |s: &str| s.parse::<f64>().ok().filter(|t| t.is_finite());
    let mut named = Vec::new();
    let mut plain = Vec::new();
    let mut last: Option<f64> = None;
    for (i, raw) in text.lines().enumerate() {
        let line_no = i + 1;
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = line.split_whitespace().collect();
        let t = match fields.as_slice() {
            [t] => {
                let t = number(t).ok_or_else(|| {
                    bad(line_no, format!("'{t}': expected a timestamp in seconds"))
                })?;
                plain.push(t);
                t
            }
            // `exograsp record`'s form: `FILENAME FRAME_NUMBER TIMESTAMP_S` (the frame number
            // is the source's; the folder numbers its frames 0, 1, 2 …).
            [a, n, b] if n.parse::<u64>().is_ok() && number(b).is_some() && number(a).is_none() => {
                let t = number(b).unwrap_or_default();
                if Path::new(a).is_absolute() || a.split(['/', '\\']).any(|c| c == "..") {
                    return Err(bad(
                        line_no,
                        format!("'{a}': expected a file name inside the folder"),
                    ));
                }
                named.push(((*a).to_owned(), t));
                t
            }
            [a, b] => {
                let (name, t) = match (number(a), number(b)) {
                    (_, Some(t)) => (*a, t),
                    (Some(t), None) => (*b, t),
                    (None, None) => {
                        return Err(bad(
                            line_no,
                            format!("'{line}': expected `FILENAME TIMESTAMP_S`"),
                        ))
                    }
                };
                // TUM lists `depth/NAME.png`: relative paths inside the folder are fine.
                if Path::new(name).is_absolute() || name.split(['/', '\\']).any(|c| c == "..") {
                    return Err(bad(
                        line_no,
                        format!("'{name}': expected a file name inside the folder"),
                    ));
                }
                named.push((name.to_owned(), t));
                t
            }
            _ => {
                return Err(bad(
                    line_no,
                    format!("'{line}': expected `FILENAME TIMESTAMP_S` or `TIMESTAMP_S`"),
                ))
            }
        };
        if !named.is_empty() && !plain.is_empty() {
            return Err(bad(
                line_no,
                "mixes `FILENAME TIMESTAMP_S` and `TIMESTAMP_S` lines; expected one form".into(),
            ));
        }
        if let Some(prev) = last {
            if t <= prev {
                return Err(bad(
                    line_no,
                    format!("timestamp {t} s is not after the previous {prev} s; expected increasing timestamps"),
                ));
            }
        }
        last = Some(t);
    }
    if named.is_empty() && plain.is_empty() {
        return Err(bad(0, "no timestamps; expected one line per frame".into()));
    }
    Ok(if named.is_empty() {
        Timestamps::Plain(plain)
    } else {
        Timestamps::Named(named)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::atomic::Overwrite;
    use crate::depth::write_depth_png;
    use exograsp_core::DepthImage;

    const K: &str = r#"[{"files": "*_depth.png", "width": 4, "height": 3, "fx": 5, "fy": 5,
        "cx": 1.5, "cy": 1, "mm_per_unit": 0.5, "invalid": [0, 9]}]"#;

    fn depth(w: u32, h: u32, v: u16) -> DepthImage {
        DepthImage {
            width: w,
            height: h,
            depth_unit_m: 0.001,
            data: vec![v; (w * h) as usize],
        }
    }

    fn folder(frames: &[(&str, u32, u32, u16)]) -> tempfile::TempDir {
        let dir = tempfile::tempdir().unwrap();
        for (name, w, h, v) in frames {
            write_depth_png(dir.path().join(name), &depth(*w, *h, *v), Overwrite::Refuse).unwrap();
        }
        std::fs::write(dir.path().join("intrinsics.json"), K).unwrap();
        dir
    }

    fn drain(src: &mut FolderSource) -> Vec<Result<Frame, SourceError>> {
        let mut out = Vec::new();
        loop {
            match src.next_frame() {
                Ok(None) => return out,
                Ok(Some(f)) => out.push(Ok(f)),
                Err(e) => out.push(Err(e)),
            }
        }
    }

    #[test]
    fn frames_in_order_with_intrinsics_unit_and_synthetic_timestamps() {
        let dir = folder(&[("f10_depth.png", 4, 3, 100), ("f2_depth.png", 4, 3, 9)]);
        let mut src = FolderSource::open(dir.path(), FolderOptions::default()).unwrap();
        assert_eq!(src.nominal_fps(), Some(DEFAULT_FPS));
        assert_eq!(src.len(), 2);
        let frames: Vec<Frame> = drain(&mut src).into_iter().map(Result::unwrap).collect();
        assert_eq!(frames.len(), 2);
        assert!(frames[0].origin.ends_with("f2_depth.png"));
        assert_eq!(frames[0].frame_number, 0);
        assert_eq!(frames[1].frame_number, 1);
        assert_eq!(frames[0].timestamp_s, 0.0);
        assert!((frames[1].timestamp_s - 1.0 / 30.0).abs() < 1e-12);
        // mm_per_unit 0.5 overrides the PNG's stored 1 mm; value 9 is listed invalid.
        assert_eq!(frames[1].depth.depth_unit_m, 0.0005);
        assert_eq!(frames[0].depth.valid_pixels(), 0);
        assert_eq!(frames[1].depth.data[0], 100);
        assert_eq!(frames[0].intrinsics.fx, 5.0);
        // Stays at the end.
        assert!(src.next_frame().unwrap().is_none());
    }

    #[test]
    fn fps_option_and_unit_override() {
        let dir = folder(&[("a_depth.png", 4, 3, 7), ("b_depth.png", 4, 3, 7)]);
        let options = FolderOptions {
            fps: Some(10.0),
            depth_unit_m: Some(0.0001),
            ..Default::default()
        };
        let mut src = FolderSource::open(dir.path(), options).unwrap();
        assert_eq!(src.nominal_fps(), Some(10.0));
        let frames: Vec<Frame> = drain(&mut src).into_iter().map(Result::unwrap).collect();
        assert!((frames[1].timestamp_s - 0.1).abs() < 1e-12);
        assert_eq!(frames[1].depth.depth_unit_m, 0.0001);
        for bad in [0.0, -1.0, f64::NAN] {
            let options = FolderOptions {
                fps: Some(bad),
                ..Default::default()
            };
            assert!(FolderSource::open(dir.path(), options).is_err());
        }
    }

    #[test]
    fn bad_frames_are_recoverable_errors_naming_the_file() {
        let dir = folder(&[
            ("a_depth.png", 4, 3, 7),
            ("b_depth.png", 5, 3, 7),
            ("d_depth.png", 4, 3, 7),
        ]);
        std::fs::write(dir.path().join("c_depth.png"), b"not a png").unwrap();
        let mut src = FolderSource::open(dir.path(), FolderOptions::default()).unwrap();
        let got = drain(&mut src);
        assert_eq!(got.len(), 4);
        assert!(got[0].is_ok() && got[3].is_ok());
        assert_eq!(got[3].as_ref().unwrap().frame_number, 3);
        let e = got[1].as_ref().unwrap_err();
        assert!(e.recoverable && e.origin.ends_with("b_depth.png"), "{e}");
        assert!(
            e.message.contains("4x3") && e.message.contains("5x3"),
            "{e}"
        );
        let e = got[2].as_ref().unwrap_err();
        assert!(
            e.recoverable && e.to_string().contains("c_depth.png"),
            "{e}"
        );
        assert!(e.message.contains("not a readable PNG"), "{e}");
    }

    #[test]
    fn named_timestamps_define_the_stream_and_report_missing_frames() {
        let dir = folder(&[("a_depth.png", 4, 3, 7), ("c_depth.png", 4, 3, 7)]);
        std::fs::write(
            dir.path().join(TIMESTAMPS_FILE),
            "# file time\nc_depth.png 100.5\n\nb_depth.png 100.6\n100.7 a_depth.png\n",
        )
        .unwrap();
        let mut src = FolderSource::open(dir.path(), FolderOptions::default()).unwrap();
        assert!((src.nominal_fps().unwrap() - 10.0).abs() < 1e-9);
        let got = drain(&mut src);
        assert_eq!(got.len(), 3);
        let f0 = got[0].as_ref().unwrap();
        assert!(f0.origin.ends_with("c_depth.png") && f0.timestamp_s == 100.5);
        let e = got[1].as_ref().unwrap_err();
        assert!(
            e.recoverable && e.origin.ends_with("b_depth.png") && e.message.contains("missing"),
            "{e}"
        );
        let f2 = got[2].as_ref().unwrap();
        assert_eq!((f2.frame_number, f2.timestamp_s), (2, 100.7));
    }

    #[test]
    fn timestamps_as_exograsp_record_writes_them() {
        let dir = folder(&[("a_depth.png", 4, 3, 7), ("b_depth.png", 4, 3, 7)]);
        std::fs::write(
            dir.path().join(TIMESTAMPS_FILE),
            "# file frame_number timestamp_s\nb_depth.png 17 0.5\na_depth.png 18 0.6\n",
        )
        .unwrap();
        let mut src = FolderSource::open(dir.path(), FolderOptions::default()).unwrap();
        let got: Vec<(String, u64, f64)> = drain(&mut src)
            .into_iter()
            .map(|f| {
                let f = f.unwrap();
                (f.origin, f.frame_number, f.timestamp_s)
            })
            .collect();
        assert!(got[0].0.ends_with("b_depth.png") && got[1].0.ends_with("a_depth.png"));
        assert_eq!((got[0].1, got[0].2, got[1].1, got[1].2), (0, 0.5, 1, 0.6));
    }

    #[test]
    fn plain_timestamps_apply_in_order() {
        let dir = folder(&[("a_depth.png", 4, 3, 7), ("b_depth.png", 4, 3, 7)]);
        std::fs::write(dir.path().join(TIMESTAMPS_FILE), "0.25\n0.5\n").unwrap();
        let mut src = FolderSource::open(dir.path(), FolderOptions::default()).unwrap();
        let ts: Vec<f64> = drain(&mut src)
            .into_iter()
            .map(|f| f.unwrap().timestamp_s)
            .collect();
        assert_eq!(ts, [0.25, 0.5]);
        std::fs::write(dir.path().join(TIMESTAMPS_FILE), "0.25\n").unwrap();
        let msg = FolderSource::open(dir.path(), FolderOptions::default())
            .unwrap_err()
            .to_string();
        assert!(msg.contains("1 timestamps for 2 frames"), "{msg}");
    }

    #[test]
    fn malformed_timestamps_are_errors_with_line_numbers() {
        let p = Path::new("d/timestamps.txt");
        let cases = [
            ("1\n2\n2\n", ":3:", "not after"),
            ("1\nx\n", ":2:", "expected a timestamp"),
            ("a.png 1\n2\n", ":2:", "mixes"),
            ("a.png b.png\n", ":1:", "FILENAME TIMESTAMP_S"),
            ("a b c\n", ":1:", "expected"),
            ("a.png x 1\n", ":1:", "expected"),
            ("../a.png 1\n", ":1:", "inside the folder"),
            ("# nothing\n", ":0:", "no timestamps"),
            ("nan\n", ":1:", "expected a timestamp"),
        ];
        for (text, line, want) in cases {
            let msg = match parse_timestamps(p, text) {
                Ok(_) => panic!("{text:?} parsed"),
                Err(e) => e.to_string(),
            };
            assert!(msg.contains(line) && msg.contains(want), "{text:?}: {msg}");
        }
    }

    #[test]
    fn missing_intrinsics_is_a_recoverable_frame_error() {
        let dir = folder(&[("a_depth.png", 4, 3, 7)]);
        std::fs::remove_file(dir.path().join("intrinsics.json")).unwrap();
        let mut src = FolderSource::open(dir.path(), FolderOptions::default()).unwrap();
        let e = src.next_frame().unwrap_err();
        assert!(e.recoverable && e.message.contains("no intrinsics"), "{e}");
        // An explicit intrinsics file that does not parse is fatal at open.
        let bad = dir.path().join("k.json");
        std::fs::write(&bad, "{}").unwrap();
        let options = FolderOptions {
            intrinsics: Some(bad),
            ..Default::default()
        };
        let msg = FolderSource::open(dir.path(), options)
            .unwrap_err()
            .to_string();
        assert!(
            msg.contains("k.json") && msg.contains("unknown intrinsics form"),
            "{msg}"
        );
    }

    #[test]
    fn the_uois_fixture_folder() {
        let d = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/uois_lab_tabletop");
        let mut src = FolderSource::open(&d, FolderOptions::default()).unwrap();
        assert_eq!(src.len(), 9);
        let f = src.next_frame().unwrap().unwrap();
        assert_eq!(
            (f.depth.width, f.depth.height, f.depth.depth_unit_m),
            (640, 480, 0.001)
        );
        assert_eq!(f.depth.valid_pixels(), 282_851);
        assert_eq!(f.intrinsics.fx, 612.937);
        let c = f.color.expect("the fixture has colour");
        assert_eq!((c.width, c.height), (640, 480));
    }

    #[test]
    fn colour_beside_a_frame_is_read_registered_or_refused_naming_the_file() {
        use crate::color::write_color_png;
        use exograsp_core::ColorImage;
        let dir = folder(&[
            ("a_depth.png", 4, 3, 7),
            ("b_depth.png", 4, 3, 7),
            ("c_depth.png", 4, 3, 7),
            ("d_depth.png", 4, 3, 7),
            ("e_depth.png", 4, 3, 7),
        ]);
        let rgb = |w: u32, h: u32| ColorImage::new(w, h, vec![90; (3 * w * h) as usize]).unwrap();
        let p = dir.path();
        write_color_png(p.join("a_color.png"), &rgb(4, 3), Overwrite::Refuse).unwrap();
        // The same view at twice the resolution: resampled onto the depth grid.
        write_color_png(p.join("b_color.png"), &rgb(8, 6), Overwrite::Refuse).unwrap();
        // Another aspect ratio cannot be registered by scaling.
        write_color_png(p.join("c_color.png"), &rgb(4, 4), Overwrite::Refuse).unwrap();
        // Greyscale where colour is expected.
        write_depth_png(p.join("d_color.png"), &depth(4, 3, 1), Overwrite::Refuse).unwrap();
        let mut src = FolderSource::open(p, FolderOptions::default()).unwrap();
        let got = drain(&mut src);
        assert_eq!(got[0].as_ref().unwrap().color, Some(rgb(4, 3)));
        assert_eq!(got[1].as_ref().unwrap().color, Some(rgb(4, 3)));
        let e = got[2].as_ref().unwrap_err();
        assert!(
            e.recoverable && e.message.contains("c_color.png") && e.message.contains("aspect"),
            "{e}"
        );
        let e = got[3].as_ref().unwrap_err();
        assert!(
            e.message.contains("d_color.png") && e.message.contains("greyscale"),
            "{e}"
        );
        // No colour beside e: depth only, unless colour is required.
        assert_eq!(got[4].as_ref().unwrap().color, None);
        let required = FolderOptions {
            color: ColorMode::Require,
            ..Default::default()
        };
        let got = drain(&mut FolderSource::open(p, required).unwrap());
        let e = got[4].as_ref().unwrap_err();
        assert!(
            e.message.contains("no colour image") && e.message.contains("e_color.jpg"),
            "{e}"
        );
        // Off: nothing is read, bad colour files included.
        let off = FolderOptions {
            color: ColorMode::Off,
            ..Default::default()
        };
        let got = drain(&mut FolderSource::open(p, off).unwrap());
        assert!(got.iter().all(|f| f.as_ref().unwrap().color.is_none()));
    }
}
