//! `--rerun` / `--rerun-save FILE.rrd` of `exograsp detect` and `exograsp run`: every stage of
//! Algorithm 1 and the controller streamed to Rerun (entity paths and frames:
//! `exograsp_viz::rerun_log`).
//!
//! The flags exist in every build; a binary built without the cargo feature `rerun` refuses
//! them with an error saying how to build one that has it (before anything is read or moves).
//!
//! In `run` nothing waits for Rerun in real time: each processed frame is copied into a
//! snapshot and handed to a background thread only if that thread is idle (otherwise the frame
//! is skipped for visualisation and counted), and the controller samples go to a second thread
//! that drops when busy. In simulated time (`--clock simulated`) every frame and tick is logged (the loop
//! waits for the logger; there is no real time to keep).

use std::path::PathBuf;

#[cfg(feature = "rerun")]
use exograsp_control::{Phase, SupervisorState};
use exograsp_core::{DepthImage, Detection, Detector, Intrinsics};

/// The Rerun flags (shared by `detect` and `run`).
#[derive(clap::Args, Debug, Clone, Default)]
pub struct RerunArgs {
    /// Stream every stage to a Rerun viewer: the one listening on port 9876, else a new
    /// `rerun` from PATH (needs a binary built with `--features rerun`).
    #[arg(long)]
    pub rerun: bool,
    /// Write the same Rerun stream to FILE.rrd, opened later with `rerun FILE.rrd` (refused
    /// if the file exists, unless --overwrite; needs a binary built with `--features rerun`).
    #[arg(long, value_name = "FILE.rrd", conflicts_with = "rerun")]
    pub rerun_save: Option<PathBuf>,
}

/// The message for a binary built without the feature.
#[cfg(not(feature = "rerun"))]
const NOT_BUILT: &str = "this exograsp was built without Rerun support (cargo feature `rerun`); \
     rebuild with `cargo build --release -p exograsp --features rerun` (a heavy build: about \
     470 crates, 2,200 s of CPU, so 20 minutes on 2 cores), or use `exograsp render` for PNG overlays and PLY point clouds";

impl RerunArgs {
    /// Whether any Rerun output was asked for.
    #[cfg_attr(feature = "rerun", allow(dead_code))]
    pub fn wanted(&self) -> bool {
        self.rerun || self.rerun_save.is_some()
    }

    /// The flag that was given, for messages.
    fn flag(&self) -> String {
        match &self.rerun_save {
            Some(p) => format!("--rerun-save {}", p.display()),
            None => "--rerun".into(),
        }
    }

    /// Errors if Rerun output was asked for but this binary cannot produce it.
    pub fn check_available(&self) -> anyhow::Result<()> {
        #[cfg(not(feature = "rerun"))]
        if self.wanted() {
            anyhow::bail!("{}: {NOT_BUILT}", self.flag());
        }
        Ok(())
    }
}

/// Numeric code of a controller phase for the `plots/phase` time series.
#[cfg(feature = "rerun")]
pub fn phase_code(p: Phase) -> f64 {
    match p {
        Phase::Idle => 0.0,
        Phase::Armed => 1.0,
        Phase::Closing => 2.0,
        Phase::Holding => 3.0,
        Phase::Releasing => 4.0,
    }
}

#[cfg(feature = "rerun")]
fn phase_name(p: Phase) -> &'static str {
    match p {
        Phase::Idle => "idle",
        Phase::Armed => "armed",
        Phase::Closing => "closing",
        Phase::Holding => "holding",
        Phase::Releasing => "releasing",
    }
}

#[cfg(feature = "rerun")]
fn supervisor_name(s: SupervisorState) -> &'static str {
    match s {
        SupervisorState::Disarmed => "disarmed",
        SupervisorState::Armed => "armed",
        SupervisorState::Faulted => "faulted",
    }
}

pub use exograsp_runtime::visualise::{Tick, Visualiser};

#[cfg(feature = "rerun")]
pub use with_rerun::{open_detect, DetectViz, RunViz};

/// Without the feature there is nothing to open: [`RerunArgs::check_available`] has refused.
#[cfg(not(feature = "rerun"))]
pub use without_rerun::{open_detect, DetectViz, RunViz};

/// The `.rrd` target of `--rerun-save`, claimed (created empty) so that an existing file is
/// refused atomically unless `overwrite`.
#[cfg(feature = "rerun")]
fn claim(path: &std::path::Path, overwrite: bool) -> anyhow::Result<()> {
    let mut o = std::fs::OpenOptions::new();
    o.write(true);
    if overwrite {
        o.create(true).truncate(true);
    } else {
        o.create_new(true);
    }
    o.open(path).map(drop).map_err(|e| {
        if e.kind() == std::io::ErrorKind::AlreadyExists {
            anyhow::anyhow!(
                "--rerun-save {}: the file exists; pass --overwrite to replace it",
                path.display()
            )
        } else {
            anyhow::anyhow!("--rerun-save {}: {e}", path.display())
        }
    })
}

#[cfg(feature = "rerun")]
mod with_rerun {
    use std::sync::{Arc, Mutex};

    use exograsp_viz::offload::Offload;
    use exograsp_viz::rerun_log::{ControlSample, FrameData, RerunLogger};

    use super::*;

    fn open(args: &RerunArgs, overwrite: bool) -> anyhow::Result<Option<RerunLogger>> {
        if let Some(p) = &args.rerun_save {
            super::claim(p, overwrite)?;
            return Ok(Some(RerunLogger::save(p).map_err(|e| {
                anyhow::anyhow!("--rerun-save {}: {e}", p.display())
            })?));
        }
        if args.rerun {
            return Ok(Some(
                RerunLogger::spawn().map_err(|e| anyhow::anyhow!("--rerun: {e}"))?,
            ));
        }
        Ok(None)
    }

    /// Logging for `exograsp detect` (synchronous: nothing real-time there).
    pub struct DetectViz {
        log: RerunLogger,
        what: String,
    }

    /// Opens the logger of `detect` if asked (`overwrite` applies to `--rerun-save`).
    pub fn open_detect(args: &RerunArgs, overwrite: bool) -> anyhow::Result<Option<DetectViz>> {
        Ok(open(args, overwrite)?.map(|log| DetectViz {
            log,
            what: args.flag(),
        }))
    }

    impl DetectViz {
        /// Logs frame `index` (its position in the input).
        pub fn frame(
            &self,
            index: u64,
            det: &Detector,
            depth: &DepthImage,
            intrinsics: &Intrinsics,
            detection: &Detection,
        ) -> anyhow::Result<()> {
            self.log.set_time(Some(index as i64), None);
            let f = FrameData::capture(det, depth, intrinsics, detection);
            self.log
                .log_frame(&f, Some(det.config().control.tau_mm))
                .map_err(|e| anyhow::anyhow!("{}: {e}", self.what))
        }

        /// Flushes everything to the viewer or file.
        pub fn finish(self) -> anyhow::Result<()> {
            self.log
                .flush()
                .map_err(|e| anyhow::anyhow!("{}: {e}", self.what))
        }
    }

    struct FrameItem {
        frame_number: u64,
        now_s: f64,
        data: FrameData,
        tau_mm: Option<f64>,
    }

    /// Logging for the run loop, through two background workers (frames, controller ticks).
    pub struct RunViz {
        log: RerunLogger,
        what: String,
        frames: Offload<Box<FrameItem>>,
        ticks: Offload<ControlSample>,
        blocking: bool,
        error: Arc<Mutex<Option<String>>>,
    }

    fn keep_first(slot: &Mutex<Option<String>>, e: impl std::fmt::Display) {
        if let Ok(mut s) = slot.lock() {
            if s.is_none() {
                *s = Some(e.to_string());
            }
        }
    }

    impl RunViz {
        /// Opens the logger of `run` if asked. `virtual_time`: log every frame and tick,
        /// waiting for the logger (simulated time has no deadline).
        pub fn open(
            args: &RerunArgs,
            overwrite: bool,
            virtual_time: bool,
        ) -> anyhow::Result<Option<Self>> {
            let Some(log) = open(args, overwrite)? else {
                return Ok(None);
            };
            let error: Arc<Mutex<Option<String>>> = Arc::default();
            let (l, e) = (log.clone(), Arc::clone(&error));
            let frames = Offload::spawn("exograsp-rerun-frames", move |it: Box<FrameItem>| {
                l.set_time(Some(it.frame_number as i64), Some(it.now_s));
                if let Err(x) = l.log_frame(&it.data, it.tau_mm) {
                    keep_first(&e, x);
                }
            })?;
            let (l, e) = (log.clone(), Arc::clone(&error));
            let ticks = Offload::spawn("exograsp-rerun-ticks", move |s: ControlSample| {
                if let Err(x) = l.log_control(&s) {
                    keep_first(&e, x);
                }
            })?;
            Ok(Some(Self {
                log,
                what: args.flag(),
                frames,
                ticks,
                blocking: virtual_time,
                error,
            }))
        }

        /// Waits for the workers, flushes, and says what was logged (or the first error).
        pub fn finish(self) -> anyhow::Result<String> {
            let what = self.what;
            let (frames, skipped) = self
                .frames
                .finish()
                .map_err(|e| anyhow::anyhow!("{what}: {e}"))?;
            let (ticks, ticks_skipped) = self
                .ticks
                .finish()
                .map_err(|e| anyhow::anyhow!("{what}: {e}"))?;
            if let Some(e) = self.error.lock().ok().and_then(|mut s| s.take()) {
                anyhow::bail!("{what}: {e}");
            }
            self.log
                .flush()
                .map_err(|e| anyhow::anyhow!("{what}: {e}"))?;
            Ok(format!(
                "rerun ({what}): {frames} frames logged, {skipped} skipped while the logger was \
                 busy; {ticks} controller ticks logged, {ticks_skipped} skipped"
            ))
        }
    }

    impl Visualiser for RunViz {
        fn frame(
            &mut self,
            now_s: f64,
            frame_number: u64,
            det: &Detector,
            depth: &DepthImage,
            intrinsics: &Intrinsics,
            detection: &Detection,
            tau_mm: Option<f64>,
        ) {
            let make = || {
                Box::new(FrameItem {
                    frame_number,
                    now_s,
                    data: FrameData::capture(det, depth, intrinsics, detection),
                    tau_mm,
                })
            };
            if self.blocking {
                self.frames.submit_blocking(make());
            } else {
                self.frames.submit_if_idle(make);
            }
        }

        fn tick(&mut self, t: &Tick) {
            let s = ControlSample {
                time_s: t.now_s,
                servo_command: f64::from(t.servo_command),
                phase_code: phase_code(t.phase),
                phase: phase_name(t.phase),
                supervisor: supervisor_name(t.supervisor),
                closure: t.closure,
                force_n: t.force_n,
            };
            if self.blocking {
                self.ticks.submit_blocking(s);
            } else {
                self.ticks.submit(s);
            }
        }
    }
}

#[cfg(not(feature = "rerun"))]
mod without_rerun {
    use super::*;

    /// Never constructed without the feature.
    pub enum DetectViz {}

    /// [`RerunArgs::check_available`] refuses the flags in this build; nothing to open.
    pub fn open_detect(args: &RerunArgs, _overwrite: bool) -> anyhow::Result<Option<DetectViz>> {
        args.check_available()?;
        Ok(None)
    }

    impl DetectViz {
        /// Unreachable (no value exists).
        pub fn frame(
            &self,
            _index: u64,
            _det: &Detector,
            _depth: &DepthImage,
            _intrinsics: &Intrinsics,
            _detection: &Detection,
        ) -> anyhow::Result<()> {
            match *self {}
        }

        /// Unreachable (no value exists).
        pub fn finish(self) -> anyhow::Result<()> {
            match self {}
        }
    }

    /// Never constructed without the feature.
    pub enum RunViz {}

    impl RunViz {
        /// Refuses the flags (see [`RerunArgs::check_available`]); `Ok(None)` without them.
        pub fn open(
            args: &RerunArgs,
            _overwrite: bool,
            _virtual_time: bool,
        ) -> anyhow::Result<Option<Self>> {
            args.check_available()?;
            Ok(None)
        }

        /// Unreachable (no value exists).
        pub fn finish(self) -> anyhow::Result<String> {
            match self {}
        }
    }

    impl Visualiser for RunViz {
        fn frame(
            &mut self,
            _now_s: f64,
            _frame_number: u64,
            _det: &Detector,
            _depth: &DepthImage,
            _intrinsics: &Intrinsics,
            _detection: &Detection,
            _tau_mm: Option<f64>,
        ) {
            match *self {}
        }

        fn tick(&mut self, _tick: &Tick) {
            match *self {}
        }
    }
}
