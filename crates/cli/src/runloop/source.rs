//! Frame feeds for the loop: a frame folder, a RealSense recording, or approach frames rendered
//! live by `exograsp-sim`; each frame carries the time it is due (its playback schedule) and, for
//! the simulator, the ground truth.

use std::path::PathBuf;

use exograsp_io::folder::{FolderOptions, FolderSource};
use exograsp_io::source::{DepthSource, Frame, SourceError, StreamStats};
use exograsp_sim::catalogue::{object_by_name, object_set};
use exograsp_sim::{
    d415_intrinsics, ApproachConfig, ApproachSequence, ApproachSpec, SceneConfig, SensorModel,
};

/// Default playback rate of frame folders, Hz (the paper's camera rate).
pub const DEFAULT_FOLDER_FPS: f64 = 10.0;

/// What the simulator knows about a frame (none for recorded data).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct FrameTruth {
    /// Name of the ground-truth eq. 14 target (nearest eligible visible centroid), if any.
    pub target_name: Option<String>,
    /// z of the ground-truth target's visible centroid, mm (what eq. 15 gates).
    pub target_z_mm: Option<f64>,
    /// The approached object.
    pub approached_name: String,
    /// Camera → approached object's centre, mm.
    pub approached_distance_mm: f64,
}

/// A frame and when it is due.
#[derive(Debug, Clone)]
pub struct FeedFrame {
    /// The frame.
    pub frame: Frame,
    /// Due time on the playback schedule, s from the start of the stream.
    pub due_s: f64,
    /// Ground truth (simulator only).
    pub truth: Option<FrameTruth>,
}

/// A stream of frames with their schedule.
pub trait FrameFeed {
    /// The next frame, `Ok(None)` at the end; a recoverable error skips one frame.
    fn next_frame(&mut self) -> Result<Option<FeedFrame>, SourceError>;

    /// The live stream's counters so far, if the source is a live camera.
    fn stream_stats(&self) -> Option<StreamStats> {
        None
    }
}

/// A live-rendered approach sequence (`sim:approach[:OBJECT]`).
#[derive(Debug, Clone, PartialEq)]
pub struct SimSpec {
    /// The approached object (catalogue name).
    pub object: String,
    /// Seed of the scene, trajectory and sensor noise.
    pub seed: u64,
    /// Frames of the approach.
    pub frames: usize,
    /// Frame rate, Hz.
    pub fps: f64,
    /// Image size, px.
    pub width: u32,
    /// Image size, px.
    pub height: u32,
    /// After the approach the camera stays at the last pose for this long, s (the user holds
    /// the object); frames keep coming at `fps`.
    pub dwell_s: f64,
    /// Fewest visible pixels for an object to be the ground truth's target: the detector's
    /// `target.min_cluster_points` × `cloud.decimation`² (`exograsp_sim::min_target_px` of the
    /// run's own detector configuration).
    pub min_target_px: usize,
}

/// A source, as given on the command line; opened where it is read (the producer thread).
#[derive(Debug, Clone, PartialEq)]
pub enum FeedSpec {
    /// A frame folder.
    Folder {
        /// The directory.
        dir: PathBuf,
        /// Intrinsics file for every frame.
        intrinsics: Option<PathBuf>,
        /// Depth unit override, m.
        depth_unit_m: Option<f64>,
    },
    /// A RealSense recording (`bag:FILE`, `.bag` or `.db3`).
    Recording(String),
    /// Live-rendered approach frames.
    Sim(SimSpec),
}

impl FeedSpec {
    /// Parses `--source`: `dir:PATH` or a plain directory, `bag:FILE`, `sim:approach[:OBJECT]`.
    pub fn parse(spec: &str, sim: SimSpec) -> anyhow::Result<FeedSpec> {
        if let Some(rest) = spec.strip_prefix("sim:") {
            let (kind, object) = rest.split_once(':').unwrap_or((rest, ""));
            anyhow::ensure!(
                kind == "approach",
                "--source {spec}: unknown simulator source `{kind}`; expected `sim:approach` or \
                 `sim:approach:OBJECT`"
            );
            let object = if object.is_empty() {
                sim.object.clone()
            } else {
                object.to_string()
            };
            object_by_name(&object).map_err(|e| anyhow::anyhow!("--source {spec}: {e}"))?;
            return Ok(FeedSpec::Sim(SimSpec { object, ..sim }));
        }
        if spec.starts_with("bag:") {
            anyhow::ensure!(
                spec.len() > 4,
                "--source bag: needs a file, e.g. bag:recording.bag"
            );
            return Ok(FeedSpec::Recording(spec.to_string()));
        }
        // Live cameras and librealsense playback: `open_source` parses the rest (and says so
        // when the binary was built without the `realsense` feature).
        if spec == "realsense"
            || spec.starts_with("realsense:")
            || spec.starts_with("realsense?")
            || spec.starts_with("realsense-bag:")
        {
            return Ok(FeedSpec::Recording(spec.to_string()));
        }
        let dir = spec.strip_prefix("dir:").unwrap_or(spec);
        anyhow::ensure!(
            !dir.is_empty(),
            "--source dir: needs a directory, e.g. dir:frames/"
        );
        let path = PathBuf::from(dir);
        anyhow::ensure!(
            path.is_dir(),
            "--source {spec}: not a directory; expected a frame folder (`dir:PATH` or PATH), \
             `bag:FILE`, `sim:approach[:OBJECT]`, `realsense[:SERIAL][?OPTIONS]` or \
             `realsense-bag:FILE`"
        );
        Ok(FeedSpec::Folder {
            dir: path,
            intrinsics: None,
            depth_unit_m: None,
        })
    }

    /// Opens the feed; `fps` overrides the source's own timestamps (frame n is due at n/fps).
    pub fn open(&self, fps: Option<f64>) -> anyhow::Result<Box<dyn FrameFeed>> {
        Ok(match self {
            FeedSpec::Folder {
                dir,
                intrinsics,
                depth_unit_m,
            } => {
                let src = FolderSource::open(
                    dir,
                    FolderOptions {
                        intrinsics: intrinsics.clone(),
                        depth_unit_m: *depth_unit_m,
                        fps: Some(fps.unwrap_or(DEFAULT_FOLDER_FPS)),
                    },
                )?;
                Box::new(Scheduled::new(Box::new(src), fps))
            }
            FeedSpec::Recording(spec) => {
                let src = exograsp_recording::open_source(spec)?;
                Box::new(Scheduled::new(src, fps))
            }
            FeedSpec::Sim(s) => Box::new(SimFeed::new(s)?),
        })
    }

    /// A short description for messages and the log.
    pub fn describe(&self) -> String {
        match self {
            FeedSpec::Folder { dir, .. } => format!("dir:{}", dir.display()),
            FeedSpec::Recording(s) => s.clone(),
            FeedSpec::Sim(s) => format!(
                "sim:approach:{} (seed {}, {} frames + {} s dwell at {} fps, {}x{})",
                s.object, s.seed, s.frames, s.dwell_s, s.fps, s.width, s.height
            ),
        }
    }
}

/// A [`DepthSource`] with a playback schedule: frame n at n/fps, or at its own timestamp
/// relative to the first frame.
struct Scheduled {
    src: Box<dyn DepthSource>,
    fps: Option<f64>,
    index: u64,
    first_ts: Option<f64>,
}

impl Scheduled {
    fn new(src: Box<dyn DepthSource>, fps: Option<f64>) -> Self {
        Self {
            src,
            fps,
            index: 0,
            first_ts: None,
        }
    }
}

impl FrameFeed for Scheduled {
    fn next_frame(&mut self) -> Result<Option<FeedFrame>, SourceError> {
        let n = self.index;
        self.index += 1;
        let Some(frame) = self.src.next_frame()? else {
            return Ok(None);
        };
        let due_s = match self.fps {
            Some(fps) => n as f64 / fps,
            None => {
                let t0 = *self.first_ts.get_or_insert(frame.timestamp_s);
                (frame.timestamp_s - t0).max(0.0)
            }
        };
        Ok(Some(FeedFrame {
            frame,
            due_s,
            truth: None,
        }))
    }

    fn stream_stats(&self) -> Option<StreamStats> {
        self.src.stream_stats()
    }
}

/// Approach frames rendered on demand.
struct SimFeed {
    spec: ApproachSpec,
    seq: ApproachSequence,
    next: usize,
    fps: f64,
    name: String,
}

impl SimFeed {
    fn new(s: &SimSpec) -> anyhow::Result<Self> {
        let object = object_by_name(&s.object)?;
        let pool = object_set("all")?;
        let approach = ApproachConfig {
            frames: s.frames,
            fps: s.fps,
            ..ApproachConfig::default()
        };
        approach
            .validate()
            .map_err(|e| anyhow::anyhow!("simulated approach (--frames, --fps): {e}"))?;
        anyhow::ensure!(
            s.dwell_s.is_finite() && s.dwell_s >= 0.0,
            "--sim-dwell-s: expected a finite number of seconds >= 0, got {}",
            s.dwell_s
        );
        let spec = ApproachSpec {
            scene: SceneConfig {
                pool,
                min_objects: 1,
                ..SceneConfig::default()
            },
            approach,
            sensor: SensorModel::d415(),
            intrinsics: d415_intrinsics(s.width, s.height)
                .map_err(|e| anyhow::anyhow!("--sim-size: {e}"))?,
            min_visible_px: s.min_target_px,
            seed: s.seed,
            approached: vec![object],
        };
        let mut seq = spec.sequence(0)?;
        // Dwell: the camera stays at the final pose (the user holds the object).
        let dwell = (s.dwell_s * s.fps).round() as usize;
        if let (Some(&pose), Some(&t_last)) = (seq.poses.last(), seq.times_s.last()) {
            for k in 1..=dwell {
                seq.poses.push(pose);
                seq.times_s.push(t_last + k as f64 / s.fps);
            }
        }
        Ok(Self {
            name: spec.sequence_name(0),
            spec,
            seq,
            next: 0,
            fps: s.fps,
        })
    }
}

impl FrameFeed for SimFeed {
    fn next_frame(&mut self) -> Result<Option<FeedFrame>, SourceError> {
        let i = self.next;
        if i >= self.seq.poses.len() {
            return Ok(None);
        }
        self.next += 1;
        let origin = format!("sim:{}#{i}", self.name);
        let f = self.spec.frame(0, &self.seq, i).map_err(|e| SourceError {
            origin: origin.clone(),
            message: e.to_string(),
            recoverable: false,
        })?;
        let truth = f.truth.sequence.as_ref().map(|s| FrameTruth {
            target_name: f.truth.target.as_ref().map(|t| t.name.clone()),
            target_z_mm: f.truth.target.as_ref().map(|t| t.z_mm),
            approached_name: s.approached_name.clone(),
            approached_distance_mm: s.camera_to_object_mm,
        });
        let due_s = i as f64 / self.fps;
        Ok(Some(FeedFrame {
            frame: Frame {
                depth: f.depth,
                intrinsics: self.spec.intrinsics,
                frame_number: i as u64,
                timestamp_s: due_s,
                origin,
            },
            due_s,
            truth,
        }))
    }
}
