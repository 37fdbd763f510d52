//! Files: 16-bit PNGs (written by `exograsp-io`, so depth PNGs carry its depth-unit text chunk),
//! ground-truth JSON, intrinsics JSON, and whole sets written in parallel. This is the only
//! module of the crate that does I/O.
//!
//! Layout of a scene set (`exograsp sim scenes --out DIR`):
//! ```text
//! DIR/intrinsics.json          {"width","height","fx","fy","ppx","ppy","depth_scale":0.001}
//! DIR/manifest.json            generator, seed and every parameter of the set
//! DIR/scene_NNNN_depth.png     16-bit grey, depth in mm, 0 = no depth
//! DIR/scene_NNNN_label.png     16-bit grey, 0 none, 1 table, 2 floor/background, 10+k object k
//! DIR/scene_NNNN_gt.json       ground truth (crate::truth::GroundTruth)
//! ```
//! An approach set (`exograsp sim approach --out DIR`) has `DIR/manifest.json` and one directory
//! per sequence, `DIR/seq_NNN_OBJECT/`, holding `intrinsics.json` and `frame_NNNN_{depth,label}.png`,
//! `frame_NNNN_gt.json`. A set from real captures (`--from-real`) is laid out the same way; its
//! manifest lists the captures, their objects, every sequence's path and the draws rejected.

use std::fs;
use std::path::{Path, PathBuf};

use exograsp_core::Intrinsics;
use exograsp_io::{write_atomic, write_depth_png, write_label_png, Overwrite};
use serde::Serialize;

use crate::error::SimError;
use crate::real::{NoPath, RealSequence, RealSpec};
use crate::{ApproachSpec, Frame, ScenesSpec};

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> SimError + '_ {
    move |source| SimError::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn write_file(path: &Path, bytes: &[u8]) -> Result<(), SimError> {
    Ok(write_atomic(path, bytes, Overwrite::Allow)?)
}

fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<(), SimError> {
    let mut bytes = serde_json::to_vec_pretty(value).map_err(|e| SimError::Io {
        path: path.to_path_buf(),
        source: std::io::Error::other(e),
    })?;
    bytes.push(b'\n');
    write_file(path, &bytes)
}

/// Creates `dir` (and parents) or checks that it is empty; with `force` an existing non-empty
/// directory is accepted and files in it of the same names are replaced (atomically). The set
/// writers below replace files, so call this first.
pub fn prepare_output_dir(dir: &Path, force: bool) -> Result<(), SimError> {
    if dir.exists() {
        if !dir.is_dir() {
            return Err(SimError::Io {
                path: dir.to_path_buf(),
                source: std::io::Error::other("exists and is not a directory"),
            });
        }
        let non_empty = fs::read_dir(dir).map_err(io_err(dir))?.next().is_some();
        if non_empty && !force {
            return Err(SimError::OutputNotEmpty {
                path: dir.to_path_buf(),
            });
        }
        Ok(())
    } else {
        fs::create_dir_all(dir).map_err(io_err(dir))
    }
}

/// RealSense-form intrinsics file content.
#[derive(Serialize)]
struct IntrinsicsFile {
    width: u32,
    height: u32,
    fx: f64,
    fy: f64,
    ppx: f64,
    ppy: f64,
    depth_scale: f64,
}

/// Writes `DIR/intrinsics.json` in the RealSense form
/// `{"width","height","fx","fy","ppx","ppy","depth_scale"}`.
pub fn write_intrinsics(dir: &Path, intr: &Intrinsics, depth_unit_m: f64) -> Result<(), SimError> {
    write_json(
        &dir.join("intrinsics.json"),
        &IntrinsicsFile {
            width: intr.width,
            height: intr.height,
            fx: intr.fx,
            fy: intr.fy,
            ppx: intr.cx,
            ppy: intr.cy,
            depth_scale: depth_unit_m,
        },
    )
}

/// Writes `NAME_depth.png`, `NAME_label.png` and `NAME_gt.json` of a frame into `dir`.
pub fn write_frame(dir: &Path, frame: &Frame) -> Result<(), SimError> {
    let name = &frame.truth.frame;
    write_depth_png(
        dir.join(format!("{name}_depth.png")),
        &frame.depth,
        Overwrite::Allow,
    )?;
    write_label_png(
        dir.join(format!("{name}_label.png")),
        frame.depth.width,
        frame.depth.height,
        &frame.label,
    )?;
    write_json(&dir.join(format!("{name}_gt.json")), &frame.truth)
}

/// What a set writer produced.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Written {
    /// Frames written.
    pub frames: usize,
}

/// Runs `job(i)` for i in 0..n on up to `threads` threads (round-robin), stopping at the first
/// error. The results do not depend on the thread count.
fn parallel(
    n: usize,
    threads: usize,
    job: &(dyn Fn(usize) -> Result<(), SimError> + Sync),
) -> Result<(), SimError> {
    let threads = threads.clamp(1, n.max(1));
    let failed = std::sync::atomic::AtomicBool::new(false);
    let results: Vec<Result<(), SimError>> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..threads)
            .map(|t| {
                let failed = &failed;
                s.spawn(move || {
                    let mut i = t;
                    while i < n && !failed.load(std::sync::atomic::Ordering::Relaxed) {
                        if let Err(e) = job(i) {
                            failed.store(true, std::sync::atomic::Ordering::Relaxed);
                            return Err(e);
                        }
                        i += threads;
                    }
                    Ok(())
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| {
                h.join().unwrap_or_else(|_| {
                    Err(SimError::Io {
                        path: PathBuf::new(),
                        source: std::io::Error::other("a worker thread panicked"),
                    })
                })
            })
            .collect()
    });
    results.into_iter().collect()
}

/// Manifest of a set (`manifest.json`).
#[derive(Serialize)]
struct Manifest<'a, C: Serialize> {
    generator: &'static str,
    version: &'static str,
    kind: &'static str,
    seed: u64,
    count: usize,
    intrinsics: &'a Intrinsics,
    sensor: &'a crate::SensorModel,
    min_visible_px: usize,
    config: C,
}

/// Writes `count` scenes of `spec` into `dir` (which [`prepare_output_dir`] must have accepted),
/// on `threads` threads.
pub fn write_scenes(
    dir: &Path,
    spec: &ScenesSpec,
    count: usize,
    threads: usize,
) -> Result<Written, SimError> {
    write_intrinsics(dir, &spec.intrinsics, spec.sensor.depth_unit_m)?;
    write_json(
        &dir.join("manifest.json"),
        &Manifest {
            generator: "exograsp-sim",
            version: env!("CARGO_PKG_VERSION"),
            kind: "scenes",
            seed: spec.seed,
            count,
            intrinsics: &spec.intrinsics,
            sensor: &spec.sensor,
            min_visible_px: spec.min_visible_px,
            config: &spec.scene,
        },
    )?;
    parallel(count, threads, &|i| write_frame(dir, &spec.frame(i)?))?;
    Ok(Written { frames: count })
}

/// Writes every sequence of `spec` into `dir/seq_NNN_OBJECT/` on `threads` threads.
pub fn write_approach(
    dir: &Path,
    spec: &ApproachSpec,
    threads: usize,
) -> Result<Written, SimError> {
    #[derive(Serialize)]
    struct Config<'a> {
        scene: &'a crate::SceneConfig,
        approach: &'a crate::ApproachConfig,
        sequences: Vec<String>,
        /// Frames of each sequence (the protocols other than `approach` vary in length).
        sequence_frames: Vec<usize>,
    }
    let sequences: Vec<String> = (0..spec.approached.len())
        .map(|i| spec.sequence_name(i))
        .collect();
    let seqs = (0..spec.approached.len())
        .map(|i| spec.sequence(i))
        .collect::<Result<Vec<_>, _>>()?;
    let sequence_frames: Vec<usize> = seqs.iter().map(|s| s.poses.len()).collect();
    write_json(
        &dir.join("manifest.json"),
        &Manifest {
            generator: "exograsp-sim",
            version: env!("CARGO_PKG_VERSION"),
            kind: "approach",
            seed: spec.seed,
            count: spec.approached.len(),
            intrinsics: &spec.intrinsics,
            sensor: &spec.sensor,
            min_visible_px: spec.min_visible_px,
            config: Config {
                scene: &spec.scene,
                approach: &spec.approach,
                sequences: sequences.clone(),
                sequence_frames: sequence_frames.clone(),
            },
        },
    )?;
    for name in &sequences {
        let d = dir.join(name);
        fs::create_dir_all(&d).map_err(io_err(&d))?;
        write_intrinsics(&d, &spec.intrinsics, spec.sensor.depth_unit_m)?;
    }
    // Job j is frame j − starts[s] of the sequence s whose range holds it.
    let starts: Vec<usize> = sequence_frames
        .iter()
        .scan(0, |acc, &n| {
            let s = *acc;
            *acc += n;
            Some(s)
        })
        .collect();
    let total: usize = sequence_frames.iter().sum();
    parallel(total, threads, &|j| {
        let s = starts.partition_point(|&st| st <= j) - 1;
        write_frame(
            &dir.join(&sequences[s]),
            &spec.frame(s, &seqs[s], j - starts[s])?,
        )
    })?;
    Ok(Written { frames: total })
}

/// What [`write_real`] produced.
#[derive(Debug, Clone, PartialEq)]
pub struct RealWritten {
    /// Sequences written.
    pub sequences: usize,
    /// Frames written.
    pub frames: usize,
    /// Targets for which no acceptable path was found.
    pub not_drawn: Vec<NoPath>,
}

/// Writes every sequence of a set from real captures into `dir/seq_NNN_OBJECT/` on `threads`
/// threads; targets without an acceptable path are listed in the manifest and skipped.
pub fn write_real(dir: &Path, spec: &RealSpec, threads: usize) -> Result<RealWritten, SimError> {
    spec.validate()?;
    let n = spec.targets.len();
    let slots: Vec<std::sync::Mutex<Option<Result<RealSequence, NoPath>>>> =
        (0..n).map(|_| std::sync::Mutex::new(None)).collect();
    parallel(n, threads, &|i| {
        let drawn = spec.sequence(i)?;
        if let Ok(mut slot) = slots[i].lock() {
            *slot = Some(drawn);
        }
        Ok(())
    })?;
    let mut drawn: Vec<(usize, RealSequence)> = Vec::new();
    let mut not_drawn = Vec::new();
    for (i, slot) in slots.into_iter().enumerate() {
        match slot.into_inner().ok().flatten() {
            Some(Ok(seq)) => drawn.push((i, seq)),
            Some(Err(no)) => not_drawn.push(no),
            None => {}
        }
    }
    write_json(
        &dir.join("manifest.json"),
        &real_manifest(spec, &drawn, &not_drawn),
    )?;
    for (i, _) in &drawn {
        let d = dir.join(spec.sequence_name(*i));
        fs::create_dir_all(&d).map_err(io_err(&d))?;
        write_intrinsics(&d, &spec.intrinsics, spec.sensor.depth_unit_m)?;
    }
    let starts: Vec<usize> = drawn
        .iter()
        .scan(0, |acc, (_, s)| {
            let start = *acc;
            *acc += s.frames();
            Some(start)
        })
        .collect();
    let total: usize = drawn.iter().map(|(_, s)| s.frames()).sum();
    parallel(total, threads, &|j| {
        let s = starts.partition_point(|&st| st <= j) - 1;
        let (i, seq) = &drawn[s];
        write_frame(
            &dir.join(spec.sequence_name(*i)),
            &spec.frame(*i, seq, j - starts[s])?,
        )
    })?;
    Ok(RealWritten {
        sequences: drawn.len(),
        frames: total,
        not_drawn,
    })
}

/// The manifest of a set from real captures.
fn real_manifest(
    spec: &RealSpec,
    drawn: &[(usize, RealSequence)],
    not_drawn: &[NoPath],
) -> serde_json::Value {
    let captures: Vec<serde_json::Value> = spec
        .captures
        .iter()
        .map(|c| {
            serde_json::json!({
                "set": c.set,
                "name": c.name,
                "labels": c.convention,
                "width": c.intrinsics.width,
                "height": c.intrinsics.height,
                "points": c.points.len(),
                "objects": c.objects.iter().map(|o| serde_json::json!({
                    "name": o.name,
                    "label": o.label,
                    "source": o.source,
                    "points": o.range.len(),
                    "extent_mm": o.extent_m.map(|e| (e * 1000.0).round()),
                    "approachable": o.approachable(),
                })).collect::<Vec<_>>(),
            })
        })
        .collect();
    let sequences: Vec<serde_json::Value> = drawn
        .iter()
        .map(|(i, s)| {
            let c = &spec.captures[s.target.capture];
            serde_json::json!({
                "name": spec.sequence_name(*i),
                "source": format!("{}/{}", c.set, c.name),
                "object": c.objects[s.target.object].name,
                "protocol": s.path.protocol,
                "frames": s.frames(),
                "near_mm": (s.path.near_m * 1000.0 * 10.0).round() / 10.0,
                "stop": s.path.stop,
                "reach_s": s.path.reach_s,
                "view_angle_deg": (s.path.view_angle_deg * 10.0).round() / 10.0,
                "max_unseen_share": (s.max_unseen_share * 1000.0).round() / 1000.0,
                "rejected": s.rejected,
            })
        })
        .collect();
    let missing: Vec<serde_json::Value> = not_drawn
        .iter()
        .map(|m| {
            let c = &spec.captures[m.target.capture];
            serde_json::json!({
                "source": format!("{}/{}", c.set, c.name),
                "object": c.objects[m.target.object].name,
                "rejected": m.rejected,
            })
        })
        .collect();
    serde_json::json!({
        "generator": "exograsp-sim",
        "version": env!("CARGO_PKG_VERSION"),
        "kind": "approach_real",
        "seed": spec.seed,
        "count": drawn.len(),
        "intrinsics": spec.intrinsics,
        "sensor": spec.sensor,
        "min_visible_px": spec.min_visible_px,
        "config": {
            "real": spec.config,
            "captures": captures,
            "sequences": sequences,
            "not_drawn": missing,
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{d415_intrinsics, SceneConfig, SensorModel};

    #[test]
    fn written_files_read_back_with_exograsp_io() {
        let dir = tempfile::tempdir().unwrap();
        let spec = ScenesSpec {
            scene: SceneConfig::default(),
            sensor: SensorModel::d415(),
            intrinsics: d415_intrinsics(96, 72).unwrap(),
            min_visible_px: 10,
            seed: 9,
        };
        prepare_output_dir(dir.path(), false).unwrap();
        write_scenes(dir.path(), &spec, 3, 2).unwrap();
        assert!(matches!(
            prepare_output_dir(dir.path(), false),
            Err(SimError::OutputNotEmpty { .. })
        ));
        prepare_output_dir(dir.path(), true).unwrap();
        let intr_file = exograsp_io::read_intrinsics(dir.path().join("intrinsics.json")).unwrap();
        let frame_path = dir.path().join("scene_0001_depth.png");
        let (intr, unit) = intr_file.for_frame(&frame_path).unwrap();
        assert_eq!(intr, spec.intrinsics);
        assert_eq!(unit, Some(0.001));
        let frame = spec.frame(1).unwrap();
        let depth = exograsp_io::read_depth(&frame_path, None).unwrap();
        assert_eq!(depth.data, frame.depth.data);
        assert_eq!(depth.depth_unit_m, 0.001);
        let labels = exograsp_io::read_label_png(dir.path().join("scene_0001_label.png")).unwrap();
        assert_eq!(labels.labels, frame.label);
        let text = std::fs::read_to_string(dir.path().join("scene_0001_gt.json")).unwrap();
        let gt: crate::GroundTruth = serde_json::from_str(&text).unwrap();
        assert_eq!(gt, frame.truth);
    }
}
