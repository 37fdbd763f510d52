//! Depth sources, one `--source` grammar for every command (`detect`, `record`, `run`, `demo`):
//!
//! | spec | source |
//! |---|---|
//! | `dir:PATH[?color=MODE]` or a plain directory `PATH` | a frame folder (`exograsp_io::folder`) |
//! | `bag:FILE[?color=MODE]` | a RealSense recording, `.bag` or `.db3` (pure Rust) |
//! | `realsense[:SERIAL][?OPTIONS]`, `realsense-bag:FILE` | librealsense (feature `realsense`) |
//! | `sim:approach[:OBJECT][?KEY=VALUE&…]` | an approach sequence rendered live by `exograsp-sim` |
//! | `zenoh[:KEYEXPR][?OPTIONS]` | frames from `exograsp node camera` (feature `zenoh`; options in `exograsp_net::session`) |
//!
//! Colour: every source reads colour registered to depth where it has it (a folder's
//! `NAME_color.png|jpg`, a recording's or camera's colour stream aligned to depth) into
//! `Frame::color`; `color=off` reads depth only, `color=require` makes a frame without colour an
//! error (`exograsp_io::source::ColorMode`). A live camera takes `color=` among its options.
//!
//! The simulator's keys: `seed`, `frames`, `fps`, `size` (`WIDTHxHEIGHT`), `dwell_s`; what is not
//! given comes from the caller's [`SimSpec`] defaults (for `run`, its `--seed`, `--sim-frames`,
//! `--fps`, `--sim-size`, `--sim-dwell-s` flags).
//!
//! Every source is an [`exograsp_io::source::DepthSource`]; the simulator's ground truth is a
//! side channel ([`SimSource::last_truth`]). The run loop reads sources through a [`Feed`], which
//! adds the playback schedule (when each frame is due) and carries the truth with the frame.

use std::path::PathBuf;

use exograsp_io::folder::{FolderOptions, FolderSource};
use exograsp_io::source::{
    split_path_options, ColorMode, DepthSource, Frame, SourceError, StreamStats,
};
use exograsp_sim::catalogue::{object_by_name, object_set};
use exograsp_sim::{
    d415_intrinsics, ApproachConfig, ApproachSource, ApproachSpec, GroundTruth, Phase, Protocol,
    SceneConfig, SensorModel,
};

/// Default playback rate of frame folders and of the simulator, Hz (the paper's camera rate).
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
    /// Camera → approached object's centre, mm (`pass-by`, `rest`: the nearest object's).
    pub approached_distance_mm: f64,
    /// The sequence's protocol.
    pub protocol: Protocol,
    /// What the hand does in this frame.
    pub phase: Phase,
    /// The frame's whole ground truth (objects in the camera frame, the table plane).
    #[serde(skip)]
    pub ground_truth: std::sync::Arc<GroundTruth>,
}

impl FrameTruth {
    /// The summary of a frame's ground truth (`None` for a frame of no sequence).
    pub fn of(gt: GroundTruth) -> Option<FrameTruth> {
        let s = gt.sequence.as_ref()?;
        Some(FrameTruth {
            target_name: gt.target.as_ref().map(|t| t.name.clone()),
            target_z_mm: gt.target.as_ref().map(|t| t.z_mm),
            approached_name: s.approached_name.clone(),
            approached_distance_mm: s.camera_to_object_mm,
            protocol: s.protocol,
            phase: s.phase,
            ground_truth: std::sync::Arc::new(gt.clone()),
        })
    }
}

/// A frame of a [`Feed`] and when it is due.
#[derive(Debug, Clone)]
pub struct FeedFrame {
    /// The frame.
    pub frame: Frame,
    /// Due time on the playback schedule, s from the start of the stream.
    pub due_s: f64,
    /// Ground truth (simulator only).
    pub truth: Option<FrameTruth>,
}

/// A live-rendered approach sequence (`sim:approach[:OBJECT][?…]`).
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
    /// What the hand does (`approach`: the RSR approach; `grasp`: the paper's whole protocol;
    /// `withdraw`, `pass-by`, `rest`).
    pub protocol: Protocol,
    /// Other objects on the table (min, max).
    pub distractors: (usize, usize),
    /// The approached object is not the nearest one at the start.
    pub approached_not_nearest: bool,
}

impl Default for SimSpec {
    fn default() -> Self {
        Self {
            object: "banana".into(),
            seed: 0,
            frames: 100,
            fps: DEFAULT_FOLDER_FPS,
            width: 640,
            height: 480,
            dwell_s: 0.0,
            min_target_px: exograsp_sim::DEFAULT_MIN_VISIBLE_PX,
            protocol: Protocol::Approach,
            distractors: (0, 0),
            approached_not_nearest: false,
        }
    }
}

/// Parses `WIDTHxHEIGHT`, e.g. `640x480`; `what` names the flag or key in the error.
pub fn parse_size(what: &str, s: &str) -> Result<(u32, u32), String> {
    let bad = || format!("{what}: expected WIDTHxHEIGHT, e.g. 640x480, got `{s}`");
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(bad)?;
    Ok((
        w.trim().parse().map_err(|_| bad())?,
        h.trim().parse().map_err(|_| bad())?,
    ))
}

/// A source as given on the command line; opened where it is read (a producer thread for live
/// playback), since camera handles need not be `Send`.
#[derive(Debug, Clone, PartialEq)]
pub enum SourceSpec {
    /// A frame folder.
    Folder {
        /// The directory.
        dir: PathBuf,
        /// Intrinsics file for every frame.
        intrinsics: Option<PathBuf>,
        /// Depth unit override, m.
        depth_unit_m: Option<f64>,
        /// Whether to read the colour images beside the frames.
        color: ColorMode,
    },
    /// A RealSense recording (`bag:FILE`), a live camera or librealsense playback: the spec as
    /// `exograsp_recording::open_source` reads it.
    Recording(String),
    /// Live-rendered approach frames.
    Sim(SimSpec),
    /// Frames from a camera node over Zenoh, read like a live camera (newest frame wins,
    /// duplicates, gaps, timeouts and a lost node counted, reconnection).
    #[cfg(feature = "zenoh")]
    Zenoh {
        /// The frames' key expression.
        key: String,
        /// Endpoints, scouting, timeouts.
        config: exograsp_net::NetConfig,
    },
}

/// Default key expression of `--source zenoh`.
pub const DEFAULT_ZENOH_CAMERA_KEY: &str = "exograsp/camera/depth";

/// Longest wait for one frame from a camera node before a (recoverable) timeout.
pub const ZENOH_FRAME_TIMEOUT_S: f64 = 1.0;

fn spec_error(spec: &str, message: String) -> SourceError {
    SourceError {
        origin: format!("--source {spec}"),
        message,
        recoverable: false,
    }
}

const GRAMMAR: &str = "expected a frame folder (`dir:PATH` or PATH), `bag:FILE`, \
     `sim:approach[:OBJECT][?KEY=VALUE&…]`, `realsense[:SERIAL][?OPTIONS]`, \
     `realsense-bag:FILE` or `zenoh[:KEYEXPR][?OPTIONS]`";

/// The simulator's keys, for messages.
const SIM_KEYS: &str = "seed, frames, fps, size, dwell_s, protocol, distractors, \
     approached_not_nearest";

impl SourceSpec {
    /// Parses a `--source` spec (see the module documentation); `sim` gives the simulator's
    /// defaults. A folder must exist; recordings and cameras are checked when opened.
    pub fn parse(spec: &str, sim: &SimSpec) -> Result<SourceSpec, SourceError> {
        if let Some(rest) = spec.strip_prefix("sim:") {
            return parse_sim(spec, rest, sim).map(SourceSpec::Sim);
        }
        if let Some(file) = spec.strip_prefix("bag:") {
            if file.is_empty() {
                return Err(spec_error(
                    spec,
                    "`bag:` needs a file, e.g. bag:recording.bag".into(),
                ));
            }
            return Ok(SourceSpec::Recording(spec.to_string()));
        }
        // Live cameras and librealsense playback: `open_source` parses the rest (and says so
        // when the binary was built without the `realsense` feature).
        if spec == "realsense"
            || spec.starts_with("realsense:")
            || spec.starts_with("realsense?")
            || spec.starts_with("realsense-bag:")
        {
            return Ok(SourceSpec::Recording(spec.to_string()));
        }
        if spec == "zenoh" || spec.starts_with("zenoh:") || spec.starts_with("zenoh?") {
            return parse_zenoh(spec);
        }
        let arg = spec.strip_prefix("dir:").unwrap_or(spec);
        let (dir, color) = split_path_options(arg).map_err(|e| spec_error(spec, e))?;
        if dir.is_empty() {
            return Err(spec_error(
                spec,
                "`dir:` needs a directory, e.g. dir:frames/".into(),
            ));
        }
        let path = PathBuf::from(dir);
        if !path.is_dir() {
            return Err(spec_error(spec, format!("not a directory; {GRAMMAR}")));
        }
        Ok(SourceSpec::Folder {
            dir: path,
            intrinsics: None,
            depth_unit_m: None,
            color,
        })
    }

    /// For a frame folder: the intrinsics file and depth unit to use for every frame.
    pub fn with_folder_options(
        self,
        intrinsics: Option<PathBuf>,
        depth_unit_m: Option<f64>,
    ) -> SourceSpec {
        match self {
            SourceSpec::Folder { dir, color, .. } => SourceSpec::Folder {
                dir,
                intrinsics,
                depth_unit_m,
                color,
            },
            other => other,
        }
    }

    /// The source reading colour as `mode` says, unless its spec says otherwise (`?color=`; a
    /// frame folder's spec without it takes `mode`). The simulator renders depth only: with
    /// `require` it is refused.
    pub fn with_color(self, mode: ColorMode) -> Result<SourceSpec, SourceError> {
        let what = self.describe();
        Ok(match self {
            SourceSpec::Folder {
                dir,
                intrinsics,
                depth_unit_m,
                color: ColorMode::Auto,
            } => SourceSpec::Folder {
                dir,
                intrinsics,
                depth_unit_m,
                color: mode,
            },
            SourceSpec::Recording(spec) if mode != ColorMode::Auto && !spec.contains("color=") => {
                // A file argument's options follow its last `?` (`split_path_options`); a
                // camera's follow its first.
                let has_options = match spec.split_once(':') {
                    Some(("bag" | "realsense-bag", arg)) => {
                        split_path_options(arg).is_ok_and(|(path, _)| path.len() < arg.len())
                    }
                    _ => spec.contains('?'),
                };
                let sep = if has_options { '&' } else { '?' };
                SourceSpec::Recording(format!("{spec}{sep}color={mode}"))
            }
            SourceSpec::Sim(_) if mode == ColorMode::Require => {
                return Err(spec_error(
                    &what,
                    "colour is required but the simulator renders depth only".into(),
                ))
            }
            other => other,
        })
    }

    /// Opens the source as a plain [`DepthSource`] (for `detect` and `record`); `fps` is a
    /// frame folder's nominal rate.
    pub fn open(&self, fps: Option<f64>) -> Result<Box<dyn DepthSource>, SourceError> {
        Ok(match self {
            SourceSpec::Folder {
                dir,
                intrinsics,
                depth_unit_m,
                color,
            } => {
                let src = FolderSource::open(
                    dir,
                    FolderOptions {
                        intrinsics: intrinsics.clone(),
                        depth_unit_m: *depth_unit_m,
                        fps: Some(fps.unwrap_or(DEFAULT_FOLDER_FPS)),
                        color: *color,
                    },
                )
                .map_err(|e| SourceError {
                    origin: dir.display().to_string(),
                    message: e.to_string(),
                    recoverable: false,
                })?;
                Box::new(src)
            }
            SourceSpec::Recording(spec) => exograsp_recording::open_source(spec)?,
            SourceSpec::Sim(s) => Box::new(SimSource::new(s)?),
            #[cfg(feature = "zenoh")]
            SourceSpec::Zenoh { key, config } => open_zenoh(key, config)?,
        })
    }

    /// Opens the source for the run loop: `fps` overrides the source's own timestamps (frame n
    /// is due at n/fps); frame folders default to [`DEFAULT_FOLDER_FPS`].
    pub fn open_feed(&self, fps: Option<f64>) -> Result<Feed, SourceError> {
        let fps = match self {
            SourceSpec::Folder { .. } => Some(fps.unwrap_or(DEFAULT_FOLDER_FPS)),
            SourceSpec::Sim(s) => Some(s.fps),
            SourceSpec::Recording(_) => fps,
            #[cfg(feature = "zenoh")]
            SourceSpec::Zenoh { .. } => None,
        };
        Ok(Feed {
            inner: self.open_inner(fps)?,
            fps,
            index: 0,
            first_ts: None,
            looping: None,
            on_arrival: self.is_network(),
        })
    }

    /// As [`SourceSpec::open_feed`], but when the source ends it is opened again and played
    /// once more, for ever (soak tests, demonstrations); frame numbers keep increasing across
    /// passes. Needs a fixed rate: a recording needs `fps`.
    pub fn open_feed_looping(&self, fps: Option<f64>) -> Result<Feed, SourceError> {
        if self.is_network() {
            return Err(spec_error(
                &self.describe(),
                "a camera node's stream is live: it cannot be played in a loop".into(),
            ));
        }
        let mut feed = self.open_feed(fps)?;
        if feed.fps.is_none() {
            return Err(spec_error(
                &self.describe(),
                "playing a recording in a loop needs a fixed rate (--fps)".into(),
            ));
        }
        feed.looping = Some(Looping {
            spec: self.clone(),
            offset: 0,
            next_number: 0,
            time_offset_s: 0.0,
            last_timestamp_s: None,
            new_pass: false,
        });
        Ok(feed)
    }

    fn open_inner(&self, fps: Option<f64>) -> Result<FeedInner, SourceError> {
        Ok(match self {
            SourceSpec::Sim(s) => FeedInner::Sim(Box::new(SimSource::new(s)?)),
            other => FeedInner::Plain(other.open(fps)?),
        })
    }

    /// Whether the source is the simulator.
    pub fn is_sim(&self) -> bool {
        matches!(self, SourceSpec::Sim(_))
    }

    /// Whether the source is a camera node on the network (live: real time only, frames
    /// handed on as they arrive).
    pub fn is_network(&self) -> bool {
        #[cfg(feature = "zenoh")]
        if let SourceSpec::Zenoh { .. } = self {
            return true;
        }
        false
    }

    /// A short description for messages and the log.
    pub fn describe(&self) -> String {
        match self {
            SourceSpec::Folder {
                dir,
                color: ColorMode::Auto,
                ..
            } => format!("dir:{}", dir.display()),
            SourceSpec::Folder { dir, color, .. } => format!("dir:{}?color={color}", dir.display()),
            SourceSpec::Recording(s) => s.clone(),
            #[cfg(feature = "zenoh")]
            SourceSpec::Zenoh { key, config } => format!("zenoh:{key} ({})", config.describe()),
            SourceSpec::Sim(s) if s.protocol == Protocol::Approach && s.distractors == (0, 0) => {
                format!(
                    "sim:approach:{} (seed {}, {} frames + {} s dwell at {} fps, {}x{})",
                    s.object, s.seed, s.frames, s.dwell_s, s.fps, s.width, s.height
                )
            }
            SourceSpec::Sim(s) => format!(
                "sim:approach:{} ({} protocol, {}..{} distractors{}, seed {}, + {} s dwell at {} \
                 fps, {}x{})",
                s.object,
                s.protocol,
                s.distractors.0,
                s.distractors.1,
                if s.approached_not_nearest {
                    ", approached not nearest"
                } else {
                    ""
                },
                s.seed,
                s.dwell_s,
                s.fps,
                s.width,
                s.height
            ),
        }
    }
}

/// Parses and opens a `--source` spec as a plain [`DepthSource`] (for `detect` and `record`),
/// with the simulator's defaults.
pub fn open(spec: &str, sim: &SimSpec) -> Result<Box<dyn DepthSource>, SourceError> {
    SourceSpec::parse(spec, sim)?.open(None)
}

#[cfg(feature = "zenoh")]
fn parse_zenoh(spec: &str) -> Result<SourceSpec, SourceError> {
    let (key, config) =
        exograsp_net::session::parse_spec("--source", spec, DEFAULT_ZENOH_CAMERA_KEY)
            .map_err(|e| spec_error(spec, e.to_string()))?;
    Ok(SourceSpec::Zenoh { key, config })
}

#[cfg(not(feature = "zenoh"))]
fn parse_zenoh(spec: &str) -> Result<SourceSpec, SourceError> {
    Err(spec_error(
        spec,
        "frames from a camera node need the `zenoh` feature (cargo build -p exograsp \
         --features zenoh)"
            .into(),
    ))
}

/// A camera node's stream under the live source's supervision: 1 s frame timeout, a lost node
/// is waited for (reconnect forever, the supervisor decides what a stale camera means); the
/// first frame is awaited here so that an unreachable node is reported before the run starts.
#[cfg(feature = "zenoh")]
fn open_zenoh(
    key: &str,
    config: &exograsp_net::NetConfig,
) -> Result<Box<dyn DepthSource>, SourceError> {
    use exograsp_recording::live::supervisor::{LiveSource, ReconnectPolicy, WallClock};
    let fail = |message: String| SourceError {
        origin: format!("zenoh:{key}"),
        message,
        recoverable: false,
    };
    let camera = exograsp_net::camera::ZenohCamera::new(key, config.clone())
        .map_err(|e| fail(format!("{e:#}")))?;
    let mut live = LiveSource::new(
        camera,
        WallClock::default(),
        std::time::Duration::from_secs_f64(ZENOH_FRAME_TIMEOUT_S),
        None,
        false,
        ReconnectPolicy {
            max_attempts: None,
            initial_backoff: std::time::Duration::from_millis(100),
            max_backoff: std::time::Duration::from_millis(500),
            ..ReconnectPolicy::default()
        },
    );
    live.start()?;
    Ok(Box::new(live))
}

fn parse_sim(spec: &str, rest: &str, defaults: &SimSpec) -> Result<SimSpec, SourceError> {
    let (path, query) = rest.split_once('?').unwrap_or((rest, ""));
    let (kind, object) = path.split_once(':').unwrap_or((path, ""));
    if kind != "approach" {
        return Err(spec_error(
            spec,
            format!(
                "unknown simulator source `{kind}`; expected \
                 `sim:approach[:OBJECT][?KEY=VALUE&…]` (keys: {SIM_KEYS})"
            ),
        ));
    }
    let mut s = defaults.clone();
    if !object.is_empty() {
        s.object = object.to_string();
    }
    object_by_name(&s.object).map_err(|e| spec_error(spec, e.to_string()))?;
    for pair in query.split('&').filter(|p| !p.is_empty()) {
        let (key, value) = pair
            .split_once('=')
            .ok_or_else(|| spec_error(spec, format!("`{pair}`: expected KEY=VALUE after `?`")))?;
        let bad = |what: &str| spec_error(spec, format!("{key}: expected {what}, got `{value}`"));
        match key {
            "seed" => s.seed = value.parse().map_err(|_| bad("an integer >= 0"))?,
            "frames" => {
                s.frames = value
                    .parse()
                    .ok()
                    .filter(|&n| n >= 2)
                    .ok_or_else(|| bad("a number of frames >= 2"))?
            }
            "fps" => {
                s.fps = value
                    .parse()
                    .ok()
                    .filter(|f: &f64| f.is_finite() && *f > 0.0)
                    .ok_or_else(|| bad("a frame rate > 0"))?
            }
            "size" => {
                (s.width, s.height) = parse_size("size", value).map_err(|e| spec_error(spec, e))?
            }
            "dwell_s" => {
                s.dwell_s = value
                    .parse()
                    .ok()
                    .filter(|f: &f64| f.is_finite() && *f >= 0.0)
                    .ok_or_else(|| bad("a number of seconds >= 0"))?
            }
            "protocol" => {
                s.protocol = value
                    .parse()
                    .map_err(|e: exograsp_sim::SimError| spec_error(spec, format!("{key}: {e}")))?
            }
            "distractors" => {
                s.distractors = exograsp_sim::parse_count_range(value)
                    .map_err(|e| spec_error(spec, format!("{key}: {e}")))?
            }
            "approached_not_nearest" => {
                s.approached_not_nearest = match value {
                    "1" | "true" | "yes" => true,
                    "0" | "false" | "no" => false,
                    _ => return Err(bad("true or false")),
                }
            }
            _ => {
                return Err(spec_error(
                    spec,
                    format!("unknown key `{key}`; expected {SIM_KEYS}"),
                ))
            }
        }
    }
    Ok(s)
}

/// The simulator as a source: an approach sequence rendered frame by frame
/// ([`exograsp_sim::ApproachSource`]), optionally followed by a dwell at the last pose; the
/// ground truth of the last frame returned is [`SimSource::last_truth`].
pub struct SimSource {
    inner: ApproachSource,
    fps: f64,
    truth: Option<FrameTruth>,
}

impl SimSource {
    /// Draws the scene and trajectory of `s` (nothing is rendered yet).
    pub fn new(s: &SimSpec) -> Result<Self, SourceError> {
        let fail = |message: String| SourceError {
            origin: format!("sim:approach:{}", s.object),
            message,
            recoverable: false,
        };
        let object = object_by_name(&s.object).map_err(|e| fail(e.to_string()))?;
        let pool = object_set("all").map_err(|e| fail(e.to_string()))?;
        let approach = ApproachConfig {
            frames: s.frames,
            fps: s.fps,
            protocol: s.protocol,
            distractors: s.distractors,
            approached_not_nearest: s.approached_not_nearest,
            ..ApproachConfig::default()
        };
        approach
            .validate()
            .map_err(|e| fail(format!("simulated approach: {e}")))?;
        if !(s.dwell_s.is_finite() && s.dwell_s >= 0.0) {
            return Err(fail(format!(
                "dwell: expected a finite number of seconds >= 0, got {}",
                s.dwell_s
            )));
        }
        let spec = ApproachSpec {
            scene: SceneConfig {
                pool,
                min_objects: 1,
                ..SceneConfig::default()
            },
            approach,
            sensor: SensorModel::d415(),
            intrinsics: d415_intrinsics(s.width, s.height)
                .map_err(|e| fail(format!("size: {e}")))?,
            min_visible_px: s.min_target_px,
            seed: s.seed,
            approached: vec![object],
        };
        // Dwell: the camera stays at the final pose (the user holds the object).
        let inner = ApproachSource::new(spec, 0)
            .map_err(|e| fail(e.to_string()))?
            .with_dwell((s.dwell_s * s.fps).round() as usize);
        Ok(Self {
            inner,
            fps: s.fps,
            truth: None,
        })
    }

    /// Ground truth of the frame the last [`DepthSource::next_frame`] returned.
    pub fn last_truth(&self) -> Option<&FrameTruth> {
        self.truth.as_ref()
    }
}

impl DepthSource for SimSource {
    fn next_frame(&mut self) -> Result<Option<Frame>, SourceError> {
        let f = self.inner.next_frame()?;
        self.truth = self.inner.truth().cloned().and_then(FrameTruth::of);
        Ok(f)
    }

    fn nominal_fps(&self) -> Option<f64> {
        Some(self.fps)
    }
}

enum FeedInner {
    Plain(Box<dyn DepthSource>),
    Sim(Box<SimSource>),
}

/// A looping feed's state: what to reopen, and the frame-number and time offsets of this pass.
struct Looping {
    spec: SourceSpec,
    offset: u64,
    next_number: u64,
    /// Added to this pass's source timestamps, s.
    time_offset_s: f64,
    /// The last timestamp handed on (offset applied), s.
    last_timestamp_s: Option<f64>,
    /// A new pass has started: its first frame sets `time_offset_s`.
    new_pass: bool,
}

/// A source with its playback schedule: frame n is due at n/fps, or at its own timestamp
/// relative to the first frame; simulated frames carry their ground truth.
pub struct Feed {
    inner: FeedInner,
    fps: Option<f64>,
    index: u64,
    first_ts: Option<f64>,
    looping: Option<Looping>,
    /// Live network frames: each is due as it arrives (no schedule of its own).
    on_arrival: bool,
}

impl Feed {
    /// Any [`DepthSource`] on its own timestamps (`fps: None`) or at a fixed rate.
    pub fn new(source: Box<dyn DepthSource>, fps: Option<f64>) -> Self {
        Self {
            inner: FeedInner::Plain(source),
            fps,
            index: 0,
            first_ts: None,
            looping: None,
            on_arrival: false,
        }
    }

    fn read(&mut self) -> Result<(Option<Frame>, Option<FrameTruth>), SourceError> {
        Ok(match &mut self.inner {
            FeedInner::Plain(s) => (s.next_frame()?, None),
            FeedInner::Sim(s) => {
                let f = s.next_frame()?;
                (f, s.last_truth().cloned())
            }
        })
    }

    /// The next frame, `Ok(None)` at the end; a recoverable error skips one frame.
    pub fn next_frame(&mut self) -> Result<Option<FeedFrame>, SourceError> {
        let n = self.index;
        self.index += 1;
        let (mut frame, mut truth) = self.read()?;
        if frame.is_none() {
            if let Some(l) = &mut self.looping {
                // The end of a pass: the next one numbers on from the last frame's number, and
                // its clock goes on from the last frame's time (a healthy stream never goes
                // back in time).
                l.offset = l.next_number;
                l.new_pass = true;
                self.inner = l.spec.open_inner(self.fps)?;
                (frame, truth) = self.read()?;
            }
        }
        let Some(mut frame) = frame else {
            return Ok(None);
        };
        if let Some(l) = &mut self.looping {
            frame.frame_number += l.offset;
            l.next_number = l.next_number.max(frame.frame_number + 1);
            if l.new_pass {
                l.new_pass = false;
                let step = self.fps.map_or(0.0, |f| 1.0 / f);
                if let Some(last) = l.last_timestamp_s {
                    l.time_offset_s = last + step - frame.timestamp_s;
                }
            }
            frame.timestamp_s += l.time_offset_s;
            l.last_timestamp_s = Some(frame.timestamp_s);
        }
        let due_s = match self.fps {
            _ if self.on_arrival => 0.0,
            Some(fps) => n as f64 / fps,
            None => {
                let t0 = *self.first_ts.get_or_insert(frame.timestamp_s);
                (frame.timestamp_s - t0).max(0.0)
            }
        };
        Ok(Some(FeedFrame {
            frame,
            due_s,
            truth,
        }))
    }

    /// The live stream's counters so far, if the source is a live camera.
    pub fn stream_stats(&self) -> Option<StreamStats> {
        match &self.inner {
            FeedInner::Plain(s) => s.stream_stats(),
            FeedInner::Sim(s) => s.stream_stats(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_grammar_parses_every_kind() {
        let d = SimSpec::default();
        assert_eq!(
            SourceSpec::parse("bag:x.bag", &d).unwrap(),
            SourceSpec::Recording("bag:x.bag".into())
        );
        assert_eq!(
            SourceSpec::parse("realsense:123?fps=30", &d).unwrap(),
            SourceSpec::Recording("realsense:123?fps=30".into())
        );
        let dir = std::env::temp_dir();
        assert!(matches!(
            SourceSpec::parse(&format!("dir:{}", dir.display()), &d).unwrap(),
            SourceSpec::Folder { .. }
        ));
        let SourceSpec::Sim(s) = SourceSpec::parse(
            "sim:approach:cup?seed=7&frames=20&fps=30&size=320x240&dwell_s=1.5",
            &d,
        )
        .unwrap() else {
            panic!("not a sim spec")
        };
        assert_eq!(
            (s.object.as_str(), s.seed, s.frames, s.fps),
            ("cup", 7, 20, 30.0)
        );
        assert_eq!((s.width, s.height, s.dwell_s), (320, 240, 1.5));
        // Defaults come from the caller.
        let SourceSpec::Sim(s) = SourceSpec::parse("sim:approach", &d).unwrap() else {
            panic!("not a sim spec")
        };
        assert_eq!(s, d);
    }

    #[test]
    fn bad_specs_name_what_is_wrong() {
        let d = SimSpec::default();
        let msg = |s: &str| SourceSpec::parse(s, &d).unwrap_err().to_string();
        assert!(msg("bag:").contains("needs a file"));
        assert!(msg("sim:scene").contains("unknown simulator source `scene`"));
        assert!(msg("sim:approach:teapot").contains("teapot"));
        assert!(msg("sim:approach?seed=x").contains("seed: expected an integer"));
        assert!(msg("sim:approach?frames=1").contains("frames >= 2"));
        assert!(msg("sim:approach?size=640").contains("WIDTHxHEIGHT"));
        assert!(msg("sim:approach?colour=red").contains("unknown key `colour`"));
        assert!(msg("sim:approach?seed").contains("expected KEY=VALUE"));
        assert!(msg("/no/such/dir").contains("not a directory"));
    }

    #[test]
    fn the_simulator_is_a_depth_source_with_truth_on_the_side() {
        let spec = SimSpec {
            frames: 3,
            width: 160,
            height: 120,
            ..SimSpec::default()
        };
        let mut src = SimSource::new(&spec).unwrap();
        assert!(src.last_truth().is_none());
        let f = src.next_frame().unwrap().unwrap();
        assert_eq!((f.depth.width, f.depth.height), (160, 120));
        assert_eq!(src.last_truth().unwrap().approached_name, "banana");
        let mut feed = SourceSpec::Sim(spec).open_feed(None).unwrap();
        let mut due = Vec::new();
        while let Some(f) = feed.next_frame().unwrap() {
            assert!(f.truth.is_some());
            due.push(f.due_s);
        }
        assert_eq!(due, vec![0.0, 0.1, 0.2]);
    }

    #[test]
    fn a_looping_feed_plays_again_with_increasing_numbers() {
        let spec = SourceSpec::Sim(SimSpec {
            frames: 2,
            width: 64,
            height: 48,
            ..SimSpec::default()
        });
        let mut feed = spec.open_feed_looping(None).unwrap();
        let got: Vec<(u64, f64, f64)> = (0..5)
            .map(|_| {
                let f = feed.next_frame().unwrap().unwrap();
                (f.frame.frame_number, f.due_s, f.frame.timestamp_s)
            })
            .collect();
        let numbers: Vec<(u64, f64)> = got.iter().map(|g| (g.0, g.1)).collect();
        assert_eq!(
            numbers,
            vec![(0, 0.0), (1, 0.1), (2, 0.2), (3, 0.3), (4, 0.4)]
        );
        // The source clock goes on across passes, one frame period at a time.
        let times: Vec<f64> = got.iter().map(|g| g.2).collect();
        assert!(
            times.windows(2).all(|w| (w[1] - w[0] - 0.1).abs() < 1e-9),
            "{times:?}"
        );
        // A recording plays at its own timestamps unless given a rate: in a loop it needs one.
        let bag = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../fixtures/recordings/uois_lab_tabletop_9frames.bag"
        );
        let spec = SourceSpec::Recording(format!("bag:{bag}"));
        let e = spec.open_feed_looping(None).err().expect("refused");
        assert!(e.to_string().contains("needs a fixed rate (--fps)"), "{e}");
        let mut feed = spec.open_feed_looping(Some(30.0)).unwrap();
        let frames: Vec<(u64, f64)> = (0..12)
            .map(|_| {
                let f = feed.next_frame().unwrap().unwrap().frame;
                (f.frame_number, f.timestamp_s)
            })
            .collect();
        assert!(
            frames
                .windows(2)
                .all(|w| w[1].0 > w[0].0 && w[1].1 > w[0].1),
            "{frames:?}"
        );
    }
}
