//! `exograsp`: the command-line front end. Each subcommand lives in `cmd/<name>.rs`.

use std::process::ExitCode;

use clap::{Parser, Subcommand};
// The error and its causes on one line (the runtime library's, shared with the Python bindings).
use exograsp_runtime::detect::render_error;

mod cmd;
mod deprecated;
mod viz;

/// Point-cloud grasping for a soft hand exoskeleton.
#[derive(Parser)]
#[command(name = "exograsp", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run Algorithm 1 on depth frames; one JSON line per frame on stdout.
    Detect(cmd::detect::Args),
    /// Closed-loop run on bundled data with the simulated glove (no camera, no glove needed).
    Demo(cmd::demo::Args),
    /// The real-time control loop: a depth source, a control mode, an actuator.
    Run(cmd::run::Args),
    /// Synthetic tabletop scenes and approach sequences with ground truth.
    #[command(subcommand)]
    Sim(cmd::sim::Command),
    /// Score the detector on labelled frames.
    #[command(subcommand)]
    Eval(cmd::eval::Command),
    /// Talk to the glove's microcontroller.
    #[command(subcommand)]
    Link(cmd::link::Command),
    /// Run the firmware core on a pseudo-terminal, as a stand-in board.
    VirtualMcu(cmd::virtual_mcu::Args),
    /// Save a depth stream (a camera, a recording, a frame folder) as a frame folder.
    Record(cmd::record::Args),
    /// User-study toolkit: plans, trial recorder, GAS report.
    #[command(subcommand)]
    Study(cmd::study::Command),
    /// PNG overlays and PLY point clouds of each pipeline stage.
    Render(cmd::render::Args),
    /// The distributed system's nodes over Zenoh (feature `zenoh`).
    #[cfg(feature = "zenoh")]
    #[command(subcommand)]
    Node(cmd::node::Command),
}

fn main() -> ExitCode {
    // Old spellings of flags become the new ones, with a note (`deprecated`).
    let mut argv = std::env::args_os();
    let program = argv.next().unwrap_or_else(|| "exograsp".into());
    let (args, notes) = deprecated::rewrite(argv.collect());
    for n in &notes {
        eprintln!("{n}");
    }
    let cli = Cli::parse_from(std::iter::once(program).chain(args));
    let result = match cli.command {
        Command::Detect(a) => cmd::detect::run(a),
        Command::Demo(a) => cmd::demo::run(a),
        Command::Run(a) => cmd::run::run(a),
        Command::Sim(c) => cmd::sim::run(c),
        Command::Eval(c) => cmd::eval::run(c),
        Command::Link(c) => cmd::link::run(c),
        Command::VirtualMcu(a) => cmd::virtual_mcu::run(a),
        Command::Record(a) => cmd::record::run(a),
        Command::Study(c) => cmd::study::run(c),
        Command::Render(a) => cmd::render::run(a),
        #[cfg(feature = "zenoh")]
        Command::Node(c) => cmd::node::run(c),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            // A closed stdout (`exograsp detect … | head`) is not an error of ours.
            let broken_pipe = e.chain().any(|c| {
                c.downcast_ref::<std::io::Error>()
                    .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
            });
            if broken_pipe {
                return ExitCode::SUCCESS;
            }
            eprintln!("exograsp: error: {}", render_error(&e));
            ExitCode::from(2)
        }
    }
}
