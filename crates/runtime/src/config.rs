//! The configuration of a run, resolved once from what the user gave.
//!
//! Every entry point — `exograsp run`, `demo`, `eval grasp`, the host of the Zenoh nodes (a
//! `run` with a `zenoh…` source) and the Python package — maps its flags or keywords onto
//! [`ConfigSources`] and calls [`RunConfig::resolve`]; the detector alone (`detect`, `eval
//! accuracy`, `eval rsr`, `exograsp.Detector`) is [`DetectorSources::resolve`]. The order, for
//! the detector ([`exograsp_core::DetectConfig`]):
//!
//! 1. the defaults;
//! 2. a named preset ([`exograsp_core::DetectConfig::PRESETS`]), applied as overrides of the
//!    keys the file does not give;
//! 3. the TOML file's keys;
//! 4. the `section.key=value` settings, in order.
//!
//! and for the controller ([`exograsp_control::ControllerConfig`]):
//!
//! 1. the defaults (the product's: target rule `intent`, adaptive τ);
//! 2. the TOML file's keys;
//! 3. the target rule given apart from the file ([`ConfigSources::target_rule`]; the file's
//!    `vision.target_rule` too is an error: [`ConfigError::TargetRuleTwice`]);
//! 4. eq. 15's law given to the detector, in the vision mode: `control.tau_mm` (a fixed τ) and
//!    `control.gate`, when the detector file or settings give them (the controller file's
//!    `vision.tau` / `vision.gate` too is an error: [`ConfigError::LawTwice`]); `control.v` has
//!    no counterpart in the loop ([`ConfigNote::ServoVelocityNotUsed`]);
//! 5. the mode, the hold time and whether to start armed.
//!
//! Each file is read once. Errors name the file or the setting and what was expected, never a
//! command-line flag: the caller words them for its own flags.

use std::path::{Path, PathBuf};

use exograsp_control::tau::TauModel;
use exograsp_control::vision::VisionTargetRule;
use exograsp_control::{ControlError, ControllerConfig, ModeKind};
use exograsp_core::DetectConfig;

/// Which configuration a file holds (for errors).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ConfigFile {
    /// The detector's ([`DetectConfig`] sections).
    Detector,
    /// The controller's ([`ControllerConfig`] sections).
    Controller,
}

impl std::fmt::Display for ConfigFile {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            ConfigFile::Detector => "detector configuration",
            ConfigFile::Controller => "controller configuration",
        })
    }
}

/// Why a configuration could not be resolved. Each names the file or the setting at fault and
/// what was expected.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// A configuration file could not be read.
    #[error("{}: cannot read the {file}: {source}", path.display())]
    Read {
        /// Which configuration.
        file: ConfigFile,
        /// The file.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// No preset of that name.
    #[error("unknown detector preset `{name}`; expected one of: {expected}")]
    UnknownPreset {
        /// The name given.
        name: String,
        /// The preset names, comma-separated.
        expected: String,
    },
    /// The detector file is not valid TOML of [`DetectConfig`], or a value in it is out of
    /// range (the message names the field).
    #[error("{} (detector configuration): {message}", path.display())]
    DetectorFile {
        /// The file.
        path: PathBuf,
        /// What is wrong, with the field.
        message: String,
    },
    /// A setting of the preset does not fit with the file (the message names the field).
    #[error("detector preset `{preset}`, setting `{setting}`: {message}")]
    PresetSetting {
        /// The preset.
        preset: String,
        /// Its `section.key=value` at fault.
        setting: String,
        /// What is wrong.
        message: String,
    },
    /// A `section.key=value` detector setting is malformed, unknown or out of range.
    #[error("detector setting `{setting}`: {message}")]
    Setting {
        /// Its position in [`DetectorSources::settings`].
        index: usize,
        /// The setting as given.
        setting: String,
        /// The dotted field path it sets (`prosac.tau_mm`), if it has one.
        field: Option<String>,
        /// What is wrong.
        message: String,
    },
    /// The merged detector configuration is invalid (the message names the field).
    #[error("detector configuration: {message}")]
    Detector {
        /// What is wrong.
        message: String,
    },
    /// The controller file is not valid TOML of [`ControllerConfig`], or a value in it is out
    /// of range.
    #[error("{} (controller configuration): {source}", path.display())]
    ControllerFile {
        /// The file.
        path: PathBuf,
        /// What is wrong, with the field.
        #[source]
        source: ControlError,
    },
    /// The target rule is given apart from the controller file and as its
    /// `vision.target_rule`.
    #[error(
        "the target rule is given twice: as an option and as vision.target_rule in {}; give it \
         in one place",
        controller_file.display()
    )]
    TargetRuleTwice {
        /// The controller file.
        controller_file: PathBuf,
    },
    /// Eq. 15's τ or gate is given to the detector (`control.*`) and in the controller file
    /// (`vision.*`).
    #[error(
        "{detector_field} (detector configuration) and {controller_field} (controller \
         configuration {}) both set the vision mode's {what}; give it in one place",
        controller_file.display()
    )]
    LawTwice {
        /// The detector's field, `control.tau_mm` or `control.gate`.
        detector_field: &'static str,
        /// The controller's field, `vision.tau` or `vision.gate`.
        controller_field: &'static str,
        /// What both set, in words.
        what: &'static str,
        /// The controller file.
        controller_file: PathBuf,
    },
    /// A value given apart from the files is out of range.
    #[error("{field}: expected {expected}, got {value}")]
    Invalid {
        /// The setting (`hold_s`).
        field: &'static str,
        /// What is accepted.
        expected: &'static str,
        /// The value given.
        value: String,
    },
    /// The resolved controller configuration is invalid (the error names the field).
    #[error("controller configuration: {0}")]
    Controller(#[source] ControlError),
}

/// Where the detector configuration comes from (all optional: nothing given is the defaults).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct DetectorSources {
    /// A named starting point ([`DetectConfig::PRESETS`]).
    pub preset: Option<String>,
    /// A TOML file of [`DetectConfig`] sections; its keys win over the preset's.
    pub file: Option<PathBuf>,
    /// `section.key=value` settings with TOML values (`prosac.m0=500`,
    /// `target.rule="optical_axis"`; a bare word is a string), applied last, in order.
    pub settings: Vec<String>,
}

/// The detector configuration and what the user gave of it.
#[derive(Debug, Clone, PartialEq)]
pub struct ResolvedDetector {
    /// The configuration.
    pub config: DetectConfig,
    /// The dotted keys the file and the settings give (not the preset's): what the user set,
    /// as opposed to the defaults.
    pub given_keys: Vec<String>,
}

fn read_file(file: ConfigFile, path: &Path) -> Result<String, ConfigError> {
    std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
        file,
        path: path.to_path_buf(),
        source,
    })
}

impl DetectorSources {
    /// The detector configuration (see the module documentation for the order).
    pub fn resolve(&self) -> Result<ResolvedDetector, ConfigError> {
        let text = match &self.file {
            Some(p) => read_file(ConfigFile::Detector, p)?,
            None => String::new(),
        };
        let preset: &[&str] = match &self.preset {
            Some(name) => {
                DetectConfig::preset_overrides(name).map_err(|_| ConfigError::UnknownPreset {
                    name: name.clone(),
                    expected: DetectConfig::PRESETS
                        .iter()
                        .map(|(n, _)| *n)
                        .collect::<Vec<_>>()
                        .join(", "),
                })?
            }
            None => &[],
        };
        let file_error = |message: String| match &self.file {
            Some(p) => ConfigError::DetectorFile {
                path: p.clone(),
                message,
            },
            None => ConfigError::Detector { message },
        };
        // The file's own keys win over the preset's.
        let file_keys = DetectConfig::given_keys(&text, &[]).map_err(|e| file_error(e.message))?;
        let mut all: Vec<String> = preset
            .iter()
            .filter(|o| {
                !file_keys
                    .iter()
                    .any(|k| o.split_once('=').is_some_and(|(key, _)| key.trim() == k))
            })
            .map(|o| (*o).to_string())
            .collect();
        let n_preset = all.len();
        all.extend(self.settings.iter().cloned());
        let config =
            DetectConfig::from_toml_with_overrides_at(&text, &all).map_err(|e| match e.index {
                Some(i) if i < n_preset => ConfigError::PresetSetting {
                    preset: self.preset.clone().unwrap_or_default(),
                    setting: all[i].clone(),
                    message: e.message,
                },
                Some(i) => {
                    let setting = all[i].clone();
                    ConfigError::Setting {
                        index: i - n_preset,
                        field: setting.split_once('=').map(|(k, _)| k.trim().to_string()),
                        setting,
                        message: e.message,
                    }
                }
                None => file_error(e.message),
            })?;
        // Both parsed above: this cannot fail.
        let given_keys = DetectConfig::given_keys(&text, &self.settings).unwrap_or_default();
        Ok(ResolvedDetector { config, given_keys })
    }
}

/// Everything that decides a run's configuration, as the user gave it. The default is the
/// product's defaults: what `exograsp run --source …` runs.
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigSources {
    /// The detector's preset, file and settings.
    pub detector: DetectorSources,
    /// A TOML file of [`ControllerConfig`] sections (`vision`, `cycle`, `servo`, `supervisor`,
    /// …).
    pub controller_file: Option<PathBuf>,
    /// The vision mode's target rule, given apart from the controller file (default: the
    /// file's `vision.target_rule`, else [`VisionTargetRule::default`], `intent`).
    pub target_rule: Option<VisionTargetRule>,
    /// The control mode.
    pub mode: ModeKind,
    /// Release automatically after holding this long, s (`None`: the controller file's
    /// `cycle.hold_time_s`, by default hold until released).
    pub hold_s: Option<f64>,
    /// Arm as soon as the system is healthy (unattended runs) instead of waiting for an arm
    /// command.
    pub start_armed: bool,
}

impl Default for ConfigSources {
    fn default() -> Self {
        Self {
            detector: DetectorSources::default(),
            controller_file: None,
            target_rule: None,
            mode: ModeKind::Vision,
            hold_s: None,
            start_armed: false,
        }
    }
}

/// Something the resolution noticed that changes nothing but that the user should know.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ConfigNote {
    /// `control.v` (the servo command the detector reports for eq. 15) was given: the run loop
    /// closes the glove at `cycle.close_velocity_per_s` instead.
    ServoVelocityNotUsed,
}

impl std::fmt::Display for ConfigNote {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ConfigNote::ServoVelocityNotUsed => f.write_str(
                "control.v is the servo command the detector reports for eq. 15; the run loop \
                 closes the glove at cycle.close_velocity_per_s (a controller setting)",
            ),
        }
    }
}

/// A run's detector and controller configuration, resolved (see the module documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct RunConfig {
    /// Algorithm 1.
    pub detect: DetectConfig,
    /// The controller (mode, vision mode, cycle, supervisor, …).
    pub controller: ControllerConfig,
    /// What the user should be told (printed by the CLI as notes).
    pub notes: Vec<ConfigNote>,
}

impl Default for RunConfig {
    /// The product's defaults (the same as resolving [`ConfigSources::default`]).
    fn default() -> Self {
        Self {
            detect: DetectConfig::default(),
            controller: ControllerConfig::default(),
            notes: Vec::new(),
        }
    }
}

/// Eq. 15's settings the detector configuration carries that the vision mode takes over:
/// (detector field, controller field, in words).
const LAW_FIELDS: [(&str, &str, &str); 2] = [
    ("control.tau_mm", "vision.tau", "trigger distance τ"),
    ("control.gate", "vision.gate", "distance gate"),
];

impl RunConfig {
    /// Resolves `sources` once: each file read once, the order of the module documentation.
    pub fn resolve(sources: &ConfigSources) -> Result<Self, ConfigError> {
        let detector = sources.detector.resolve()?;
        let (mut controller, vision_keys) = match &sources.controller_file {
            Some(p) => {
                let text = read_file(ConfigFile::Controller, p)?;
                let file_error = |source| ConfigError::ControllerFile {
                    path: p.clone(),
                    source,
                };
                let cfg = ControllerConfig::from_toml_str(&text).map_err(file_error)?;
                let doc: toml::Table = toml::from_str(&text)
                    .map_err(|e| file_error(ControlError::Toml(e.to_string())))?;
                let keys: Vec<String> = doc
                    .get("vision")
                    .and_then(toml::Value::as_table)
                    .map(|t| t.keys().cloned().collect())
                    .unwrap_or_default();
                (cfg, keys)
            }
            None => (ControllerConfig::default(), Vec::new()),
        };
        let in_file = |key: &str| vision_keys.iter().any(|k| k == key);
        if let Some(rule) = sources.target_rule {
            if let (true, Some(p)) = (in_file("target_rule"), &sources.controller_file) {
                return Err(ConfigError::TargetRuleTwice {
                    controller_file: p.clone(),
                });
            }
            controller.vision.target_rule = rule;
        }
        let mut notes = Vec::new();
        if sources.mode == ModeKind::Vision {
            let given = |field: &str| detector.given_keys.iter().any(|k| k == field);
            for (detector_field, controller_field, what) in LAW_FIELDS {
                let vision_key = controller_field.trim_start_matches("vision.");
                if let (true, true, Some(p)) = (
                    given(detector_field),
                    in_file(vision_key),
                    &sources.controller_file,
                ) {
                    return Err(ConfigError::LawTwice {
                        detector_field,
                        controller_field,
                        what,
                        controller_file: p.clone(),
                    });
                }
            }
            if given("control.tau_mm") {
                controller.vision.tau = TauModel::Fixed {
                    tau_mm: detector.config.control.tau_mm,
                };
            }
            if given("control.gate") {
                controller.vision.gate = detector.config.control.gate;
            }
            if given("control.v") {
                notes.push(ConfigNote::ServoVelocityNotUsed);
            }
        }
        controller.mode = sources.mode;
        controller.start_armed = sources.start_armed;
        if let Some(h) = sources.hold_s {
            if !(h.is_finite() && h > 0.0) {
                return Err(ConfigError::Invalid {
                    field: "hold_s",
                    expected: "a finite time > 0 s",
                    value: h.to_string(),
                });
            }
            controller.cycle.hold_time_s = Some(h);
        }
        controller.validate().map_err(ConfigError::Controller)?;
        Ok(Self {
            detect: detector.config,
            controller,
            notes,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn the_defaults_are_the_products() {
        let r = RunConfig::resolve(&ConfigSources::default()).unwrap();
        assert_eq!(r, RunConfig::default());
        assert_eq!(r.controller.vision.target_rule, VisionTargetRule::Intent);
        assert!(matches!(
            r.controller.vision.tau,
            TauModel::HandReach { .. }
        ));
        assert!(!r.controller.start_armed);
        assert!(r.notes.is_empty());
    }

    #[test]
    fn the_detectors_law_sets_the_vision_modes_tau_and_gate() {
        let sources = ConfigSources {
            detector: DetectorSources {
                settings: vec!["control.tau_mm=200".into(), "control.gate=\"norm\"".into()],
                ..Default::default()
            },
            ..Default::default()
        };
        let r = RunConfig::resolve(&sources).unwrap();
        assert_eq!(r.controller.vision.tau, TauModel::Fixed { tau_mm: 200.0 });
        assert_eq!(r.controller.vision.gate, r.detect.control.gate);
        assert_ne!(
            r.controller.vision.gate,
            ControllerConfig::default().vision.gate
        );
        // Other modes have no τ.
        let force = RunConfig::resolve(&ConfigSources {
            mode: ModeKind::Force,
            ..sources
        })
        .unwrap();
        assert_eq!(force.controller.vision.tau, TauModel::default());
        assert_eq!(force.controller.mode, ModeKind::Force);
    }

    #[test]
    fn files_are_merged_in_order_and_conflicts_named() {
        let dir = tempfile::tempdir().unwrap();
        let det = write(
            dir.path(),
            "d.toml",
            "[control]\ntau_mm = 300.0\n[cloud]\ndecimation = 4\n",
        );
        let ctl = write(
            dir.path(),
            "c.toml",
            "[vision]\ntarget_rule = \"eq14\"\ndelay_s = 2.0\n",
        );
        let mut s = ConfigSources {
            detector: DetectorSources {
                preset: Some("exact".into()),
                file: Some(det.clone()),
                settings: vec!["cloud.decimation=5".into()],
            },
            controller_file: Some(ctl.clone()),
            hold_s: Some(2.5),
            start_armed: true,
            ..Default::default()
        };
        let r = RunConfig::resolve(&s).unwrap();
        // The setting wins over the file, the file over the preset.
        assert_eq!(r.detect.cloud.decimation, 5);
        assert_eq!(r.controller.vision.target_rule, VisionTargetRule::Eq14);
        assert_eq!(r.controller.vision.delay_s, 2.0);
        assert_eq!(r.controller.vision.tau, TauModel::Fixed { tau_mm: 300.0 });
        assert_eq!(r.controller.cycle.hold_time_s, Some(2.5));
        assert!(r.controller.start_armed);
        s.target_rule = Some(VisionTargetRule::Intent);
        let e = RunConfig::resolve(&s).unwrap_err();
        assert!(matches!(e, ConfigError::TargetRuleTwice { .. }), "{e}");
        s.target_rule = None;
        std::fs::write(
            &ctl,
            "[vision]\ntau = { model = \"fixed\", tau_mm = 250.0 }\n",
        )
        .unwrap();
        let e = RunConfig::resolve(&s).unwrap_err();
        assert!(
            matches!(
                e,
                ConfigError::LawTwice {
                    detector_field: "control.tau_mm",
                    ..
                }
            ),
            "{e}"
        );
        assert!(e.to_string().contains("c.toml"), "{e}");
    }

    #[test]
    fn errors_name_the_file_or_the_setting() {
        let dir = tempfile::tempdir().unwrap();
        let bad = |s: ConfigSources| RunConfig::resolve(&s).unwrap_err();
        let e = bad(ConfigSources {
            detector: DetectorSources {
                settings: vec!["cloud.decimation=3".into(), "prosac.tau_mm=-1".into()],
                ..Default::default()
            },
            ..Default::default()
        });
        match &e {
            ConfigError::Setting { index, field, .. } => {
                assert_eq!(*index, 1);
                assert_eq!(field.as_deref(), Some("prosac.tau_mm"));
            }
            other => panic!("{other}"),
        }
        assert!(
            e.to_string()
                .starts_with("detector setting `prosac.tau_mm=-1`: "),
            "{e}"
        );
        let missing = dir.path().join("missing.toml");
        let e = bad(ConfigSources {
            controller_file: Some(missing.clone()),
            ..Default::default()
        });
        assert!(
            matches!(&e, ConfigError::Read { file: ConfigFile::Controller, path, .. } if *path == missing),
            "{e}"
        );
        let e = bad(ConfigSources {
            detector: DetectorSources {
                preset: Some("fast".into()),
                ..Default::default()
            },
            ..Default::default()
        });
        assert!(
            e.to_string()
                .contains("expected one of: default, paper, exact"),
            "{e}"
        );
        let broken = write(dir.path(), "b.toml", "[prosac\n");
        let e = bad(ConfigSources {
            detector: DetectorSources {
                file: Some(broken),
                ..Default::default()
            },
            ..Default::default()
        });
        assert!(matches!(e, ConfigError::DetectorFile { .. }), "{e}");
        let ctl = write(dir.path(), "c.toml", "[servo]\nclosure_max = 1.5\n");
        let e = bad(ConfigSources {
            controller_file: Some(ctl),
            ..Default::default()
        });
        assert!(e.to_string().contains("closure_max"), "{e}");
        let e = bad(ConfigSources {
            hold_s: Some(-1.0),
            ..Default::default()
        });
        assert!(
            matches!(
                e,
                ConfigError::Invalid {
                    field: "hold_s",
                    ..
                }
            ),
            "{e}"
        );
    }

    #[test]
    fn control_v_is_a_note() {
        let r = RunConfig::resolve(&ConfigSources {
            detector: DetectorSources {
                settings: vec!["control.v=120".into()],
                ..Default::default()
            },
            ..Default::default()
        })
        .unwrap();
        assert_eq!(r.notes, vec![ConfigNote::ServoVelocityNotUsed]);
    }
}
