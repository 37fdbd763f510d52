//! # exograsp-viz
//!
//! See what the pipeline sees. Every stage of Algorithm 1 made visible, without a GUI
//! dependency in the default build:
//!
//! | what | module | output |
//! |---|---|---|
//! | shaded depth image (Lambert, headlamp) | [`shade`] | [`RgbImage`] |
//! | label overlay: plane, noise, clusters, outlines, PCA centroids, G_t edges, target, τ, S_{t+1} | [`overlay`] | PNG |
//! | point clouds per stage (P coloured by w of eq. 5, π* inliers, H_t, clusters) | [`stages`], [`ply`] | PLY |
//! | per-object reconstructions in the form of the paper's Fig. 6 | [`figure`] | PNG |
//! | rendering off the control loop's thread (drops, never blocks) | [`offload`] | — |
//! | every stage streamed to a Rerun viewer or `.rrd` file (feature `rerun`) | `rerun_log` | Rerun |
//!
//! Coordinates are the camera frame of eq. 3 in millimetres: x right, y down, z forward
//! (optical axis). Pixel (u, v) is column u, row v, origin top-left.
//!
//! Everything here is deterministic: the same frame, labels and detection give the same bytes.
#![deny(missing_docs)]
// Raster kernels index parallel arrays with one counter; iterator zips read worse.
#![allow(clippy::needless_range_loop)]

pub mod color;
pub mod error;
pub mod figure;
pub mod font;
pub mod image;
pub mod offload;
pub mod overlay;
pub mod ply;
#[cfg(feature = "rerun")]
pub mod rerun_log;
pub mod shade;
pub mod stages;

pub use color::Rgb;
pub use error::VizError;
pub use figure::{render_figure, FigureOptions, FigureTile};
pub use image::RgbImage;
pub use overlay::{render_overlay, OverlayInfo, OverlayStyle};
pub use ply::{read_ply, write_ply, PlyPoint};
pub use stages::{stage_points, Stage};
