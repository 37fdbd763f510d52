//! The `--source realsense[:SERIAL][?key=value&…]` syntax: which camera, which depth profile,
//! and how the stream is supervised.
//!
//! | key | default | meaning |
//! |---|---|---|
//! | `width`, `height` | 640, 480 | depth profile size, pixels |
//! | `fps` | 30 | depth profile frame rate (a D415/D435 has 6, 15, 30, 60 and 90 at 640×480) |
//! | `rate` | all frames | frames per second handed on, taken evenly from the profile's (the paper's 10 fps: `rate=10` with the 30 fps profile keeps every third frame) |
//! | `timeout_ms` | 1000 | longest wait for one frame before a (recoverable) timeout error |
//! | `reset` | 0 | `1`: hardware-reset the camera before streaming (it re-enumerates, ~3–5 s) |
//! | `reconnect` | 30 | reconnect attempts after a disconnect before giving up; `0` never reconnects, `forever` never gives up |
//!
//! Parsing is pure (no librealsense), so it is tested in every build.

use std::time::Duration;

use super::supervisor::ReconnectPolicy;

/// A live camera request, parsed from `realsense[:SERIAL][?key=value&…]`.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraSpec {
    /// Serial number to open; `None` takes the only (or first) connected camera.
    pub serial: Option<String>,
    /// Depth profile width, pixels.
    pub width: u32,
    /// Depth profile height, pixels.
    pub height: u32,
    /// Depth profile frame rate, frames per second.
    pub fps: u32,
    /// Output rate, frames per second (`None`: every frame the profile delivers).
    pub rate_hz: Option<f64>,
    /// Longest wait for one frame.
    pub timeout: Duration,
    /// Hardware-reset the camera before the first stream.
    pub hardware_reset: bool,
    /// What to do after a disconnect.
    pub reconnect: ReconnectPolicy,
}

impl Default for CameraSpec {
    /// 640×480 Z16 at 30 fps, every frame, 1 s timeout, no reset, 30 reconnect attempts.
    fn default() -> Self {
        Self {
            serial: None,
            width: 640,
            height: 480,
            fps: 30,
            rate_hz: None,
            timeout: Duration::from_millis(1000),
            hardware_reset: false,
            reconnect: ReconnectPolicy::default(),
        }
    }
}

/// A `--source realsense…` string that does not parse; the message says what was expected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct SpecError(pub String);

/// The keys accepted after `?`.
pub const KEYS: &str = "width, height, fps, rate, timeout_ms, reset, reconnect";

impl CameraSpec {
    /// Parses what follows `realsense` in a `--source`: empty, `:SERIAL`, `?key=value&…`, or
    /// `:SERIAL?key=value&…`.
    pub fn parse_suffix(suffix: &str) -> Result<Self, SpecError> {
        let (serial_part, query) = match suffix.split_once('?') {
            Some((s, q)) => (s, Some(q)),
            None => (suffix, None),
        };
        let serial = match serial_part {
            "" => None,
            s => match s.strip_prefix(':') {
                Some("") => None,
                Some(serial) if serial.chars().all(|c| c.is_ascii_alphanumeric()) => {
                    Some(serial.to_string())
                }
                Some(serial) => {
                    return Err(SpecError(format!(
                        "serial `{serial}`: expected the camera's serial number (letters and \
                         digits, e.g. `realsense:822512060411`)"
                    )))
                }
                None => {
                    return Err(SpecError(format!(
                        "`realsense{suffix}`: expected `realsense`, `realsense:SERIAL` or \
                         `realsense[:SERIAL]?key=value&…`"
                    )))
                }
            },
        };
        let mut spec = CameraSpec {
            serial,
            ..CameraSpec::default()
        };
        for pair in query.unwrap_or("").split('&').filter(|p| !p.is_empty()) {
            let (key, value) = pair
                .split_once('=')
                .ok_or_else(|| SpecError(format!("`{pair}`: expected key=value (keys: {KEYS})")))?;
            spec.set(key, value)?;
        }
        spec.validate()?;
        Ok(spec)
    }

    fn set(&mut self, key: &str, value: &str) -> Result<(), SpecError> {
        let bad =
            |expected: &str| SpecError(format!("`{key}={value}`: expected {key} to be {expected}"));
        let int = |lo: u32, hi: u32| -> Result<u32, SpecError> {
            value
                .parse::<u32>()
                .ok()
                .filter(|v| (lo..=hi).contains(v))
                .ok_or_else(|| bad(&format!("a whole number from {lo} to {hi}")))
        };
        match key {
            "width" => self.width = int(1, 8192)?,
            "height" => self.height = int(1, 8192)?,
            "fps" => self.fps = int(1, 1000)?,
            "rate" => {
                let r = value
                    .parse::<f64>()
                    .ok()
                    .filter(|r| r.is_finite() && *r > 0.0)
                    .ok_or_else(|| bad("a frame rate > 0, frames per second"))?;
                self.rate_hz = Some(r);
            }
            "timeout_ms" => self.timeout = Duration::from_millis(int(1, 600_000)?.into()),
            "reset" => {
                self.hardware_reset = match value {
                    "1" | "true" | "yes" => true,
                    "0" | "false" | "no" => false,
                    _ => return Err(bad("1 or 0")),
                }
            }
            "reconnect" => {
                self.reconnect.max_attempts = match value {
                    "forever" => None,
                    _ => Some(int(0, 1_000_000)?),
                }
            }
            _ => {
                return Err(SpecError(format!(
                    "unknown option `{key}`: expected one of {KEYS}"
                )))
            }
        }
        Ok(())
    }

    fn validate(&self) -> Result<(), SpecError> {
        if let Some(rate) = self.rate_hz {
            if rate > f64::from(self.fps) {
                return Err(SpecError(format!(
                    "rate={rate} is above the profile's fps={}: the camera cannot deliver more \
                     frames than its profile; raise fps or lower rate",
                    self.fps
                )));
            }
        }
        Ok(())
    }

    /// The profile as `640x480 Z16 @ 30 fps`, for messages.
    pub fn profile_name(&self) -> String {
        format!("{}x{} Z16 @ {} fps", self.width, self.height, self.fps)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bare_realsense_is_the_default_profile() {
        let spec = CameraSpec::parse_suffix("").unwrap();
        assert_eq!(spec, CameraSpec::default());
        assert_eq!(spec.profile_name(), "640x480 Z16 @ 30 fps");
        assert_eq!(
            CameraSpec::parse_suffix(":").unwrap(),
            CameraSpec::default()
        );
    }

    #[test]
    fn serial_and_options() {
        let spec = CameraSpec::parse_suffix(
            ":822512060411?fps=90&width=848&height=100&rate=10&timeout_ms=250&reset=1&reconnect=forever",
        )
        .unwrap();
        assert_eq!(spec.serial.as_deref(), Some("822512060411"));
        assert_eq!((spec.width, spec.height, spec.fps), (848, 100, 90));
        assert_eq!(spec.rate_hz, Some(10.0));
        assert_eq!(spec.timeout, Duration::from_millis(250));
        assert!(spec.hardware_reset);
        assert_eq!(spec.reconnect.max_attempts, None);

        let spec = CameraSpec::parse_suffix("?rate=10").unwrap();
        assert_eq!(spec.serial, None);
        assert_eq!((spec.fps, spec.rate_hz), (30, Some(10.0)));
        assert_eq!(
            CameraSpec::parse_suffix("?reconnect=0")
                .unwrap()
                .reconnect
                .max_attempts,
            Some(0)
        );
    }

    #[test]
    fn bad_specs_say_what_was_expected() {
        let err = |s: &str| CameraSpec::parse_suffix(s).unwrap_err().0;
        assert!(
            err("?fps=ten").contains("fps to be a whole number"),
            "{}",
            err("?fps=ten")
        );
        assert!(err("?fps=0").contains("from 1 to"));
        assert!(err("?exposure=3").contains("unknown option `exposure`"));
        assert!(err("?exposure=3").contains(KEYS));
        assert!(err("?fps").contains("expected key=value"));
        assert!(err("?rate=-1").contains("rate > 0"));
        assert!(err("?fps=15&rate=30").contains("above the profile's fps=15"));
        assert!(err("?reset=maybe").contains("1 or 0"));
        assert!(err(":82/25").contains("serial `82/25`"));
        assert!(err("x").contains("expected `realsense`"));
    }
}
