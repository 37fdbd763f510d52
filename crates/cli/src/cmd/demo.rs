//! `exograsp demo`: the README's main command — a closed-loop run of the vision mode on the
//! paper's whole protocol rendered live by the simulator (reach to contact, hold 3 s, lift while
//! pronating 180°, hold palm-down 3 s, release), with the simulated glove, in simulated time
//! (finishes in seconds; the same timeline every run). Prints a short timeline: approach, target
//! locked, delay, closing, holding, release.
//!
//! It is `exograsp run` with fixed settings (`exograsp_runtime::demo`, shared with the run
//! loop's tests): `exograsp run --source 'sim:approach:banana?protocol=grasp&seed=6&size=320x240'
//!  --set cloud.decimation=3 --hold-s 6 --arm --clock simulated` (decimation 3 at 320×240 keeps the point
//! density of the default 6 at 640×480; the target rule is the default, `intent`).

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use exograsp_runtime::Requests;

use super::run::{Clock, Prepared};

/// Arguments (all optional).
#[derive(clap::Args)]
pub struct Args {
    /// Seed of the simulated scene and approach.
    #[arg(long, default_value_t = DEMO_SEED)]
    pub seed: u64,
    /// The approached object (see `exograsp sim objects`).
    #[arg(long, default_value = "banana")]
    pub object: String,
    /// The run's clock: `simulated` (the default: finishes in seconds, the same timeline every
    /// run) or `real` (10 fps, about 15 s).
    #[arg(long, value_enum, default_value_t = Clock::Simulated, value_name = "CLOCK")]
    pub clock: Clock,
    /// Also write the JSON-lines event log here (refused if it exists, unless --overwrite).
    #[arg(long, value_name = "FILE")]
    pub log: Option<PathBuf>,
    /// Replace an existing --log or --rerun-save file.
    #[arg(long)]
    pub overwrite: bool,
    #[command(flatten)]
    pub rerun: crate::viz::RerunArgs,
}

pub use exograsp_runtime::demo::DEMO_SEED;

/// The run the demo makes: the fixed settings of `exograsp_runtime::demo`.
fn prepared(a: &Args) -> anyhow::Result<Prepared> {
    a.rerun.check_available()?;
    let options = exograsp_runtime::demo::demo_options(&a.object, a.seed, a.clock == Clock::Real)
        .map_err(|e| super::config::word(e, &|_| "--set"))?;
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
            if args.clock == Clock::Real {
                "real"
            } else {
                "simulated"
            }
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
