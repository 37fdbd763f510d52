//! # exograsp-net
//!
//! exograsp across machines over Zenoh: a camera node publishes depth frames, the host runs
//! Algorithm 1 and the controller on them (`--source zenoh[:KEYEXPR]`), a glove node owns the
//! board's serial port and takes the host's servo commands (`--actuator zenoh[:KEYEXPR]`).
//!
//! | key | from → to | payload |
//! |---|---|---|
//! | `exograsp/camera/depth` | camera → host | [`codec`] frame message (frame number, timestamp, Φ, depth unit, compressed depth) |
//! | `exograsp/camera/depth/alive/<zid>` | camera (liveliness) | — |
//! | `exograsp/glove/command` | host → glove | [`glove::Command`] (servo command, sequence, heartbeat) |
//! | `exograsp/glove/status` | glove → host | [`glove::GloveStatus`] (the board's status) |
//! | `exograsp/glove/alive/{host,glove}/<zid>` | liveliness | — |
//!
//! and, for ROS 2 ([`ros2`], `docs/ros2.md`), `sensor_msgs/msg/Image` (`16UC1`) and
//! `CameraInfo` of every frame and the servo command as `sensor_msgs/msg/JointState`, with the
//! liveliness tokens of `rmw_zenoh_cpp`.
//!
//! The pure parts — [`cdr`], [`ros2`] keys and tokens, [`codec`], the [`glove`] messages, the
//! [`session`] options — build and are tested without Zenoh; the sessions, nodes, the host's
//! source and remote glove need the `zenoh` feature and are tested on loopback.
#![deny(missing_docs)]

#[cfg(feature = "zenoh")]
pub mod camera;
pub mod cdr;
pub mod codec;
pub mod glove;
#[cfg(feature = "zenoh")]
pub mod glove_node;
pub mod ros2;
pub mod session;

pub use session::NetConfig;

/// Nanoseconds since the Unix epoch (the attachments' and commands' clock).
pub fn now_unix_ns() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as i64)
}
