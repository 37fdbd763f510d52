//! Argument groups shared by the subcommands, so that a flag means one thing everywhere:
//! `--format` what goes to stdout, `--out` the file written, `--overwrite` whether it may
//! replace one, `--source` a depth source in the one grammar of `exograsp_runtime::source`.
//! (The detector's and the controller's groups, `--preset` / `--config` / `--set` and
//! `--control` / `--target-rule` / `--hold-s`, are in `cmd::config`.)

use std::path::{Path, PathBuf};

/// What a command prints on stdout.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum Format {
    /// The readable form (a table, a readout).
    #[default]
    #[value(alias = "table")]
    Text,
    /// One JSON document.
    Json,
}

/// A report: printed on stdout in `--format`, and written as JSON to `--out`.
#[derive(clap::Args, Debug, Clone)]
pub struct OutputArgs {
    /// What to print on stdout: the readable table (`text`), or the JSON report.
    #[arg(long, value_enum, default_value_t = Format::Text, value_name = "FORMAT")]
    pub format: Format,
    /// Also write the JSON report to this file (refused if it exists, unless --overwrite).
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Replace the --out file if it exists.
    #[arg(long)]
    pub overwrite: bool,
}

impl OutputArgs {
    /// The `--out` file, if one was given.
    pub fn out(&self) -> Option<&Path> {
        self.out.as_deref()
    }
}

/// The help of `--source`: the one grammar of every command (`exograsp_runtime::source`).
pub const SOURCE_HELP: &str = "Depth source: `dir:PATH` or a plain PATH (a frame folder), \
`bag:FILE` (a RealSense .bag or .db3), \
`sim:approach[:OBJECT][?seed=N&frames=N&fps=F&size=WxH&dwell_s=S&protocol=P]` (the simulator), \
`realsense[:SERIAL][?OPTIONS]` or `realsense-bag:FILE` (librealsense, feature `realsense`; \
docs/realsense.md), or `zenoh[:KEYEXPR][?OPTIONS]` (the frames of `exograsp node camera`, \
feature `zenoh`); `?color=auto|off|require` on any of them";

/// The depth source a command needs: `--source`.
#[derive(clap::Args, Debug, Clone)]
pub struct SourceArgs {
    #[arg(long, value_name = "SRC", help = SOURCE_HELP)]
    pub source: String,
}

/// A depth source a command can do without: `--source`.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct OptionalSourceArgs {
    #[arg(long, value_name = "SRC", help = SOURCE_HELP)]
    pub source: Option<String>,
}
