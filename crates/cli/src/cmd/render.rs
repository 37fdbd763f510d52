//! `exograsp render`: see what the detector sees. Per frame, a PNG overlay (labels over the
//! shaded depth image, cluster outlines, PCA centroids, the target, its distance, τ and S_{t+1});
//! with `--ply`, one PLY point cloud per stage; with `--figure`, a grid of per-object
//! reconstructions in the form of the paper's Fig. 6.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use exograsp_core::{DepthImage, Detector, Intrinsics, NoClock};
use exograsp_io::intrinsics::IntrinsicsFile;
use exograsp_io::{write_atomic, Overwrite};
use exograsp_viz::figure::object_tile;
use exograsp_viz::{
    render_figure, render_overlay, stage_points, write_ply, FigureOptions, FigureTile, OverlayInfo,
    OverlayStyle, Stage,
};

/// Arguments of `exograsp render`.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub frames_from: super::detect::FrameOptions,
    /// Output directory (created if missing): `NAME_overlay.png` per frame, and with --ply
    /// `NAME_cloud.ply`, `NAME_plane.ply`, `NAME_residual.ply`, `NAME_clusters.ply`.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Also write the point cloud of each stage as PLY (x y z in mm, camera frame; colour; label).
    #[arg(long)]
    pub ply: bool,
    /// Also write a grid of per-object reconstructions (paper Fig. 6 form) to this PNG: the
    /// target of every frame (or every cluster, with --figure-all-clusters).
    #[arg(long, value_name = "FILE.png")]
    pub figure: Option<PathBuf>,
    /// In --figure, one tile per cluster instead of one per target.
    #[arg(long, requires = "figure")]
    pub figure_all_clusters: bool,
    /// Tiles per row of --figure.
    #[arg(long, default_value_t = 5, value_name = "N")]
    pub figure_columns: u32,
    /// Edge of a --figure tile, pixels.
    #[arg(long, default_value_t = 240, value_name = "PX")]
    pub figure_tile_px: u32,
    /// Shrink the overlays by this integer factor (box filter), e.g. 2 for README images.
    #[arg(long, default_value_t = 1, value_name = "N")]
    pub downscale: u32,
    /// Replace output files that already exist.
    #[arg(long)]
    pub overwrite: bool,
    /// Depth frames: 16-bit PNG or .npy; a directory means every depth image in it.
    #[arg(value_name = "FRAME", required = true)]
    pub frames: Vec<PathBuf>,
}

/// Loads one frame file with its intrinsics and colour, if it has one beside it (as `exograsp
/// detect` does).
fn load_frame(
    given: Option<&IntrinsicsFile>,
    path: &Path,
    depth_unit: Option<f64>,
) -> anyhow::Result<(DepthImage, Intrinsics, Option<exograsp_core::ColorImage>)> {
    super::detect::load_frame_with_color(
        given,
        path,
        depth_unit,
        exograsp_io::source::ColorMode::Auto,
    )
    .map_err(|e| anyhow::anyhow!(e))
}

fn stem_of(path: &Path) -> String {
    path.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "frame".into())
}

/// A short caption name: the stem without a trailing `_depth` / `.depth` / `-depth`.
fn short_name(stem: &str) -> &str {
    for suffix in ["_depth", ".depth", "-depth"] {
        if let Some(s) = stem.strip_suffix(suffix) {
            return s;
        }
    }
    stem
}

/// Runs `exograsp render`.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let cfg = args.frames_from.config()?;
    anyhow::ensure!(
        (1..=16).contains(&args.downscale),
        "--downscale: expected an integer factor in 1..=16, got {}",
        args.downscale
    );
    anyhow::ensure!(
        (1..=64).contains(&args.figure_columns),
        "--figure-columns: expected 1..=64, got {}",
        args.figure_columns
    );
    anyhow::ensure!(
        (32..=2048).contains(&args.figure_tile_px),
        "--figure-tile-px: expected 32..=2048, got {}",
        args.figure_tile_px
    );
    let given = args.frames_from.intrinsics_file()?;
    let paths = exograsp_io::frames::expand_frame_args(&args.frames)?;
    anyhow::ensure!(
        !paths.is_empty(),
        "no depth images found in the given directories"
    );
    // Plan every output first: no two frames may write the same file, and nothing existing is
    // replaced without --overwrite (checked before any work, so a refusal leaves no partial run).
    let mut by_stem: HashMap<String, &Path> = HashMap::new();
    let mut planned: Vec<PathBuf> = Vec::new();
    for p in &paths {
        let stem = stem_of(p);
        if let Some(prev) = by_stem.insert(stem.clone(), p) {
            anyhow::bail!(
                "{} and {} would both write {stem}_overlay.png; render them into separate --out directories",
                prev.display(),
                p.display()
            );
        }
        planned.push(args.out.join(format!("{stem}_overlay.png")));
        if args.ply {
            for s in Stage::ALL {
                planned.push(args.out.join(format!("{stem}_{}.ply", s.name())));
            }
        }
    }
    if let Some(f) = &args.figure {
        planned.push(f.clone());
    }
    let overwrite = if args.overwrite {
        Overwrite::Allow
    } else {
        Overwrite::Refuse
    };
    if overwrite == Overwrite::Refuse {
        if let Some(existing) = planned.iter().find(|p| p.exists()) {
            anyhow::bail!(
                "{} exists; refusing to overwrite it (pass --overwrite)",
                existing.display()
            );
        }
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;

    let tau_mm = cfg.control.tau_mm;
    let mut det = Detector::new(cfg)?;
    let style = OverlayStyle::default();
    let mut labels = Vec::new();
    let mut tiles: Vec<FigureTile> = Vec::new();
    let mut failed = 0usize;
    let write = |path: &Path, bytes: &[u8]| -> anyhow::Result<()> {
        write_atomic(path, bytes, overwrite)?;
        println!("{}", path.display());
        Ok(())
    };
    for path in &paths {
        let name = path.display().to_string();
        let stem = stem_of(path);
        let result = (|| -> anyhow::Result<()> {
            let (depth, intr, color) =
                load_frame(given.as_ref(), path, args.frames_from.depth_unit)?;
            let color = color.as_ref().map(|c| c.view());
            let d = det.detect_with_color(&depth, color, &intr, &mut NoClock)?;
            det.label_image(&depth, &mut labels);
            let info = OverlayInfo {
                title: short_name(&stem).to_string(),
                tau_mm: Some(tau_mm),
            };
            let img = render_overlay(&depth, &intr, &labels, &d, &info, &style)?
                .downscaled(args.downscale);
            write(
                &args.out.join(format!("{stem}_overlay.png")),
                &img.encode_png()?,
            )?;
            if args.ply {
                for s in Stage::ALL {
                    let pts = stage_points(&det, d.status, s);
                    let comment = format!(
                        "exograsp render: {name}, stage {}\nunits mm, camera frame: x right, y down, z forward\n\
                         label: 0 none, 1 plane, 2 noise, 3+k cluster k",
                        s.name()
                    );
                    write(
                        &args.out.join(format!("{stem}_{}.ply", s.name())),
                        &write_ply(&pts, &comment),
                    )?;
                }
            }
            if args.figure.is_some() {
                let ids: Vec<u32> = if args.figure_all_clusters {
                    d.clusters.iter().map(|c| c.id).collect()
                } else {
                    d.target.iter().map(|t| t.id).collect()
                };
                for id in ids {
                    let dist = d
                        .clusters
                        .iter()
                        .find(|c| c.id == id)
                        .map(|c| {
                            let g = c.centroid_mm;
                            (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt()
                        })
                        .unwrap_or(0.0);
                    let caption = format!("{} #{id} {dist:.0}MM", short_name(&stem));
                    if let Some(t) = object_tile(det.cloud(), det.point_labels(), &d, id, caption) {
                        tiles.push(t);
                    }
                }
            }
            Ok(())
        })();
        if let Err(e) = result {
            failed += 1;
            eprintln!("exograsp render: {name}: {e:#}");
        }
    }
    if let Some(f) = &args.figure {
        if tiles.is_empty() {
            eprintln!(
                "exograsp render: no objects found in any frame; {} not written",
                f.display()
            );
            failed += 1;
        } else {
            let opts = FigureOptions {
                tile_px: args.figure_tile_px,
                columns: args.figure_columns,
                ..FigureOptions::default()
            };
            write(f, &render_figure(&tiles, &opts).encode_png()?)?;
        }
    }
    if failed > 0 {
        eprintln!("exograsp render: {failed} problem(s), see above");
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}
