//! The run `exograsp demo` makes: the vision mode on the paper's whole protocol (reach to
//! contact, hold 3 s, lift while pronating 180°, hold palm-down 3 s, release) rendered live by
//! the simulator, with the simulated glove, armed from the start.
//!
//! It is `exograsp run` with fixed settings:
//! `exograsp run --source 'sim:approach:banana?protocol=grasp&seed=6&size=320x240'
//!  --set cloud.decimation=3 --hold-s 6 --arm --clock simulated` (decimation 3 at 320×240 keeps the point
//! density of the default 6 at 640×480; everything else is the product's defaults, the target
//! rule `intent` among them).

use crate::actuator::ActuatorSpec;
use crate::config::{ConfigError, ConfigSources, DetectorSources, RunConfig};
use crate::source::{SimSpec, SourceSpec};
use crate::RunOptions;

/// The demo's default seed: a scene where the approached banana becomes the eq. 14 target
/// during the approach.
pub const DEMO_SEED: u64 = 6;

/// The demo's default object.
pub const DEMO_OBJECT: &str = "banana";

/// The configuration sources of the demo: decimation 3, a 6 s hold (the wearer holds 3 s, lifts
/// and pronates, holds palm-down; the system releases), armed from the start.
pub fn demo_sources() -> ConfigSources {
    ConfigSources {
        detector: DetectorSources {
            settings: vec!["cloud.decimation=3".into()],
            ..DetectorSources::default()
        },
        hold_s: Some(6.0),
        start_armed: true,
        ..ConfigSources::default()
    }
}

/// The demo's run on `object` (a catalogue name) with `seed`, in simulated time unless
/// `real_time` (10 fps, about 15 s).
pub fn demo_options(object: &str, seed: u64, real_time: bool) -> Result<RunOptions, ConfigError> {
    let config = RunConfig::resolve(&demo_sources())?;
    let sim = SimSpec {
        object: object.to_string(),
        seed,
        fps: 10.0,
        width: 320,
        height: 240,
        min_target_px: exograsp_sim::min_target_px(&config.detect),
        protocol: exograsp_sim::Protocol::Grasp,
        ..SimSpec::default()
    };
    Ok(RunOptions {
        source: Some(SourceSpec::Sim(sim)),
        fps: Some(10.0),
        actuator: ActuatorSpec::Sim(Default::default()),
        virtual_time: !real_time,
        tail_s: 0.0,
        ..RunOptions::from_config(config)
    })
}
