//! `exograsp record`: saves any depth source as a frame folder.
//!
//! The folder holds one 16-bit PNG per frame (`frame_000000_depth.png`, … in stream order, the
//! depth unit in a `depth_unit_m` text chunk), `intrinsics.json` in RealSense form (`width`,
//! `height`, `fx`, `fy`, `ppx`, `ppy`, `depth_scale` in metres per unit) and `timestamps.txt`
//! (`file frame_number timestamp_s` per frame, the source's own numbers and clock). A frame with
//! colour (a recording's colour stream aligned to depth, a folder's colour images) keeps it as
//! `frame_000000_color.png` (8-bit RGB, registered to the depth image), which a frame folder reads
//! back as the frame's colour.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{bail, Context};
use exograsp_core::Intrinsics;
use exograsp_io::{write_atomic, write_color_png, write_depth_png, Overwrite};

/// Arguments.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub source: super::args::SourceArgs,
    /// Output folder; created if absent, refused if it exists and is not empty.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Stop after this many frames.
    #[arg(long, value_name = "N")]
    pub max_frames: Option<u64>,
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    if args.source.source.starts_with("sim:") {
        eprintln!(
            "exograsp record: note: only the depth frames of --source {} are saved; `exograsp \
             sim approach --out DIR` writes simulated sequences with their ground truth",
            args.source.source
        );
    }
    // The folder is checked first and made only once the source is open: a bad source leaves
    // nothing behind.
    let create = check_out_dir(&args.out)?;
    let mut source = exograsp_runtime::source::open(&args.source.source, &Default::default())
        .map_err(|e| anyhow::anyhow!("{e}"))
        .with_context(|| format!("opening source `{}`", args.source.source))?;
    if create {
        std::fs::create_dir_all(&args.out)
            .with_context(|| format!("{}: cannot create the output folder", args.out.display()))?;
    }

    let mut intrinsics: Option<(Intrinsics, f64)> = None;
    let mut timestamps = String::from("# file frame_number timestamp_s\n");
    let mut saved: u64 = 0;
    let mut failure: Option<String> = None;
    while args.max_frames.is_none_or(|max| saved < max) {
        let frame = match source.next_frame() {
            Ok(Some(frame)) => frame,
            Ok(None) => break,
            Err(e) => {
                failure = Some(e.to_string());
                break;
            }
        };
        let unit = frame.depth.depth_unit_m;
        match intrinsics {
            None => intrinsics = Some((frame.intrinsics, unit)),
            Some((k, u)) if k != frame.intrinsics || u != unit => {
                failure = Some(format!(
                    "{}: intrinsics or depth unit changed mid-stream (a frame folder has one \
                     intrinsics.json)",
                    frame.origin
                ));
                break;
            }
            Some(_) => {}
        }
        let name = format!("frame_{saved:06}_depth.png");
        write_depth_png(args.out.join(&name), &frame.depth, Overwrite::Refuse).with_context(
            || format!("saving frame {} from {}", frame.frame_number, frame.origin),
        )?;
        if let Some(c) = &frame.color {
            let color_name = format!("frame_{saved:06}_color.png");
            write_color_png(args.out.join(&color_name), c, Overwrite::Refuse).with_context(
                || {
                    format!(
                        "saving the colour of frame {} from {}",
                        frame.frame_number, frame.origin
                    )
                },
            )?;
        }
        // `{}` of an f64 is its shortest round-trip decimal: the timestamp is kept exactly.
        let _ = writeln!(
            timestamps,
            "{name} {} {}",
            frame.frame_number, frame.timestamp_s
        );
        saved += 1;
    }

    if let Some((k, unit)) = intrinsics {
        let json = serde_json::json!({
            "width": k.width,
            "height": k.height,
            "fx": k.fx,
            "fy": k.fy,
            "ppx": k.cx,
            "ppy": k.cy,
            "depth_scale": unit,
        });
        let text = serde_json::to_string_pretty(&json)? + "\n";
        write_atomic(
            &args.out.join("intrinsics.json"),
            text.as_bytes(),
            Overwrite::Refuse,
        )?;
        write_atomic(
            &args.out.join("timestamps.txt"),
            timestamps.as_bytes(),
            Overwrite::Refuse,
        )?;
    }
    match (failure, saved) {
        (Some(e), 0) => bail!("{e}; no frames were saved"),
        (Some(e), n) => bail!(
            "{e}; the {n} frames before it were saved in {}",
            args.out.display()
        ),
        (None, 0) => bail!("source `{}` gave no frames", args.source.source),
        (None, n) => {
            eprintln!("exograsp: recorded {n} frames to {}", args.out.display());
            Ok(ExitCode::SUCCESS)
        }
    }
}

/// Whether `out` must be created (absent) or can be used as is (empty); a folder that is not
/// empty is refused.
fn check_out_dir(out: &Path) -> anyhow::Result<bool> {
    match std::fs::read_dir(out) {
        Ok(mut entries) => {
            if entries.next().is_some() {
                bail!(
                    "{}: output folder is not empty (refusing to mix recordings; choose a new or \
                     empty folder)",
                    out.display()
                );
            }
            Ok(false)
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(true),
        Err(e) => Err(e).with_context(|| format!("{}: not a usable output folder", out.display())),
    }
}
