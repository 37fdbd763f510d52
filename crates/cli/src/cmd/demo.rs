//! `exograsp demo`: the README's main command — a closed-loop run of the vision mode on the
//! paper's whole protocol rendered live by the simulator (reach to contact, hold 3 s, lift while
//! pronating 180°, hold palm-down 3 s, release), with the simulated glove, in simulated time
//! (finishes in seconds; the same timeline every run). Prints a short timeline: approach, target
//! locked, delay, closing, holding, release.
//!
//! It is `exograsp run` with fixed settings:
//! `exograsp run --source 'sim:approach:banana?protocol=grasp&seed=6&size=320x240'
//!  --set cloud.decimation=3 --hold-s 6 --fast` (decimation 3 at 320×240 keeps the point density
//! of the default 6 at 640×480; the target rule is the default, `intent`).

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use exograsp_control::ControllerConfig;
use exograsp_runtime::actuator::ActuatorSpec;
use exograsp_runtime::source::{SimSpec, SourceSpec};
use exograsp_runtime::{Requests, RunOptions};

use super::run::Prepared;

/// Arguments (all optional).
#[derive(clap::Args)]
pub struct Args {
    /// Seed of the simulated scene and approach.
    #[arg(long, default_value_t = DEMO_SEED)]
    pub seed: u64,
    /// The approached object (see `exograsp sim objects`).
    #[arg(long, default_value = "banana")]
    pub object: String,
    /// Run in real time (10 fps, about 14 s) instead of simulated time.
    #[arg(long)]
    pub real_time: bool,
    /// Also write the JSON-lines event log here (refused if it exists, unless --overwrite).
    #[arg(long, value_name = "FILE")]
    pub log: Option<PathBuf>,
    /// Replace an existing --log or --rerun-save file.
    #[arg(long)]
    pub overwrite: bool,
    #[command(flatten)]
    pub rerun: crate::viz::RerunArgs,
}

/// The demo's default seed: a scene where the approached banana becomes the eq. 14 target
/// during the approach.
pub const DEMO_SEED: u64 = 6;

/// The run the demo makes: the README's fixed settings, typed.
fn prepared(a: &Args) -> anyhow::Result<Prepared> {
    a.rerun.check_available()?;
    let mut detect = exograsp_core::DetectConfig::default();
    detect.cloud.decimation = 3;
    let sim = SimSpec {
        object: a.object.clone(),
        seed: a.seed,
        fps: 10.0,
        width: 320,
        height: 240,
        min_target_px: exograsp_sim::min_target_px(&detect),
        protocol: exograsp_sim::Protocol::Grasp,
        ..SimSpec::default()
    };
    let mut controller = ControllerConfig {
        start_armed: true,
        ..super::run::controller_config(None, None)?
    };
    // The wearer holds 3 s, lifts and pronates (~1 s), holds palm-down; the system releases.
    controller.cycle.hold_time_s = Some(6.0);
    let options = RunOptions {
        controller,
        detect,
        source: Some(SourceSpec::Sim(sim)),
        fps: Some(10.0),
        actuator: ActuatorSpec::Sim(Default::default()),
        virtual_time: !a.real_time,
        tail_s: 0.0,
        ..RunOptions::default()
    };
    options.validate()?;
    Ok(Prepared {
        options,
        rerun: a.rerun.clone(),
    })
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    exograsp_sim::catalogue::object_by_name(&args.object)
        .map_err(|e| anyhow::anyhow!("--object {}: {e}", args.object))?;
    let p = prepared(&args)?;
    let stdout = std::io::stdout();
    {
        let mut o = stdout.lock();
        writeln!(
            o,
            "exograsp demo: vision mode, {} grasp, the paper's whole protocol (simulated D415 at 10 fps, seed {}), \
             simulated glove, {} time",
            args.object,
            args.seed,
            if args.real_time { "real" } else { "simulated" }
        )?;
        o.flush()?;
    }
    let mut timeline = |l: &str| {
        let mut o = stdout.lock();
        let _ = writeln!(o, "{l}");
        let _ = o.flush();
    };
    let mut stats = |l: &str| eprintln!("{l}");
    let requests = std::sync::Arc::new(Requests::default());
    super::run::install_signal_handler(&requests)?;
    let outcome = super::run::execute(
        &p,
        args.log.as_deref(),
        args.overwrite,
        &requests,
        &mut timeline,
        &mut stats,
    )?;
    let open = outcome.released.as_ref().is_ok_and(|r| r.open);
    writeln!(
        stdout.lock(),
        "summary: {} grasp{} started, glove {} at the end, {} frames processed{}",
        outcome.closes,
        if outcome.closes == 1 { "" } else { "s" },
        if open { "open" } else { "NOT open" },
        outcome.summary.frames_processed,
        if outcome.faulted {
            ", the safety supervisor faulted"
        } else {
            ""
        }
    )?;
    super::run::finish(&outcome)
}
