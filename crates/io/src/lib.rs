//! # exograsp-io
//!
//! Files in and out of the perception core: depth images (16-bit PNG, `.npy`), intrinsics files,
//! label images, frame folders, and the [`source::DepthSource`] interface every depth source
//! (folders, RealSense recordings, live cameras, the simulator) implements.
//!
//! | module | what |
//! |---|---|
//! | [`clock`] | [`clock::WallClock`]: the monotonic wall clock, the one real [`exograsp_core::Clock`] |
//! | [`color`] | colour images registered to depth: read 8-bit RGB from PNG / JPEG, find it beside a depth frame, resample, write PNG |
//! | [`depth`] | depth images M_t(u, v): read 16-bit PNG / `.npy`, write 16-bit PNG |
//! | [`npy`] | the `.npy` decoder (v1–v3, 2-D, `<u2` / `<f4` / `<f8`) |
//! | [`intrinsics`] | intrinsics Φ (eq. 2) from RealSense, Open3D, UOIS and the project's JSON forms |
//! | [`labels`] | per-pixel label images (16-bit PNG out; 8/16-bit in) |
//! | [`frames`] | command-line arguments → depth-image files (directories, natural order) |
//! | [`folder`] | [`folder::FolderSource`]: a frame folder as a [`source::DepthSource`] |
//! | [`source`] | the [`source::DepthSource`] interface |
//!
//! Decoders take `&[u8]` and never panic; file functions return [`IoError`], which names the file
//! and says what was expected. Writers are atomic (temporary file + rename); the depth writer
//! refuses to overwrite unless asked ([`Overwrite`]), the label writer replaces per-frame outputs
//! (see [`labels::write_label_png`]).
#![deny(missing_docs)]

mod atomic;
pub mod clock;
pub mod color;
pub mod depth;
pub mod error;
pub mod folder;
pub mod frames;
pub mod intrinsics;
pub mod labels;
pub mod npy;
mod pngio;
pub use pngio::DECODE_LIMIT_BYTES;
pub mod source;
#[cfg(test)]
mod testutil;

pub use atomic::{write_atomic, Overwrite};
pub use color::{find_color_for, read_color, read_color_registered, write_color_png};
pub use depth::{read_depth, read_depth_with_info, write_depth_png};
pub use error::{FormatError, IoError};
pub use folder::{FolderOptions, FolderSource};
pub use frames::{expand_frame_args, list_depth_frames};
pub use intrinsics::{find_intrinsics_for, read_intrinsics, IntrinsicsEntry, IntrinsicsFile};
pub use labels::{read_label_png, write_label_png, LabelImage};
