//! `exograsp detect`: Algorithm 1 on recorded depth frames, one JSON object per frame on stdout
//! (JSON Lines). The schema is documented in the README ("Output of `exograsp detect`").
//! `--rerun` / `--rerun-save FILE.rrd` (binaries built with `--features rerun`) also stream
//! every stage of every frame to Rerun, on the `frame` timeline (the frame's position in the
//! input, from 0).

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use exograsp_core::{ColorImage, DepthImage, DetectConfig, Detector, Intrinsics};
use exograsp_io::intrinsics::IntrinsicsFile;
use exograsp_io::source::Frame;
use exograsp_io::{read_intrinsics, Overwrite};
// The frame loading and JSON line live in the runtime library (shared with the Python
// bindings).
pub use exograsp_runtime::detect::{detection_json, error_json, load_frame_with_color, WallClock};
use serde_json::Value;

use crate::viz::{open_detect, DetectViz, RerunArgs};

/// How frames are read and which parameters apply: shared by the commands that run the detector
/// on files (`detect`, `render`).
#[derive(clap::Args)]
pub struct FrameOptions {
    #[command(flatten)]
    pub detector: super::config::DetectorArgs,
    /// Intrinsics JSON (RealSense, Open3D or the project's shared form). Without it,
    /// `NAME.json` or `intrinsics.json` beside each frame is used.
    #[arg(long, value_name = "FILE")]
    pub intrinsics: Option<PathBuf>,
    /// Metres per depth unit, overriding the intrinsics file and the PNG's own metadata
    /// (default 0.001).
    #[arg(long, value_name = "M")]
    pub depth_unit: Option<f64>,
}

impl FrameOptions {
    /// The detector configuration (`--config`, `--set`), validated.
    pub fn config(&self) -> anyhow::Result<DetectConfig> {
        if let Some(u) = self.depth_unit {
            anyhow::ensure!(
                u.is_finite() && u > 0.0,
                "--depth-unit: expected metres per depth unit (> 0), got {u}"
            );
        }
        self.detector.resolve()
    }

    /// The `--intrinsics` file, if one was given.
    pub fn intrinsics_file(&self) -> anyhow::Result<Option<IntrinsicsFile>> {
        Ok(match &self.intrinsics {
            Some(p) => Some(read_intrinsics(p)?),
            None => None,
        })
    }
}

/// Arguments of `exograsp detect`.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub frames_from: FrameOptions,
    /// Write a 16-bit label PNG per frame here (0 none, 1 plane, 2 noise, 3 + k cluster k).
    #[arg(long, value_name = "DIR")]
    pub labels_out: Option<PathBuf>,
    /// Replace label files that already exist in --labels-out, and an existing --rerun-save
    /// file.
    #[arg(long)]
    pub overwrite: bool,
    #[command(flatten)]
    pub rerun: RerunArgs,
    /// Read frames from a source instead of files (the one `--source` grammar).
    #[arg(long, value_name = "SRC", conflicts_with = "frames", help = super::args::SOURCE_HELP)]
    pub source: Option<String>,
    /// Colour beside each frame (`NAME_color.png|jpg` beside `NAME_depth.png`, or a source's
    /// colour stream aligned to depth): `auto` (where there is one), `off` (depth only) or
    /// `require` (a frame without colour is an error). Used by the detector's colour step
    /// (`color.mode = "boundary"`); the paper's depth-only detector ignores it.
    #[arg(long, value_name = "MODE", default_value = "auto")]
    pub color: exograsp_io::source::ColorMode,
    /// Depth frames: 16-bit PNG or .npy (uint16 / float32 metres); a directory means every
    /// depth image in it, in natural order.
    #[arg(value_name = "FRAME")]
    pub frames: Vec<PathBuf>,
}

/// Where the results of each frame go besides stdout.
struct Outputs<'a> {
    labels: Option<(&'a Path, Overwrite)>,
    label_buf: Vec<u16>,
    viz: Option<&'a DetectViz>,
    /// Frames come from one `--source` stream: label files are named by their index in it.
    stream_index: bool,
}

/// One frame to detect on: its name (a path or a source's origin), depth, registered colour and
/// intrinsics.
struct FrameIn<'a> {
    name: &'a str,
    depth: &'a DepthImage,
    color: Option<&'a ColorImage>,
    intrinsics: &'a Intrinsics,
}

/// Runs the detector on frame `index` and writes its label image and Rerun log if asked.
fn run_one(
    det: &mut Detector,
    clock: &mut WallClock,
    index: u64,
    frame: FrameIn<'_>,
    outputs: &mut Outputs<'_>,
) -> Result<Value, String> {
    let FrameIn {
        name,
        depth,
        color,
        intrinsics,
    } = frame;
    let d = det
        .detect_with_color(depth, color.map(ColorImage::view), intrinsics, clock)
        .map_err(|e| format!("{name}: {e}"))?;
    if let Some(v) = outputs.viz {
        v.frame(index, det, depth, intrinsics, &d)
            .map_err(|e| format!("{name}: {e:#}"))?;
    }
    let label_buf = &mut outputs.label_buf;
    if let Some((dir, overwrite)) = outputs.labels {
        det.label_image(depth, label_buf);
        let out = label_path(dir, name, outputs.stream_index.then_some(index));
        exograsp_io::labels::write_label_png_with(
            &out,
            depth.width,
            depth.height,
            label_buf,
            overwrite,
        )
        .map_err(|e| match overwrite {
            Overwrite::Refuse if out.exists() => {
                format!("{e} (pass --overwrite to replace label files)")
            }
            _ => e.to_string(),
        })?;
    }
    Ok(detection_json(name, &d))
}

/// The label image `detect --labels-out DIR` writes for the frame `name`: `STEM_labels.png` for
/// a depth file; for frame `index` of a `--source` stream (whose frames share one origin, e.g.
/// `bag:FILE#12`, `realsense:SERIAL#345`, and whose frame numbers may restart after a reconnect)
/// `STEM_NNNNNN_labels.png` with the index in the stream. Characters other than letters, digits,
/// `.`, `-` and `_` become `_`.
fn label_path(dir: &Path, name: &str, index: Option<u64>) -> std::path::PathBuf {
    let file = match index {
        Some(_) => name.rsplit_once('#').map_or(name, |(f, _)| f),
        None => name,
    };
    let stem: String = Path::new(file)
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "frame".into())
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "._-".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    match index {
        Some(i) => dir.join(format!("{stem}_{i:06}_labels.png")),
        None => dir.join(format!("{stem}_labels.png")),
    }
}

/// Where `detect` reads its frames.
enum Input {
    /// `--source SPEC`.
    Source(Box<dyn exograsp_io::source::DepthSource>),
    /// Depth images, directories expanded.
    Paths(Vec<std::path::PathBuf>),
}

/// Runs `exograsp detect`.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let cfg = args.frames_from.config()?;
    let given = args.frames_from.intrinsics_file()?;
    // The input first: nothing is created (label folder, .rrd) for a run that has no frames.
    let input = match &args.source {
        Some(spec) => {
            let sim = exograsp_runtime::source::SimSpec {
                min_target_px: exograsp_sim::min_target_px(&cfg),
                ..Default::default()
            };
            let spec =
                exograsp_runtime::source::SourceSpec::parse(spec, &sim)?.with_color(args.color)?;
            Input::Source(spec.open(None)?)
        }
        None => {
            anyhow::ensure!(
                !args.frames.is_empty(),
                "no frames given: pass depth images or directories (or --source)"
            );
            // Errors for a path that does not exist or a folder without depth images.
            Input::Paths(exograsp_io::frames::expand_frame_args(&args.frames)?)
        }
    };
    let mut det = Detector::new(cfg)?;
    // Two frames that would write the same label file, and label files of an earlier run, are
    // refused before any frame.
    if let (Some(dir), Input::Paths(paths)) = (&args.labels_out, &input) {
        let mut seen = std::collections::HashMap::new();
        let mut existing = Vec::new();
        for p in paths {
            let label = label_path(dir, &p.display().to_string(), None);
            if !args.overwrite && label.exists() {
                existing.push(label.clone());
            }
            if let Some(other) = seen.insert(label.clone(), p) {
                anyhow::bail!(
                    "--labels-out {}: {} and {} would both write {}; label them in separate runs \
                     (or rename one)",
                    dir.display(),
                    other.display(),
                    p.display(),
                    label.display()
                );
            }
        }
        if let Some(first) = existing.first() {
            anyhow::bail!(
                "--labels-out {}: {} of the {} label files already exist (first: {}); pass \
                 --overwrite to replace them, or choose another folder",
                dir.display(),
                existing.len(),
                paths.len(),
                first.display()
            );
        }
    }
    let labels_dir = match &args.labels_out {
        Some(d) => {
            std::fs::create_dir_all(d).with_context(|| format!("creating {}", d.display()))?;
            Some(d.as_path())
        }
        None => None,
    };
    let overwrite = if args.overwrite {
        Overwrite::Allow
    } else {
        Overwrite::Refuse
    };
    let labels = labels_dir.map(|d| (d, overwrite));
    let viz = open_detect(&args.rerun, args.overwrite)?;
    let mut outputs = Outputs {
        labels,
        label_buf: Vec::new(),
        viz: viz.as_ref(),
        stream_index: matches!(input, Input::Source(_)),
    };
    let mut index: u64 = 0;
    let mut clock = WallClock::start();
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    let mut failed = 0usize;
    let emit =
        |out: &mut std::io::BufWriter<std::io::StdoutLock>, v: Value| -> anyhow::Result<()> {
            serde_json::to_writer(&mut *out, &v)?;
            out.write_all(b"\n")?;
            out.flush()?;
            Ok(())
        };

    match input {
        Input::Source(mut src) => loop {
            match src.next_frame() {
                Ok(Some(Frame {
                    mut depth,
                    intrinsics,
                    color,
                    origin,
                    ..
                })) => {
                    if let Some(u) = args.frames_from.depth_unit {
                        depth.depth_unit_m = u;
                    }
                    let frame = FrameIn {
                        name: &origin,
                        depth: &depth,
                        color: color.as_ref(),
                        intrinsics: &intrinsics,
                    };
                    let v = run_one(&mut det, &mut clock, index, frame, &mut outputs)
                        .unwrap_or_else(|e| {
                            failed += 1;
                            error_json(&origin, &e)
                        });
                    emit(&mut out, v)?;
                    index += 1;
                }
                Ok(None) => break,
                Err(e) => {
                    failed += 1;
                    emit(&mut out, error_json(&e.origin, &e.message))?;
                    if !e.recoverable {
                        break;
                    }
                }
            }
        },
        Input::Paths(paths) => {
            let bar = if paths.len() > 1 && std::io::stderr().is_terminal() {
                let b = indicatif::ProgressBar::new(paths.len() as u64);
                b.set_style(
                    indicatif::ProgressStyle::with_template(
                        "{bar:40} {pos}/{len} frames {elapsed} (eta {eta})",
                    )
                    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
                );
                Some(b)
            } else {
                None
            };
            for path in &paths {
                let name = path.display().to_string();
                let loaded = load_frame_with_color(
                    given.as_ref(),
                    path,
                    args.frames_from.depth_unit,
                    args.color,
                );
                let v = match loaded {
                    Ok((depth, intr, color)) => {
                        let frame = FrameIn {
                            name: &name,
                            depth: &depth,
                            color: color.as_ref(),
                            intrinsics: &intr,
                        };
                        run_one(&mut det, &mut clock, index, frame, &mut outputs).unwrap_or_else(
                            |e| {
                                failed += 1;
                                error_json(&name, &e)
                            },
                        )
                    }
                    Err(e) => {
                        failed += 1;
                        error_json(&name, &e)
                    }
                };
                emit(&mut out, v)?;
                index += 1;
                if let Some(b) = &bar {
                    b.inc(1);
                }
            }
            if let Some(b) = bar {
                b.finish_and_clear();
            }
        }
    }
    if let Some(v) = viz {
        v.finish()?;
    }
    if failed > 0 {
        eprintln!(
            "exograsp detect: {failed} frame(s) could not be processed (see their JSON lines)"
        );
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}
