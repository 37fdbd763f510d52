//! `exograsp`: the command-line front end. Each subcommand lives in `cmd/<name>.rs`.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod cmd;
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
    let cli = Cli::parse();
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

/// The error and its causes joined by ": ", leaving out a cause whose text ends the one before
/// it (errors that print their source, such as "FILE: cannot read: OS ERROR", would otherwise say
/// the OS error twice).
fn render_error(e: &anyhow::Error) -> String {
    let mut out = String::new();
    let mut prev = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if prev.ends_with(&text) {
            continue;
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(&text);
        prev = text;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::render_error;

    #[test]
    fn causes_already_in_the_message_are_not_repeated() {
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "No such file");
        let e = anyhow::Error::new(exograsp_io::IoError::Read {
            path: "x.png".into(),
            source: io,
        });
        assert_eq!(render_error(&e), "x.png: cannot read: No such file");
        // A context and a cause the message does not hold are kept.
        let e = anyhow::anyhow!("inner").context("reading --control c.toml");
        assert_eq!(render_error(&e), "reading --control c.toml: inner");
        // A cause that only appears somewhere inside the message is still said.
        let e = anyhow::anyhow!("timed out").context("no reply (timed out) from the board");
        assert_eq!(
            render_error(&e),
            "no reply (timed out) from the board: timed out"
        );
    }
}
