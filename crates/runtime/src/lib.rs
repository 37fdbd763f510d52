//! # exograsp-runtime
//!
//! The real-time loop of `exograsp run` / `exograsp demo` as a library: newest depth frame →
//! Algorithm 1 ([`exograsp_core::Detector`]) → [`exograsp_control::Controller`] (mode, grasp
//! cycle, PID, safety supervisor) → actuator, at a fixed tick rate between frames so that timers
//! (the 3 s delay, watchdogs) advance. The CLI, network nodes and language bindings share it.
//!
//! A [`RunLoop`] owns its parts — frame delivery ([`inbox`]), detector, controller, actuator
//! ([`actuator`]) and output sinks — and is built from typed [`RunOptions`]:
//!
//! ```no_run
//! use exograsp_runtime::{run, RunOptions, Requests, Sinks};
//! use exograsp_runtime::source::{SimSpec, SourceSpec};
//! let options = RunOptions {
//!     source: Some(SourceSpec::parse("sim:approach:banana", &SimSpec::default()).unwrap()),
//!     virtual_time: true,
//!     ..RunOptions::default()
//! };
//! let mut print = |l: &str| println!("{l}");
//! let mut quiet = |_: &str| {};
//! let mut sinks = Sinks { log: None, timeline: &mut print, stats: &mut quiet, viz: None };
//! let outcome = run(&options, &mut sinks, &Requests::default()).unwrap();
//! println!("{} grasps", outcome.closes);
//! ```
//!
//! Per step, in order: poll the inbox (the newest frame, if one arrived) → detect → read the
//! actuator → script / user commands → `Controller::step` → send the servo command → stamp the
//! latency → visualise → log. Every exit (end of stream, script end, `duration_s`, stop, source
//! failure, any error) goes through [`actuator::Actuator::release`], then the log is flushed.
//!
//! Latency budget (frame → command): at the paper's 10 fps a frame is due every 100 ms; at 90
//! fps every 11.1 ms. The loop keeps up while detect + controller + command stays below the frame
//! period (the controller and the simulated glove take microseconds; the detector's total is the
//! budget). Frames that arrive faster than that overwrite each other in the single-slot mailbox
//! and are counted as dropped — never queued.
#![deny(missing_docs)]

pub mod actuator;
pub mod config;
pub mod demo;
pub mod detect;
pub mod inbox;
pub mod inject;
pub mod log;
pub mod record;
pub mod source;
pub mod stats;
pub mod timeline;
pub mod visualise;

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use exograsp_control::script::{Script, ScriptPlayer};
use exograsp_control::{
    Controller, ControllerConfig, DepthInput, EventKind, FaultSet, FrameInfo, Inputs, ModeKind,
    Output, Phase, RunOutcome, SafetyInputs, SupervisorState, UserCommands,
};
use exograsp_core::{DetectConfig, Detection, Detector};
use exograsp_io::clock::WallClock;
use record::Record;

use actuator::{Actuator, ActuatorSpec, Reading, Released, DEFAULT_OBJECT_EXTENT_MM};
pub use config::{ConfigError, ConfigSources, DetectorSources, RunConfig};
use inbox::{Delivered, Inbox, InboxStats, ThreadInbox, VirtualInbox};
use source::SourceSpec;
use stats::{Stats, Summary};
use timeline::{StepView, Timeline};

/// Everything a run needs, typed and checked by [`RunOptions::validate`]. The detector and
/// controller configuration come from [`RunConfig::resolve`] ([`RunOptions::from_config`]); the
/// default is the product's defaults.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// The controller (mode, delay, cycle, supervisor).
    pub controller: ControllerConfig,
    /// Algorithm 1.
    pub detect: DetectConfig,
    /// The depth source (needed by the vision mode).
    pub source: Option<SourceSpec>,
    /// Playback rate of the source, frames per second (`None`: a recording's own timestamps, a
    /// frame folder's 10 fps, the simulator's own rate).
    pub fps: Option<f64>,
    /// Play the source again each time it ends (soak tests, demonstrations).
    pub loop_source: bool,
    /// Fault injection: deliver this many frames, then none (a frozen camera).
    pub stall_after_frames: Option<u64>,
    /// The actuator.
    pub actuator: ActuatorSpec,
    /// Control ticks per second (also between frames). Default 100.
    pub tick_hz: f64,
    /// Simulated time: advances by one tick per step, no sleeping (deterministic).
    pub virtual_time: bool,
    /// Stop after this much loop time, s.
    pub duration_s: Option<f64>,
    /// Without a depth source: run this long after the script's last event, s. Default 3.
    pub tail_s: f64,
    /// Print the stats line every this many seconds of loop time.
    pub stats_every_s: Option<f64>,
    /// Scripted inputs.
    pub script: Option<Script>,
    /// Injected faults ([`inject`]).
    pub inject: Vec<inject::Injection>,
}

impl Default for RunOptions {
    fn default() -> Self {
        Self::from_config(RunConfig::default())
    }
}

impl RunOptions {
    /// The options of a run with `config` (resolved by [`RunConfig::resolve`]) and the defaults
    /// of everything else: no source, the simulated glove, 100 ticks per second in real time.
    pub fn from_config(config: RunConfig) -> Self {
        Self {
            controller: config.controller,
            detect: config.detect,
            source: None,
            fps: None,
            loop_source: false,
            stall_after_frames: None,
            actuator: ActuatorSpec::Sim(Default::default()),
            tick_hz: 100.0,
            virtual_time: false,
            duration_s: None,
            tail_s: 3.0,
            stats_every_s: None,
            script: None,
            inject: Vec::new(),
        }
    }
}

/// Checks that an optional setting is a finite value > 0; the error names `name` (the flag).
pub fn check_positive(name: &str, v: Option<f64>) -> anyhow::Result<()> {
    if let Some(x) = v {
        anyhow::ensure!(
            x.is_finite() && x > 0.0,
            "{name}: expected a finite value > 0, got {x}"
        );
    }
    Ok(())
}

impl RunOptions {
    /// Checks the options before anything is opened or moves; the messages name the CLI flag.
    pub fn validate(&self) -> anyhow::Result<()> {
        anyhow::ensure!(
            self.tick_hz.is_finite() && (1.0..=10_000.0).contains(&self.tick_hz),
            "--tick-hz: expected 1..=10000 ticks per second, got {}",
            self.tick_hz
        );
        check_positive("--fps", self.fps)?;
        check_positive("--duration-s", self.duration_s)?;
        check_positive("--stats-every", self.stats_every_s)?;
        anyhow::ensure!(
            self.tail_s.is_finite() && self.tail_s >= 0.0,
            "--tail-s: expected a finite value >= 0, got {}",
            self.tail_s
        );
        self.controller
            .validate()
            .map_err(|e| anyhow::anyhow!("controller configuration: {e}"))?;
        if self.controller.mode == ModeKind::Vision && self.source.is_none() {
            anyhow::bail!(
                "--mode vision needs --source (e.g. --source sim:approach, --source dir:FRAMES)"
            );
        }
        if self.source.is_none() && self.script.is_none() && self.duration_s.is_none() {
            anyhow::bail!("without --source, give --script FILE or --duration-s S");
        }
        if self.virtual_time && self.source.as_ref().is_some_and(SourceSpec::is_network) {
            anyhow::bail!(
                "--source {} is a live stream and runs in real time; use --clock real",
                self.source_label()
            );
        }
        if self.virtual_time && self.actuator.needs_real_time() {
            anyhow::bail!(
                "--actuator {} runs in real time; use --clock real",
                self.actuator.describe()
            );
        }
        Ok(())
    }

    /// The source, for the log's start line and messages.
    pub fn source_label(&self) -> String {
        self.source
            .as_ref()
            .map_or_else(|| "none".to_string(), SourceSpec::describe)
    }

    /// Opens the frame delivery: in simulated time on the loop's thread, in real time from a
    /// producer thread whose schedule starts at `start`.
    pub fn open_inbox(&self, start: Instant) -> anyhow::Result<Option<Box<dyn Inbox>>> {
        Ok(match &self.source {
            Some(s) if self.virtual_time => Some(Box::new(VirtualInbox::new(
                s,
                self.fps,
                self.loop_source,
                self.stall_after_frames,
            )?)),
            Some(s) => Some(Box::new(ThreadInbox::spawn(
                s.clone(),
                self.fps,
                self.loop_source,
                self.stall_after_frames,
                start,
            )?)),
            None => None,
        })
    }
}

/// Requests from outside the loop (stdin, a signal handler): each flag is taken once.
#[derive(Debug, Default)]
pub struct Requests {
    /// End the run (released state, log flushed).
    pub stop: AtomicBool,
    /// Print the stats line now.
    pub stats: AtomicBool,
    /// Release the grasp.
    pub release: AtomicBool,
    /// Arm / re-arm.
    pub arm: AtomicBool,
    /// A termination signal (SIGINT, SIGTERM, SIGHUP) asks the run to end: released state, log
    /// flushed, [`EndReason::Signal`].
    pub signal: AtomicBool,
}

/// Why the loop ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum EndReason {
    /// The depth source has no more frames.
    EndOfStream,
    /// No depth source, and the script (plus the tail) is over.
    ScriptEnd,
    /// `duration_s` reached.
    Duration,
    /// A stop request (stdin `q`).
    Stopped,
    /// A termination signal (SIGINT, SIGTERM, SIGHUP).
    Signal,
    /// The depth source failed.
    SourceFailed(String),
    /// Another error (actuator, detector, log).
    Error(String),
}

impl EndReason {
    /// The code in the log's `shutdown` record.
    pub fn code(&self) -> &'static str {
        match self {
            EndReason::EndOfStream => "end_of_stream",
            EndReason::ScriptEnd => "script_end",
            EndReason::Duration => "duration",
            EndReason::Stopped => "stopped",
            EndReason::Signal => "signal",
            EndReason::SourceFailed(_) => "source_failed",
            EndReason::Error(_) => "error",
        }
    }
    fn detail(&self) -> Option<&str> {
        match self {
            EndReason::SourceFailed(s) | EndReason::Error(s) => Some(s),
            _ => None,
        }
    }
    fn text(&self) -> String {
        match self {
            EndReason::EndOfStream => "end of stream".into(),
            EndReason::ScriptEnd => "end of script".into(),
            EndReason::Duration => "duration reached".into(),
            EndReason::Stopped => "stopped".into(),
            EndReason::Signal => "stopped by a signal".into(),
            EndReason::SourceFailed(s) => format!("source failed: {s}"),
            EndReason::Error(s) => format!("error: {s}"),
        }
    }
}

/// What a run did.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// Why it ended.
    pub end: EndReason,
    /// The shutdown release (`Err` = it failed, in words).
    pub released: Result<Released, String>,
    /// The supervisor faulted at some point.
    pub faulted: bool,
    /// The shutdown release was not confirmed (failed, or the glove did not report open).
    pub release_unconfirmed: bool,
    /// Frames the source could not deliver or the detector refused (each logged).
    pub frame_errors: u64,
    /// Every fault the supervisor latched during the run (also those cleared by a re-arm).
    pub faults_seen: FaultSet,
    /// Grasps started (transitions into Closing).
    pub closes: u64,
    /// Statistics.
    pub summary: Summary,
    /// What the visualisation logged (`Err`: it failed), if it was on; set by the caller that
    /// owns it.
    pub viz: Option<Result<String, String>>,
}

impl Outcome {
    /// How the run ended, for the exit status ([`RunOutcome::exit_code`], documented in
    /// `docs/safety.md`): an unconfirmed release at the end is an actuator failure; then the
    /// faults the supervisor latched during the run ([`RunOutcome::from_run`]); a run ended by
    /// an error is a usage error (2) unless a fault outranks it.
    pub fn run_outcome(&self) -> RunOutcome {
        if self.release_unconfirmed {
            return RunOutcome::ActuatorFailure;
        }
        let mut faults = self.faults_seen;
        if self.end == EndReason::Signal {
            faults.insert(exograsp_control::Fault::Signal);
        }
        match RunOutcome::from_run(faults, self.frame_errors) {
            RunOutcome::Success | RunOutcome::FrameErrors
                if matches!(self.end, EndReason::Error(_) | EndReason::SourceFailed(_))
                    || matches!(&self.viz, Some(Err(_))) =>
            {
                RunOutcome::Usage
            }
            o => o,
        }
    }
}

/// Output sinks of a run.
pub struct Sinks<'a> {
    /// The records of the run (the JSON-lines `--log`, or memory).
    pub log: Option<&'a mut dyn log::RecordSink>,
    /// Timeline lines (human-readable), as they happen.
    pub timeline: &'a mut dyn FnMut(&str),
    /// Stats lines (on request and every `stats_every_s`).
    pub stats: &'a mut dyn FnMut(&str),
    /// Visualisation: every processed frame after its servo command, and every tick.
    pub viz: Option<&'a mut dyn visualise::Visualiser>,
}

impl Sinks<'_> {
    fn log(&mut self, r: Record) -> anyhow::Result<()> {
        match self.log.as_deref_mut() {
            Some(l) => l.write(&r),
            None => Ok(()),
        }
    }
    fn flush(&mut self) -> anyhow::Result<()> {
        match self.log.as_deref_mut() {
            Some(l) => l.flush(),
            None => Ok(()),
        }
    }
}

/// Opens the frame delivery and the actuator of `options` and runs the loop to its end (see
/// [`RunLoop::run`]).
pub fn run(
    options: &RunOptions,
    sinks: &mut Sinks<'_>,
    requests: &Requests,
) -> anyhow::Result<Outcome> {
    options.validate()?;
    let inbox = options.open_inbox(Instant::now())?;
    let mut actuator = options.actuator.open()?;
    RunLoop::new(options, inbox, actuator.as_mut(), sinks)?.run(requests)
}

/// Per-run counters and state of the loop between steps.
struct LoopState {
    stats: Stats,
    timeline: Timeline,
    last_extent_mm: Option<[f64; 3]>,
    /// The controller's target's track and the largest extent seen of it, mm.
    target_extent_mm: Option<(Option<u64>, [f64; 3])>,
    faulted: bool,
    faults_seen: FaultSet,
    /// A termination signal has been received (kept set for the supervisor).
    signal: bool,
    frame_errors: u64,
    closes: u64,
    now_s: f64,
    next_stats_s: Option<f64>,
    injector: inject::Injector,
    /// The controller's phase after the previous step, and the loop time it was entered at
    /// (phase-triggered injections).
    phase: (Phase, f64),
}

/// The newest frame and what Algorithm 1 made of it.
struct Processed {
    delivered: Delivered,
    /// `None` when the detector refused the frame (logged as a source error).
    detection: Option<(Detection, FrameInfo)>,
}

/// The run loop: owns frame delivery, detector, controller and script player; drives an
/// actuator and writes to sinks. Build with [`RunLoop::new`], then [`RunLoop::run`] (or
/// [`RunLoop::step`] from a caller that keeps its own clock).
pub struct RunLoop<'o, 'a, 's> {
    options: &'o RunOptions,
    inbox: Option<Box<dyn Inbox>>,
    detector: Detector,
    controller: Controller,
    actuator: &'a mut dyn Actuator,
    sinks: &'a mut Sinks<'s>,
    player: Option<ScriptPlayer<'o>>,
    clock: WallClock,
    st: LoopState,
}

impl<'o, 'a, 's> RunLoop<'o, 'a, 's> {
    /// Builds the controller and the detector and writes the log's `start` record. Fails before
    /// anything moves on bad options.
    pub fn new(
        options: &'o RunOptions,
        inbox: Option<Box<dyn Inbox>>,
        actuator: &'a mut dyn Actuator,
        sinks: &'a mut Sinks<'s>,
    ) -> anyhow::Result<Self> {
        options.validate()?;
        anyhow::ensure!(
            !(options.virtual_time && actuator.needs_real_time()),
            "--actuator {} runs in real time; use --clock real",
            actuator.describe()
        );
        let mode = options.controller.mode;
        anyhow::ensure!(
            mode != ModeKind::Vision || inbox.is_some(),
            "--mode vision needs a depth source (--source)"
        );
        let controller = Controller::new(options.controller.clone())?;
        let detector = Detector::new(options.detect.clone())?;
        sinks.log(Record::Start(Box::new(record::Start {
            version: record::LOG_VERSION,
            source: options.source_label(),
            actuator: actuator.describe(),
            mode,
            time: if options.virtual_time {
                "virtual"
            } else {
                "real"
            }
            .to_string(),
            tick_hz: options.tick_hz,
            control: options.controller.clone(),
            detect: Some(options.detect.clone()),
        })))?;
        let player = options
            .script
            .as_ref()
            .map(|s| ScriptPlayer::new(s, options.controller.fsr.clone()));
        Ok(Self {
            options,
            inbox,
            detector,
            controller,
            actuator,
            sinks,
            player,
            clock: WallClock::start(),
            st: LoopState {
                stats: Stats::default(),
                timeline: Timeline::new(),
                last_extent_mm: None,
                target_extent_mm: None,
                faulted: false,
                faults_seen: FaultSet::default(),
                signal: false,
                frame_errors: 0,
                closes: 0,
                now_s: 0.0,
                next_stats_s: options.stats_every_s,
                injector: inject::Injector::new(&options.inject),
                phase: (Phase::Idle, 0.0),
            },
        })
    }

    /// Runs the loop until its end — in simulated time one tick per step, in real time on the
    /// fixed tick grid, waking early when a frame arrives — then releases the glove and flushes
    /// the log. Errors inside the loop end it through the release path and are reported in
    /// [`Outcome::end`].
    pub fn run(mut self, requests: &Requests) -> anyhow::Result<Outcome> {
        let start = Instant::now();
        let period = 1.0 / self.options.tick_hz;
        let mut k: u64 = 0;
        let end = loop {
            let now_s = if self.options.virtual_time {
                k as f64 * period
            } else {
                start.elapsed().as_secs_f64()
            };
            match self.step(now_s, requests) {
                Ok(None) => {}
                Ok(Some(end)) => break end,
                Err(e) => break EndReason::Error(format!("{e:#}")),
            }
            k += 1;
            if !self.options.virtual_time {
                // Next tick on the fixed grid; wake early when a frame arrives.
                let elapsed = start.elapsed().as_secs_f64();
                let next = ((elapsed / period).floor() + 1.0) * period;
                let deadline = start + Duration::from_secs_f64(next);
                match self.inbox.as_deref_mut() {
                    Some(i) => i.wait(deadline),
                    None => {
                        let now = Instant::now();
                        if deadline > now {
                            std::thread::sleep(deadline - now);
                        }
                    }
                }
            }
        };
        Ok(self.shutdown(end))
    }

    /// One loop step at loop time `now_s` (non-decreasing); `Some` when the run is over (the
    /// caller then ends it with [`RunLoop::run`]'s shutdown, i.e. by dropping into `run`, or
    /// by [`RunLoop::shutdown`]).
    pub fn step(&mut self, now_s: f64, requests: &Requests) -> anyhow::Result<Option<EndReason>> {
        self.st.now_s = now_s;
        if self.st.signal {
            // The step after the signal reached the supervisor: end through the release path.
            return Ok(Some(EndReason::Signal));
        }
        self.st.signal = requests.signal.load(Ordering::SeqCst);
        if requests.stop.swap(false, Ordering::SeqCst) {
            return Ok(Some(EndReason::Stopped));
        }
        if self.options.duration_s.is_some_and(|d| now_s >= d - 1e-9) {
            return Ok(Some(EndReason::Duration));
        }
        // 1. The newest frame.
        let (delivered, delivery) = match self.take_frame(now_s)? {
            Ok(d) => d,
            Err(end) => return Ok(Some(end)),
        };
        let delivered = self.inject_frame(delivered, now_s)?;
        let picked = Instant::now();
        if self.script_over(now_s) {
            return Ok(Some(EndReason::ScriptEnd));
        }
        // 2. Algorithm 1.
        let frame = match delivered {
            Some(d) => Some(self.detect(d, now_s)?),
            None => None,
        };
        // 3–5. Actuator, script, user requests → control → command.
        let reading = self.sense(now_s)?;
        let phase_before = self.st.phase.0;
        let out = self.control(&frame, &reading, requests, now_s);
        if out.state.mode.phase != self.st.phase.0 {
            self.st.phase = (out.state.mode.phase, now_s);
        }
        if let Some(p) = &frame {
            self.actuator.on_frame(p.delivered.frame.frame.frame_number);
        }
        self.actuator.actuate(out.servo_command, now_s)?;
        let latency_ms = frame
            .as_ref()
            .map(|p| p.delivered.arrived.elapsed().as_secs_f64() * 1000.0);
        let processing_ms = picked.elapsed().as_secs_f64() * 1000.0;
        if out.state.supervisor == SupervisorState::Faulted {
            self.st.faulted = true;
        }
        self.st.faults_seen = self.st.faults_seen.union(out.state.latched_faults);
        let force_n = reading.contact_force_n.or(out.state.force_n);
        // 6. Visualisation, after the command went out (hands over, never waits in real time).
        self.visualise(&frame, &out, force_n, now_s);
        // 7. Log and timeline.
        self.record(
            &frame,
            &out,
            force_n,
            latency_ms,
            processing_ms,
            phase_before,
            now_s,
        )?;
        // 8. Stats on demand.
        self.stats_line(delivery, requests, now_s);
        Ok(None)
    }

    /// Polls the inbox: the newest frame (if one arrived) and the delivery counters, or the end
    /// of the stream.
    #[allow(clippy::type_complexity)]
    fn take_frame(
        &mut self,
        now_s: f64,
    ) -> anyhow::Result<Result<(Option<Delivered>, InboxStats), EndReason>> {
        let Some(inbox) = self.inbox.as_deref_mut() else {
            return Ok(Ok((None, InboxStats::default())));
        };
        let poll = inbox.poll(now_s);
        let delivery = inbox.stats();
        for e in &poll.errors {
            self.st.frame_errors += 1;
            self.sinks.log(Record::SourceError(record::SourceError {
                time_s: now_s,
                message: e.clone(),
            }))?;
            (self.sinks.timeline)(&timeline::line(now_s, None, &format!("source error: {e}")));
        }
        Ok(match poll.ended {
            Some(Ok(())) => Err(EndReason::EndOfStream),
            Some(Err(e)) => Err(EndReason::SourceFailed(e)),
            None => Ok((poll.frame, delivery)),
        })
    }

    /// Starts the injections due now (logged) and applies the image faults to the frame.
    fn inject_frame(
        &mut self,
        delivered: Option<Delivered>,
        now_s: f64,
    ) -> anyhow::Result<Option<Delivered>> {
        if self.st.injector.is_empty() {
            return Ok(delivered);
        }
        for s in self
            .st
            .injector
            .update(now_s, self.st.phase.0, self.st.phase.1)
        {
            self.sinks.log(Record::Inject(record::Inject {
                time_s: s.time_s,
                until_s: s.until_s,
                kind: s.kind.to_string(),
            }))?;
            (self.sinks.timeline)(&timeline::line(
                now_s,
                None,
                &format!(
                    "inject: {} from {:.2} s to {:.2} s",
                    s.kind, s.time_s, s.until_s
                ),
            ));
        }
        Ok(delivered.and_then(|mut d| {
            let frame = self.st.injector.frame(now_s, Some(d.frame.frame))?;
            d.frame.frame = frame;
            Some(d)
        }))
    }

    /// Reads the actuator, with the injected actuator faults applied.
    fn sense(&mut self, now_s: f64) -> anyhow::Result<Reading> {
        anyhow::ensure!(
            !self.st.injector.actuator_dead(now_s),
            "{}: no answer (injected actuator failure)",
            self.actuator.describe()
        );
        let mut reading = self.actuator.sense(now_s)?;
        if let Some(s) = reading.status.as_mut() {
            s.heartbeat = self.st.injector.heartbeat(now_s, s.heartbeat);
        }
        if let Some(v) = self.st.injector.fsr(now_s) {
            reading.fsr_adc = Some(v);
        }
        Ok(reading)
    }

    /// Without a depth source: the script and its tail are over.
    fn script_over(&self, now_s: f64) -> bool {
        let o = self.options;
        self.inbox.is_none()
            && self.player.as_ref().is_none_or(|p| p.finished())
            && now_s >= o.script.as_ref().map_or(0.0, |s| s.duration_s()) + o.tail_s - 1e-9
    }

    /// Runs Algorithm 1 on a delivered frame; a frame the detector refuses is logged.
    fn detect(&mut self, delivered: Delivered, now_s: f64) -> anyhow::Result<Processed> {
        let f = &delivered.frame.frame;
        let color = f.color.as_ref().map(exograsp_core::ColorImage::view);
        let detection =
            match self
                .detector
                .detect_with_color(&f.depth, color, &f.intrinsics, &mut self.clock)
            {
                Ok(det) => {
                    let info = FrameInfo::from_depth(f.frame_number, &f.depth)
                        .with_source_time_s(f.timestamp_s);
                    if let Some(t) = det.target {
                        self.st.last_extent_mm = det
                            .clusters
                            .iter()
                            .find(|c| c.id == t.id)
                            .map(|c| c.extent_mm);
                    }
                    Some((det, info))
                }
                Err(e) => {
                    self.st.frame_errors += 1;
                    let msg = format!("{}: {e}", f.origin);
                    self.sinks.log(Record::SourceError(record::SourceError {
                        time_s: now_s,
                        message: msg.clone(),
                    }))?;
                    (self.sinks.timeline)(&timeline::line(now_s, Some(f.frame_number), &msg));
                    None
                }
            };
        Ok(Processed {
            delivered,
            detection,
        })
    }

    /// The controller step for this step's inputs; tells the actuator what is about to be
    /// grasped (simulated contact).
    fn control(
        &mut self,
        frame: &Option<Processed>,
        reading: &Reading,
        requests: &Requests,
        now_s: f64,
    ) -> Output {
        let tick = self
            .player
            .as_mut()
            .map(|p| p.advance(now_s))
            .unwrap_or_default();
        let fsr: Option<u16> = self
            .st
            .injector
            .fsr(now_s)
            .or(tick.fsr_adc)
            .or(reading.fsr_adc);
        let commands = UserCommands {
            arm: tick.commands.arm || requests.arm.swap(false, Ordering::SeqCst),
            disarm: tick.commands.disarm,
            release: tick.commands.release || requests.release.swap(false, Ordering::SeqCst),
        };
        let inputs = Inputs {
            depth: frame
                .as_ref()
                .and_then(|p| p.detection.as_ref())
                .map(|(det, info)| DepthInput {
                    info: *info,
                    detection: det,
                }),
            fsr_adc: fsr.as_slice(),
            buttons: tick.buttons,
            actuator: reading.status,
            estop: tick.estop,
            commands,
        };
        let safety = SafetyInputs {
            signal: self.st.signal,
            board_faults: reading.board_faults,
            release_confirmed: reading.release_confirmed,
            release_failed: false,
            closure_measured: reading.closure_measured,
        };
        let out = self.controller.step_with(&inputs, &safety, now_s);
        // What the glove is about to close on: the controller's target's cluster, if this
        // frame shows it (the intent lock may not be eq. 14's target).
        // Per track the largest extent seen (near contact the camera sees only part of it).
        if let (Some(t), Some((det, _))) = (
            out.state.target,
            frame.as_ref().and_then(|p| p.detection.as_ref()),
        ) {
            let seen = t
                .cluster_id
                .and_then(|id| det.clusters.iter().find(|c| c.id == id));
            if let Some(c) = seen {
                let e = c.extent_mm;
                self.st.target_extent_mm = Some(match self.st.target_extent_mm {
                    Some((track, old)) if t.track_id.is_some() && track == t.track_id => (
                        track,
                        [old[0].max(e[0]), old[1].max(e[1]), old[2].max(e[2])],
                    ),
                    _ => (t.track_id, e),
                });
                self.st.last_extent_mm = self.st.target_extent_mm.map(|(_, e)| e);
            }
        }
        for ev in &out.events {
            if let EventKind::Mode { to, .. } = ev.kind {
                match to {
                    Phase::Closing => {
                        self.st.closes += 1;
                        let extent = self.st.last_extent_mm.unwrap_or(DEFAULT_OBJECT_EXTENT_MM);
                        self.actuator.set_object(Some(extent));
                    }
                    Phase::Idle => self.actuator.set_object(None),
                    _ => {}
                }
            }
        }
        out
    }

    fn visualise(&mut self, frame: &Option<Processed>, out: &Output, force_n: Option<f64>, t: f64) {
        let Some(v) = self.sinks.viz.as_deref_mut() else {
            return;
        };
        let t0 = Instant::now();
        if let Some((p, (det, _))) = frame
            .as_ref()
            .and_then(|p| p.detection.as_ref().map(|d| (p, d)))
        {
            let f = &p.delivered.frame.frame;
            v.frame(
                t,
                f.frame_number,
                &self.detector,
                &f.depth,
                &f.intrinsics,
                det,
                out.state.tau_mm,
            );
            self.st
                .stats
                .viz_handoff(t0.elapsed().as_secs_f64() * 1000.0);
        }
        v.tick(&visualise::Tick {
            now_s: t,
            servo_command: out.servo_command,
            phase: out.state.mode.phase,
            supervisor: out.state.supervisor,
            closure: out.state.closure,
            force_n,
        });
    }

    /// Timeline lines and log records of the step: supervisor events first, then the frame,
    /// then every event.
    #[allow(clippy::too_many_arguments)]
    fn record(
        &mut self,
        frame: &Option<Processed>,
        out: &Output,
        force_n: Option<f64>,
        latency_ms: Option<f64>,
        processing_ms: f64,
        phase_before: Phase,
        now_s: f64,
    ) -> anyhow::Result<()> {
        let truth = frame
            .as_ref()
            .and_then(|p| p.delivered.frame.truth.as_ref());
        let view = StepView {
            command: out.servo_command,
            closure: out.state.closure,
            force_n,
            delay_s: self.options.controller.vision.delay_s,
            truth: truth.map(|t| timeline::truth_note(Some(t))),
            phase_before,
        };
        let is_sup = |e: &&exograsp_control::Event| matches!(e.kind, EventKind::Supervisor { .. });
        for ev in out.events.iter().filter(is_sup) {
            if let Some(l) = self.st.timeline.event(ev, &view) {
                (self.sinks.timeline)(&l);
            }
        }
        if let Some((p, (det, _))) = frame
            .as_ref()
            .and_then(|p| p.detection.as_ref().map(|d| (p, d)))
        {
            let number = p.delivered.frame.frame.frame_number;
            // The controller's target (eq. 14's, or the intent rule's lock), else the detector's.
            let target = out.state.target.as_ref();
            self.st.stats.frame(
                now_s,
                latency_ms.unwrap_or(0.0),
                processing_ms,
                Some(&det.timing_ms),
            );
            if let Some(l) = self.st.timeline.frame(
                now_s,
                number,
                det,
                out.state.target_distance_mm,
                out.state.tau_mm,
                truth,
            ) {
                (self.sinks.timeline)(&l);
            }
            self.sinks.log(Record::Frame(record::FrameRecord {
                time_s: now_s,
                frame: number,
                status: det.status,
                target_track_id: target.and_then(|t| t.track_id),
                target_cluster_id: target.map_or(det.target.map(|t| t.id), |t| t.cluster_id),
                target_centroid_mm: target
                    .map_or(det.target.map(|t| t.centroid_mm), |t| Some(t.centroid_mm)),
                target_locked: target.is_some_and(|t| t.locked),
                target_near_mm: None,
                target_distance_mm: out.state.target_distance_mm,
                tau_mm: out.state.tau_mm,
                phase: out.state.mode.phase,
                supervisor: out.state.supervisor,
                command: out.servo_command,
                closure: out.state.closure,
                force_n,
                latency_ms,
                processing_ms,
                truth: truth.map(record::TruthRecord::from),
            }))?;
        }
        for ev in &out.events {
            self.sinks.log(Record::Event(record::EventRecord {
                time_s: ev.time_s,
                frame: ev.frame,
                phase: out.state.mode.phase,
                supervisor: out.state.supervisor,
                command: out.servo_command,
                target_distance_mm: out.state.target_distance_mm,
                event: ev.kind.clone(),
            }))?;
            if is_sup(&ev) {
                continue;
            }
            if let Some(l) = self.st.timeline.event(ev, &view) {
                (self.sinks.timeline)(&l);
            }
        }
        if frame.is_some() || !out.events.is_empty() {
            self.sinks.flush()?;
        }
        Ok(())
    }

    /// The stats line, when due or asked for.
    fn stats_line(&mut self, delivery: InboxStats, requests: &Requests, now_s: f64) {
        let due = self.st.next_stats_s.is_some_and(|t| now_s >= t - 1e-9);
        if due || requests.stats.swap(false, Ordering::SeqCst) {
            if let (Some(t), Some(every)) = (self.st.next_stats_s, self.options.stats_every_s) {
                if due {
                    self.st.next_stats_s = Some(t + every);
                }
            }
            for l in self.st.stats.summary(delivery, now_s).lines() {
                (self.sinks.stats)(&format!("t={now_s:.1} s  {l}"));
            }
        }
    }

    /// Ends the run: stops the frame producer, releases the glove, writes the `shutdown`,
    /// `released` and `end` records and flushes the log.
    pub fn shutdown(mut self, end: EndReason) -> Outcome {
        let now_s = self.st.now_s;
        let delivery = self.inbox.as_ref().map(|i| i.stats()).unwrap_or_default();
        drop(self.inbox.take());
        let released = if self.st.injector.actuator_dead(now_s) {
            Err(format!(
                "{}: no answer (injected actuator failure)",
                self.actuator.describe()
            ))
        } else {
            self.actuator.release(now_s).map_err(|e| format!("{e:#}"))
        };
        let mut log_result = self.sinks.log(Record::Shutdown(record::Shutdown {
            time_s: now_s,
            reason: end.code().to_string(),
            detail: end.detail().map(str::to_string),
        }));
        let rel_text = match &released {
            Ok(r) => {
                let _ = self.sinks.log(Record::Released(record::Released {
                    time_s: now_s + r.took_s,
                    open: r.open,
                    outcome: record::ReleaseOutcome::Done {
                        closure: r.closure,
                        took_s: r.took_s,
                    },
                }));
                format!(
                    "{}{} in {:.1} s",
                    if r.open {
                        "glove open"
                    } else {
                        "glove NOT confirmed open"
                    },
                    r.closure
                        .map_or_else(String::new, |c| format!(" (closure {c:.2})")),
                    r.took_s
                )
            }
            Err(e) => {
                let _ = self.sinks.log(Record::Released(record::Released {
                    time_s: now_s,
                    open: false,
                    outcome: record::ReleaseOutcome::Failed { error: e.clone() },
                }));
                format!("release FAILED: {e}")
            }
        };
        // A release the actuator does not confirm escalates: the run counts as faulted, an
        // alarm record goes to the log and the exit status is ActuatorFailure.
        let release_unconfirmed = !released.as_ref().is_ok_and(|r| r.open);
        if release_unconfirmed {
            self.st.faulted = true;
            let _ = self.sinks.log(Record::Alarm(record::Alarm {
                time_s: now_s,
                alarm: "release_not_confirmed".to_string(),
                detail: rel_text.clone(),
            }));
        }
        (self.sinks.timeline)(&timeline::line(
            now_s,
            None,
            &format!("{} — {rel_text}", end.text()),
        ));
        let summary = self.st.stats.summary(delivery, now_s);
        if log_result.is_ok() {
            log_result = self.sinks.log(Record::End(record::End {
                closes: self.st.closes,
                faulted: self.st.faulted,
                summary: summary.clone(),
            }));
        }
        let flushed = self.sinks.flush();
        let end = match (end, log_result.and(flushed)) {
            (EndReason::Error(e), _) => EndReason::Error(e),
            (_, Err(e)) => EndReason::Error(format!("{e:#}")),
            (e, Ok(())) => e,
        };
        Outcome {
            end,
            released,
            faulted: self.st.faulted,
            release_unconfirmed,
            frame_errors: self.st.frame_errors,
            faults_seen: self.st.faults_seen,
            closes: self.st.closes,
            summary,
            viz: None,
        }
    }
}
