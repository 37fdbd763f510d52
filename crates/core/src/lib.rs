//! # exograsp-core
//!
//! The pure perception core of exograsp: Algorithm 1 of *Point Cloud-based Grasping for Soft Hand
//! Exoskeleton*, from a depth frame to the target object and the control state S_{t+1}.
//!
//! No I/O, no threads, no clocks: time enters through [`Clock`], randomness through a seed, so the
//! same frame, configuration and seed always give the same result.
//!
//! | step | module | paper |
//! |---|---|---|
//! | depth → point cloud | [`cloud`] | eq. 3 |
//! | ε-neighbourhood density ρ, confidence w | [`density`] | eq. 4–5 |
//! | PROSAC plane | [`prosac`] | eq. 6–9 |
//! | support plane among several PROSAC planes | [`support`] | (not in the paper) |
//! | the support surface: the plane with the sensor's bend | [`surface`] | (not in the paper) |
//! | residual H_t, DBSCAN (ε, μ) | [`dbscan`] | Section II-C |
//! | touching / stacked objects split at concave creases | [`separate`] | (not in the paper) |
//! | clusters split where colour and surface change (with a colour frame) | [`color_split`] | (not in the paper) |
//! | an object standing on another's top face cut off | [`stack`] | (not in the paper) |
//! | PCA centroid, scene graph G_t, target | [`pca`], [`target`] | eq. 14 |
//! | control law | [`target::control_state`] | eq. 15 |
#![deny(missing_docs)]
// Numeric kernels index several parallel arrays with one counter; iterator zips read worse.
#![allow(clippy::needless_range_loop)]

pub mod clock;
pub mod cloud;
pub mod color_split;
pub mod config;
pub mod dbscan;
pub mod density;
pub mod error;
pub mod frame;
pub mod grid;
pub mod pca;
pub mod pipeline;
pub mod prosac;
pub mod quantiles;
pub mod rng;
pub mod scene;
pub mod separate;
pub mod stack;
pub mod support;
pub mod surface;
pub mod target;

pub use config::DetectConfig;
pub use error::CoreError;
pub use frame::{ColorImage, ColorView, DepthImage, DepthView, Intrinsics};
pub use pipeline::{Clock, Detector, NoClock};
pub use scene::{Cluster, Detection, Edge, Plane, PlaneFit, StageTimes, Status, Target};

/// Label of a pixel with no point (no depth, out of range, cropped) or of a point dropped
/// beyond the plane (`residual.drop_far_side`).
pub const LABEL_NONE: u16 = 0;
/// Label of a pixel on the plane π*.
pub const LABEL_PLANE: u16 = 1;
/// Label of a DBSCAN noise point.
pub const LABEL_NOISE: u16 = 2;
/// Label of cluster 0; cluster k is `LABEL_CLUSTER0 + k`.
pub const LABEL_CLUSTER0: u16 = 3;
