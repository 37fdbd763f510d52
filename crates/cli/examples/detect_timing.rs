//! Per-frame speed of `Detector::detect` on folders of real depth frames: every frame loaded
//! first (no file I/O in the timed region), `--warmup` passes over the set, then each frame
//! detected `--repeat` times in a row; every call is one sample. Prints, per set, the median,
//! p99 (nearest rank) and largest time per frame as a table and, with `--out FILE`, as JSON.
//!
//! One thread; pin it to one core with `taskset -c 0` (`scripts/bench/real_scenes.sh` does).
//!
//! `cargo run --release -p exograsp --example detect_timing -- [--repeat R] [--warmup W]
//! [--set KEY=VALUE]... [--out FILE] DIR...`

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;
use clap::Parser;
use exograsp_core::{Detector, NoClock};
use exograsp_io::source::ColorMode;
use exograsp_runtime::detect::load_frame_with_color;
use exograsp_runtime::DetectorSources;

#[derive(Parser)]
#[command(about = "Per-frame time of Detector::detect on folders of depth frames")]
struct Args {
    /// Timed calls per frame.
    #[arg(long, default_value_t = 20)]
    repeat: usize,
    /// Untimed passes over each set first.
    #[arg(long, default_value_t = 2)]
    warmup: usize,
    /// Override one detector parameter (repeatable), as for `exograsp detect --set`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Named detector configuration (`default`, `paper`).
    #[arg(long)]
    preset: Option<String>,
    /// Write the figures as JSON here (replaced if it exists).
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
    /// Colour beside the frames (`auto`, `off`, `require`), as for `exograsp detect --color`; it
    /// is handed to the detector (timed with it) when the detector's colour step is on.
    #[arg(long, default_value = "auto")]
    color: ColorMode,
    /// Folders of depth frames (intrinsics beside them, as for `exograsp detect`).
    #[arg(value_name = "DIR", required = true)]
    dirs: Vec<PathBuf>,
}

/// The q-quantile by the nearest-rank method of sorted values (NaN when there are none).
fn nearest_rank(sorted: &[f64], q: f64) -> f64 {
    exograsp_core::quantiles::percentile_sorted(sorted, q).unwrap_or(f64::NAN)
}

fn main() -> anyhow::Result<()> {
    let a = Args::parse();
    anyhow::ensure!(a.repeat >= 1, "--repeat: expected at least 1");
    let cfg = DetectorSources {
        preset: a.preset.clone(),
        file: None,
        settings: a.set.clone(),
    }
    .resolve()?
    .config;
    let mut sets = Vec::new();
    println!(
        "{:<40} {:>6} {:>9} {:>9} {:>9} {:>9} {:>9}",
        "set", "frames", "size", "median", "p99", "max", "samples"
    );
    for dir in &a.dirs {
        let paths = exograsp_io::list_depth_frames(dir)?;
        let frames = paths
            .iter()
            .map(|p| {
                load_frame_with_color(None, p, None, a.color)
                    .map_err(|e| anyhow::anyhow!(e))
                    .with_context(|| format!("loading {}", p.display()))
            })
            .collect::<anyhow::Result<Vec<_>>>()?;
        let mut det = Detector::new(cfg.clone())?;
        for _ in 0..a.warmup {
            for (depth, intr, color) in &frames {
                det.detect_with_color(depth, color.as_ref().map(|c| c.view()), intr, &mut NoClock)?;
            }
        }
        let mut samples = Vec::with_capacity(frames.len() * a.repeat);
        let mut per_frame = Vec::with_capacity(frames.len());
        for ((depth, intr, color), path) in frames.iter().zip(&paths) {
            let mut mine = Vec::with_capacity(a.repeat);
            let color = color.as_ref().map(|c| c.view());
            for _ in 0..a.repeat {
                let t0 = Instant::now();
                let d = det.detect_with_color(depth, color, intr, &mut NoClock)?;
                let ms = t0.elapsed().as_secs_f64() * 1e3;
                std::hint::black_box(&d);
                mine.push(ms);
            }
            samples.extend_from_slice(&mine);
            mine.sort_by(f64::total_cmp);
            per_frame.push(serde_json::json!({
                "frame": path.file_name().map(|n| n.to_string_lossy().into_owned()),
                "median_ms": nearest_rank(&mine, 0.5),
                "max_ms": mine[mine.len() - 1],
            }));
        }
        samples.sort_by(f64::total_cmp);
        let (w, h) = frames
            .first()
            .map_or((0, 0), |(d, _, _)| (d.width, d.height));
        let median = nearest_rank(&samples, 0.5);
        let p99 = nearest_rank(&samples, 0.99);
        let max = samples[samples.len() - 1];
        println!(
            "{:<40} {:>6} {:>9} {:>9.3} {:>9.3} {:>9.3} {:>9}",
            dir.display(),
            frames.len(),
            format!("{w}x{h}"),
            median,
            p99,
            max,
            samples.len()
        );
        sets.push(serde_json::json!({
            "dir": dir.display().to_string(),
            "frames": frames.len(),
            "width": w,
            "height": h,
            "repeat": a.repeat,
            "warmup": a.warmup,
            "samples": samples.len(),
            "median_ms": median,
            "p99_ms": p99,
            "max_ms": max,
            "per_frame": per_frame,
        }));
    }
    if let Some(p) = &a.out {
        let v = serde_json::json!({ "settings": a.set, "preset": a.preset, "sets": sets });
        std::fs::write(p, serde_json::to_string_pretty(&v)? + "\n")
            .with_context(|| format!("writing {}", p.display()))?;
    }
    Ok(())
}
