//! The configuration flags shared by the subcommands, mapped onto the runtime's
//! [`exograsp_runtime::config`] (which resolves them), and its errors worded for these flags.

use std::path::PathBuf;

use exograsp_control::vision::VisionTargetRule;
use exograsp_control::ModeKind;
use exograsp_runtime::config::{ConfigError, ConfigFile, ConfigNote, ConfigSources};
use exograsp_runtime::{DetectorSources, RunConfig};

/// The detector's configuration: `--preset`, `--config`, `--set`.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct DetectorArgs {
    /// Detector parameters (TOML, the sections of DetectConfig); missing keys keep their
    /// defaults.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Override one detector parameter, e.g. `--set prosac.tau_mm=8` (repeatable; applied after
    /// --config).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Start from a named detector configuration: `default`, `paper` (Algorithm 1 as written)
    /// or `exact` (every valid pixel a point); --config and --set apply on top of it.
    #[arg(long, value_name = "NAME")]
    pub preset: Option<String>,
}

impl DetectorArgs {
    /// The sources with `settings` in place of `--set` (e.g. `--set` followed by `--sweep`).
    pub fn sources_with(&self, settings: &[String]) -> DetectorSources {
        DetectorSources {
            preset: self.preset.clone(),
            file: self.config.clone(),
            settings: settings.to_vec(),
        }
    }

    /// The detector configuration of these flags.
    pub fn resolve(&self) -> anyhow::Result<exograsp_core::DetectConfig> {
        self.sources_with(&self.set)
            .resolve()
            .map(|r| r.config)
            .map_err(|e| word(e, &|_| "--set"))
    }
}

/// The vision mode's target rule on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum TargetRule {
    /// The paper's eq. 14: each frame's target nearest the camera / optical axis.
    Eq14,
    /// The object the hand is closing on over time (tracked clusters; departs from the paper).
    Intent,
}

impl From<TargetRule> for VisionTargetRule {
    fn from(r: TargetRule) -> Self {
        match r {
            TargetRule::Eq14 => VisionTargetRule::Eq14,
            TargetRule::Intent => VisionTargetRule::Intent,
        }
    }
}

/// The controller's configuration: `--control`, `--target-rule`, `--hold-s`.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct ControllerArgs {
    /// Controller parameters (TOML, the sections of ControllerConfig: vision, cycle, servo,
    /// supervisor, …).
    #[arg(long, value_name = "FILE")]
    pub control: Option<PathBuf>,
    /// The vision mode's target rule: `intent` (default: the object the hand is closing on,
    /// tracked over time) or `eq14` (the paper's per-frame rule); `vision.target_rule` in
    /// --control sets it too.
    #[arg(long, value_enum, value_name = "RULE")]
    pub target_rule: Option<TargetRule>,
    /// Release automatically after holding this long, s (default: hold until a release button,
    /// a release command or the end of the run; in `eval grasp`, the end of each sequence,
    /// whose last phase is the protocol's release).
    #[arg(long, value_name = "S")]
    pub hold_s: Option<f64>,
}

/// The detector and controller flags together, resolved once.
pub fn resolve_run(
    detector: &DetectorArgs,
    controller: &ControllerArgs,
    mode: ModeKind,
    start_armed: bool,
    command: &str,
) -> anyhow::Result<RunConfig> {
    let sources = ConfigSources {
        detector: detector.sources_with(&detector.set),
        controller_file: controller.control.clone(),
        target_rule: controller.target_rule.map(Into::into),
        mode,
        hold_s: controller.hold_s,
        start_armed,
    };
    let config = RunConfig::resolve(&sources).map_err(|e| word(e, &|_| "--set"))?;
    for n in &config.notes {
        eprintln!("exograsp {command}: note: {}", word_note(*n));
    }
    Ok(config)
}

fn word_note(n: ConfigNote) -> &'static str {
    match n {
        ConfigNote::ServoVelocityNotUsed => {
            "control.v is the servo command `exograsp detect` reports for eq. 15; the run loop \
             closes the glove at cycle.close_velocity_per_s (a --control setting)"
        }
    }
}

/// A configuration error worded for the flags; `flag_of(i)` names the flag detector setting
/// `i` came from (`--set`, `--sweep`).
pub fn word(e: ConfigError, flag_of: &dyn Fn(usize) -> &'static str) -> anyhow::Error {
    let file_flag = |f: ConfigFile| match f {
        ConfigFile::Detector => "--config",
        ConfigFile::Controller => "--control",
    };
    match e {
        ConfigError::Read { file, path, source } => anyhow::anyhow!(
            "{} {}: cannot read: {source}",
            file_flag(file),
            path.display()
        ),
        ConfigError::UnknownPreset { name, expected } => {
            anyhow::anyhow!("--preset: unknown preset `{name}`; expected one of: {expected}")
        }
        ConfigError::DetectorFile { path, message } => {
            anyhow::anyhow!("--config {}: {message}", path.display())
        }
        ConfigError::PresetSetting {
            preset,
            setting,
            message,
        } => anyhow::anyhow!("--preset {preset} ({setting}): {message}"),
        ConfigError::Setting {
            index,
            setting,
            message,
            ..
        } => anyhow::anyhow!("{} {setting}: {message}", flag_of(index)),
        ConfigError::Detector { message } => anyhow::anyhow!("{message}"),
        ConfigError::ControllerFile { path, source } => {
            anyhow::anyhow!("--control {}: {source}", path.display())
        }
        ConfigError::TargetRuleTwice { controller_file } => anyhow::anyhow!(
            "--target-rule and vision.target_rule (--control {}) both choose the target rule; \
             give it in one place",
            controller_file.display()
        ),
        ConfigError::LawTwice {
            detector_field,
            controller_field,
            what,
            controller_file,
        } => anyhow::anyhow!(
            "{detector_field} (detector configuration) and {controller_field} (--control {}) \
             both set the vision mode's {what}; give it in one place",
            controller_file.display()
        ),
        ConfigError::Invalid {
            field,
            expected,
            value,
        } => anyhow::anyhow!(
            "--{}: expected {expected}, got {value}",
            field.replace('_', "-")
        ),
        ConfigError::Controller(e) => anyhow::anyhow!("controller configuration: {e}"),
    }
}
