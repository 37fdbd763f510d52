//! `exograsp run`: the real-time control loop — a depth source, a control mode, an actuator.
//!
//! ```text
//! exograsp run --source SRC --mode vision|force|button --actuator sim|serial:PORT
//!              [--config FILE] [--set K=V] [--control FILE] [--script FILE] [--log FILE]
//! ```
//!
//! - `SRC`: `dir:PATH` or `PATH` (a frame folder, played at `--fps`, default 10), `bag:FILE`
//!   (a RealSense recording, at its own timestamps unless `--fps`), `sim:approach[:OBJECT]`
//!   (an approach sequence rendered live by the simulator at `--fps`, seeded by `--seed`; the
//!   same grammar as every command's `--source`, see `exograsp_runtime::source`).
//! - The newest frame is always the one processed (single-slot mailbox, drops counted); the
//!   controller ticks at `--tick-hz` (100) also between frames.
//! - `--clock simulated`: simulated time (one tick per step, no sleeping; deterministic).
//!   Default: `--clock real`, real
//!   monotonic time.
//! - On stdin (with `--stdin`): `s` prints the stats line, `r` releases, `a` re-arms, `q` stops
//!   (released state, log flushed). `--stats-every S` prints the stats line every S seconds.
//! - `--rerun` / `--rerun-save FILE.rrd` (binaries built with `--features rerun`): every
//!   processed frame and controller tick streamed to Rerun, off the loop's thread; in real time
//!   a frame arriving while the logger is busy is skipped for visualisation, never waited for
//!   (see `crate::viz`).
//! - Exit status ([`exograsp_control::RunOutcome`], `docs/safety.md`): 0 = the run ended
//!   normally, 1 = frames could not be read or processed, 2 = a usage error or an error that
//!   ended the run, 3 = a safety fault latched, 4 = an actuator failure (heartbeat, board fault,
//!   the release not confirmed: ALARM), 5 = stopped by SIGINT / SIGTERM / SIGHUP. The glove is released and the log flushed first
//!   whenever the loop had started.

use std::io::{BufRead, Write};
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::Ordering;
use std::sync::Arc;

use anyhow::Context;
use exograsp_control::script::Script;
use exograsp_control::ModeKind;
use exograsp_runtime::actuator::ActuatorSpec;
use exograsp_runtime::source::{parse_size, SimSpec, SourceSpec};
use exograsp_runtime::{check_positive, EndReason, Outcome, Requests, RunLoop, RunOptions, Sinks};

use super::config::{resolve_run, ControllerArgs, DetectorArgs};
use crate::viz::{RerunArgs, RunViz};

/// Control mode on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Mode {
    /// Vision-based: eq. 15 with the 3 s delay (needs --source).
    Vision,
    /// Force-sensing: the fingertip FSR (scripted with --script, or the glove's own).
    Force,
    /// Push-button (scripted with --script).
    Button,
}

/// The clock a run goes by (`--clock`, in `run` and `demo`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Clock {
    /// Monotonic real time: the loop sleeps until the next tick or frame is due.
    Real,
    /// Simulated time: one tick per step, no sleeping; deterministic.
    Simulated,
}

/// Arguments of `exograsp run`.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// The depth source (optional in the force and button modes; a `sim:approach` source's keys
    /// not given come from --seed, --sim-frames, --fps, --sim-size, --sim-dwell-s).
    #[command(flatten)]
    pub source: super::args::OptionalSourceArgs,
    /// Control mode.
    #[arg(long, value_enum, default_value_t = Mode::Vision)]
    pub mode: Mode,
    /// Actuator: `sim` (simulated glove) or `serial:PORT` (the glove's microcontroller, e.g.
    /// the pty printed by `exograsp virtual-mcu`).
    #[arg(long, value_name = "ACT", default_value = "sim")]
    pub actuator: String,
    #[command(flatten)]
    pub detector: DetectorArgs,
    #[command(flatten)]
    pub controller: ControllerArgs,
    /// Scripted inputs (CSV `time_s,event[,value]`: grasp_button, release_button, fsr_adc,
    /// force_n, estop, arm, disarm, release).
    #[arg(long, value_name = "FILE")]
    pub script: Option<PathBuf>,
    /// JSON-lines event log (refused if the file exists, unless --overwrite).
    #[arg(long, value_name = "FILE")]
    pub log: Option<PathBuf>,
    /// Replace an existing --log or --rerun-save file.
    #[arg(long)]
    pub overwrite: bool,
    #[command(flatten)]
    pub rerun: RerunArgs,
    /// Playback / render rate, frames per second (frame folders default to 10; recordings use
    /// their own timestamps unless this is given).
    #[arg(long, value_name = "FPS")]
    pub fps: Option<f64>,
    /// Play the source again each time it ends (frame numbers keep increasing; a recording
    /// needs --fps); stop with --duration-s, `q` or a signal.
    #[arg(long = "loop")]
    pub loop_source: bool,
    /// The loop's clock: `real` (monotonic time, sleeping between ticks) or `simulated`
    /// (deterministic, as fast as the machine goes, no sleeping).
    #[arg(long, value_enum, default_value_t = Clock::Real, value_name = "CLOCK")]
    pub clock: Clock,
    /// Controller ticks per second (between frames too).
    #[arg(long, default_value_t = 100.0, value_name = "HZ")]
    pub tick_hz: f64,
    /// Stop after this many seconds of loop time.
    #[arg(long, value_name = "S")]
    pub duration_s: Option<f64>,
    /// Arm as soon as the system is healthy (a valid frame in the vision mode, a live actuator
    /// heartbeat, the FSR in range), for unattended runs. Default: start disarmed; arm with `a`
    /// on stdin (--stdin) or a script `arm` line.
    #[arg(long)]
    pub arm: bool,
    /// Start disarmed: the default (kept for older scripts).
    #[arg(long, hide = true, conflicts_with = "arm")]
    pub start_disarmed: bool,
    /// Inject a fault (repeatable): `KIND@WHEN[+DURATION][=VALUE]`, KIND one of freeze,
    /// repeat, back, blank, constant, stall, fsr, heartbeat, actuator; WHEN a time in s or a
    /// phase with an offset (`closing+0.5`), e.g. `--inject freeze@holding+0.2+0.6`,
    /// `--inject fsr@closing+0.3=0` (see `exograsp_runtime::inject`).
    #[arg(long, value_name = "SPEC")]
    pub inject: Vec<String>,
    /// Fault injection: deliver this many frames, then none (a frozen camera).
    #[arg(long, value_name = "N")]
    pub stall_after_frames: Option<u64>,
    /// Print the stats line every this many seconds of loop time (stderr).
    #[arg(long, value_name = "S")]
    pub stats_every: Option<f64>,
    /// Read commands from stdin: `s` stats, `r` release, `a` arm, `q` stop.
    #[arg(long)]
    pub stdin: bool,
    /// Without --source: run this long after the script's last event, s.
    #[arg(long, default_value_t = 3.0, value_name = "S")]
    pub tail_s: f64,
    /// Intrinsics JSON for a frame folder (default: beside each frame).
    #[arg(long, value_name = "FILE")]
    pub intrinsics: Option<PathBuf>,
    /// Metres per depth unit for a frame folder.
    #[arg(long, value_name = "M")]
    pub depth_unit: Option<f64>,
    /// sim:approach: seed of the scene, trajectory and sensor noise.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// sim:approach: frames of the approach.
    #[arg(long, default_value_t = 100)]
    pub sim_frames: usize,
    /// sim:approach: image size WIDTHxHEIGHT.
    #[arg(long, default_value = "640x480", value_name = "WxH")]
    pub sim_size: String,
    /// sim:approach: after the approach the camera stays at the last pose this long, s.
    #[arg(long, default_value_t = 0.0, value_name = "S")]
    pub sim_dwell_s: f64,
    /// No timeline on stdout (the end report still goes to stderr).
    #[arg(long)]
    pub quiet: bool,
}

/// Everything `run` and `demo` need, validated, before anything moves.
pub(crate) struct Prepared {
    pub options: RunOptions,
    pub rerun: RerunArgs,
}

/// Parses and validates the arguments (files read, configurations checked).
pub(crate) fn prepare(a: &Args) -> anyhow::Result<Prepared> {
    check_positive("--depth-unit", a.depth_unit)?;
    a.rerun.check_available()?;
    let mode = match a.mode {
        Mode::Vision => ModeKind::Vision,
        Mode::Force => ModeKind::Force,
        Mode::Button => ModeKind::Button,
    };
    let config = resolve_run(&a.detector, &a.controller, mode, a.arm, "run")?;
    let script = match &a.script {
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .with_context(|| format!("reading --script {}", p.display()))?;
            Some(
                Script::parse(&text)
                    .map_err(|e| anyhow::anyhow!("--script {}: {e}", p.display()))?,
            )
        }
        None => None,
    };
    let (width, height) = parse_size("--sim-size", &a.sim_size).map_err(anyhow::Error::msg)?;
    let sim = SimSpec {
        object: "banana".into(),
        seed: a.seed,
        frames: a.sim_frames,
        fps: a.fps.unwrap_or(10.0),
        width,
        height,
        dwell_s: a.sim_dwell_s,
        min_target_px: exograsp_sim::min_target_px(&config.detect),
        ..SimSpec::default()
    };
    let source = match &a.source.source {
        Some(s) => Some(
            SourceSpec::parse(s, &sim)?.with_folder_options(a.intrinsics.clone(), a.depth_unit),
        ),
        None => None,
    };
    let options = RunOptions {
        source,
        fps: a.fps,
        loop_source: a.loop_source,
        stall_after_frames: a.stall_after_frames,
        actuator: ActuatorSpec::parse(&a.actuator).map_err(anyhow::Error::msg)?,
        tick_hz: a.tick_hz,
        virtual_time: a.clock == Clock::Simulated,
        duration_s: a.duration_s,
        tail_s: a.tail_s,
        stats_every_s: a.stats_every,
        script,
        inject: a
            .inject
            .iter()
            .map(|i| exograsp_runtime::inject::Injection::parse(i))
            .collect::<Result<_, _>>()
            .map_err(anyhow::Error::msg)?,
        ..RunOptions::from_config(config)
    };
    options.validate()?;
    Ok(Prepared {
        options,
        rerun: a.rerun.clone(),
    })
}

/// Opens the pieces and runs the loop; the timeline and stats lines go to the given sinks.
pub(crate) fn execute(
    p: &Prepared,
    log_path: Option<&std::path::Path>,
    overwrite: bool,
    requests: &Requests,
    timeline: &mut dyn FnMut(&str),
    stats: &mut dyn FnMut(&str),
) -> anyhow::Result<Outcome> {
    // The output files first: refusing to overwrite must happen before anything moves.
    if let (Some(rrd), false) = (&p.rerun.rerun_save, overwrite) {
        anyhow::ensure!(
            !rrd.exists(),
            "--rerun-save {}: the file exists; pass --overwrite to replace it",
            rrd.display()
        );
    }
    let mut log = match log_path {
        Some(path) => Some(exograsp_runtime::log::EventLog::create(path, overwrite)?),
        None => None,
    };
    let mut viz = RunViz::open(&p.rerun, overwrite, p.options.virtual_time)?;
    let inbox = p.options.open_inbox(std::time::Instant::now())?;
    let mut actuator = p.options.actuator.open()?;
    let mut sinks = Sinks {
        log: log
            .as_mut()
            .map(|l| l as &mut dyn exograsp_runtime::log::RecordSink),
        timeline,
        stats,
        viz: viz
            .as_mut()
            .map(|v| v as &mut dyn exograsp_runtime::visualise::Visualiser),
    };
    let mut outcome =
        RunLoop::new(&p.options, inbox, actuator.as_mut(), &mut sinks)?.run(requests)?;
    outcome.viz = viz.map(|v| v.finish().map_err(|e| format!("{e:#}")));
    Ok(outcome)
}

/// The exit status of a finished run ([`exograsp_control::RunOutcome`]); prints the end report
/// to stderr, with an ALARM line when the glove could not be confirmed open.
pub(crate) fn finish(outcome: &Outcome) -> anyhow::Result<ExitCode> {
    for l in outcome.summary.lines() {
        eprintln!("{l}");
    }
    match &outcome.viz {
        Some(Ok(l)) => eprintln!("{l}"),
        Some(Err(e)) => eprintln!("visualisation failed: {e}"),
        None => {}
    }
    let status = outcome.run_outcome();
    match &outcome.released {
        Err(e) => eprintln!(
            "exograsp: ALARM: the glove could not be released: {e} — open it by hand (exit {})",
            status.exit_code()
        ),
        Ok(r) if !r.open => eprintln!(
            "exograsp: ALARM: the glove did not report open after the release{} — check it \
             (exit {})",
            r.closure
                .map_or_else(String::new, |c| format!(" (closure {c:.2})")),
            status.exit_code()
        ),
        Ok(_) => {}
    }
    let released = if outcome.release_unconfirmed {
        "the release was NOT confirmed"
    } else {
        "the glove was released"
    };
    match &outcome.end {
        EndReason::Error(e) => eprintln!("exograsp: error: {e} ({released})"),
        EndReason::SourceFailed(e) => eprintln!("exograsp: error: source failed: {e} ({released})"),
        EndReason::Signal => eprintln!("exograsp: stopped by a signal ({released})"),
        _ => {}
    }
    if let Some(Err(e)) = &outcome.viz {
        eprintln!("exograsp: error: {e} (the run itself ended normally)");
    }
    if outcome.faulted && !outcome.release_unconfirmed {
        eprintln!("the safety supervisor faulted during the run (see the timeline / log)");
    }
    if status == exograsp_control::RunOutcome::FrameErrors {
        eprintln!(
            "{} frame{} could not be read or processed (see the timeline / log)",
            outcome.frame_errors,
            if outcome.frame_errors == 1 { "" } else { "s" }
        );
    }
    Ok(ExitCode::from(status.exit_code()))
}

/// SIGINT, SIGTERM and SIGHUP ask the loop to end; the supervisor gets the `signal` fault, the
/// loop releases the glove, writes the `shutdown`, `released` and `end` records and exits 5.
pub(crate) fn install_signal_handler(requests: &Arc<Requests>) -> anyhow::Result<()> {
    let r = Arc::clone(requests);
    ctrlc::set_handler(move || r.signal.store(true, Ordering::SeqCst))
        .map_err(|e| anyhow::anyhow!("installing the signal handler: {e}"))
}

fn spawn_stdin_reader(requests: Arc<Requests>) {
    let _ = std::thread::Builder::new()
        .name("exograsp-stdin".into())
        .spawn(move || {
            for line in std::io::stdin().lock().lines() {
                let Ok(line) = line else { return };
                let flag = match line.trim() {
                    "s" | "stats" => &requests.stats,
                    "r" | "release" => &requests.release,
                    "a" | "arm" => &requests.arm,
                    "q" | "quit" | "stop" => &requests.stop,
                    _ => continue,
                };
                flag.store(true, Ordering::SeqCst);
            }
        });
}

/// Runs `exograsp run`.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let p = prepare(&args)?;
    let requests = Arc::new(Requests::default());
    if args.stdin {
        spawn_stdin_reader(Arc::clone(&requests));
    }
    install_signal_handler(&requests)?;
    let quiet = args.quiet;
    let stdout = std::io::stdout();
    let mut timeline = |l: &str| {
        if !quiet {
            let mut o = stdout.lock();
            let _ = writeln!(o, "{l}");
            let _ = o.flush();
        }
    };
    let mut stats = |l: &str| eprintln!("{l}");
    let outcome = execute(
        &p,
        args.log.as_deref(),
        args.overwrite,
        &requests,
        &mut timeline,
        &mut stats,
    )?;
    finish(&outcome)
}
