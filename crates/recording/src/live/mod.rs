//! Live RealSense cameras and librealsense's own playback of recordings.
//!
//! - [`spec`]: the `--source realsense[:SERIAL][?key=value&…]` syntax (profile, rate, timeout,
//!   reset, reconnect);
//! - [`supervisor`]: [`supervisor::LiveSource`], the state machine that turns any
//!   [`supervisor::CameraBackend`] into a [`exograsp_io::source::DepthSource`] with timeouts,
//!   reconnection with backoff, hardware reset, duplicate dropping and rate reduction;
//! - `librealsense` (feature `realsense`): the backend over librealsense (`realsense-rust`) and
//!   the `realsense-bag:FILE` playback source.
//!
//! The first two are pure and tested in every build; only the third needs librealsense.

#[cfg(feature = "realsense")]
pub mod librealsense;
pub mod spec;
pub mod supervisor;
