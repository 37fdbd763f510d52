//! Every stage of Algorithm 1 logged to [Rerun](https://rerun.io) (feature `rerun`, Rerun SDK
//! 0.36.3): a live viewer, or an `.rrd` file to open later with `rerun FILE.rrd` (a viewer of the
//! same 0.36 version).
//!
//! # Coordinate frames and units
//! `world` is the camera frame of eq. 3 (x right, y down, z forward: Rerun's `RDF`), in
//! **metres** so that the viewer's own back-projection of the depth image (through the pinhole
//! and `DepthMeter`) lands on the logged points. There is no camera pose: a wrist-mounted
//! camera has no fixed world, so the camera *is* the world (`world/camera` has the identity
//! transform to `world`).
//!
//! # Timelines
//! `frame`: the frame index (detect: position in the input; run: the source's frame number).
//! `time`: seconds — the frame's loop time in `exograsp run`; absent in `exograsp detect`.
//! Controller samples of `exograsp run` ([`RerunLogger::log_control`]) are on `time` only:
//! the controller ticks between frames too.
//!
//! # Entity paths
//! | path | archetype | content |
//! |---|---|---|
//! | `world` | ViewCoordinates (static) | RDF |
//! | `world/camera` | Pinhole | intrinsics Φ (eq. 2) and resolution |
//! | `world/camera/depth` | DepthImage | M_t(u, v), raw units, `meter` = 1 / depth unit |
//! | `world/camera/labels` | SegmentationImage | per-pixel labels (0 none, 1 plane, 2 noise, 3 + k cluster k); class names and colours from the static AnnotationContext at `world/camera/labels` |
//! | `world/points` | Points3D | the cloud P, coloured by confidence w (eq. 5, viridis: dark = sparse, yellow = dense) |
//! | `world/plane` | Points3D | inliers of π* (eq. 9) |
//! | `world/noise` | Points3D | DBSCAN noise |
//! | `world/clusters/k` | Points3D | cluster k in its colour (the same colour as in the PNG overlays and PLY files) |
//! | `world/clusters/k/centroid` | Points3D | PCA centroid g_k, labelled `#k` |
//! | `world/clusters/k/axes` | Arrows3D | principal axes from g_k, each 2σ long (σ² the eigenvalue), red / green / blue = major / middle / minor |
//! | `world/graph` | LineStrips3D | scene graph G_t edges between centroids, labelled with ‖g_a − g_b‖ in mm |
//! | `world/target` | Points3D | the target of eq. 14, labelled `target #k D mm` (cleared when there is none) |
//! | `plots/target_distance_mm` | Scalars | ‖g‖ of the target (no sample without target) |
//! | `plots/target_z_mm` | Scalars | z_o of eq. 15 |
//! | `plots/tau_mm` | Scalars | τ of eq. 15 |
//! | `plots/control_state` | Scalars | S_{t+1} of eq. 15 (Algorithm 1's output) |
//! | `plots/timing_ms/{cloud,density,prosac,residual,dbscan,scene,total}` | Scalars | stage times |
//! | `plots/servo_command` | Scalars | the command sent to the servo (0..=180, 90 = stop) ([`RerunLogger::log_control`]) |
//! | `plots/phase` | Scalars | the controller's phase as a number ([`ControlSample::phase_code`]) |
//! | `plots/closure` | Scalars | glove closure 0..=1, when measured |
//! | `plots/force_n` | Scalars | fingertip force, N, when measured |
//! | `log/detect` | TextLog | status and reason of each frame |
//! | `log/controller` | TextLog | the controller's phase and supervisor state, on each change |
//!
//! `world/clusters` is cleared (recursively) before each frame, so clusters of earlier frames
//! do not linger.

use std::path::Path;

use exograsp_core::cloud::PointCloud;
use exograsp_core::{DepthImage, Detection, Detector, Intrinsics, Status};
use exograsp_core::{LABEL_CLUSTER0, LABEL_NOISE, LABEL_NONE, LABEL_PLANE};

use crate::color::{cluster_color, colormap, Rgb};
use crate::error::VizError;

/// Number of cluster classes named in the annotation context (clusters beyond keep their ids
/// but are drawn in a default colour by the viewer's segmentation view; the 3-D points always
/// carry their own colour).
const ANNOTATED_CLUSTERS: u16 = 64;

/// Application id of the recordings (what the viewer groups them under).
pub const APPLICATION_ID: &str = "exograsp";

fn err(e: impl std::fmt::Display) -> VizError {
    VizError::Rerun(e.to_string())
}

fn color(c: Rgb) -> rerun::Color {
    rerun::Color::from_rgb(c.0[0], c.0[1], c.0[2])
}

fn rgba(c: Rgb) -> rerun::Rgba32 {
    rerun::Rgba32::from_rgb(c.0[0], c.0[1], c.0[2])
}

fn metres(p_mm: [f64; 3]) -> [f32; 3] {
    [
        (p_mm[0] / 1000.0) as f32,
        (p_mm[1] / 1000.0) as f32,
        (p_mm[2] / 1000.0) as f32,
    ]
}

/// Everything [`RerunLogger::log_frame`] needs from one frame, owned, so that it can be handed
/// to a background thread ([`crate::offload::Offload`]) while the detector moves on.
#[derive(Debug, Clone)]
pub struct FrameData {
    /// The depth frame M_t.
    pub depth: DepthImage,
    /// Its intrinsics Φ.
    pub intrinsics: Intrinsics,
    /// The point cloud P of the frame (eq. 3), mm.
    pub cloud: PointCloud,
    /// Label of each point of `cloud` (0 none, 1 plane, 2 noise, 3 + k cluster k).
    pub point_labels: Vec<u16>,
    /// Confidence w_i of each point (eq. 5); all 0 when the frame stopped before step 2.
    pub confidence: Vec<f32>,
    /// The detection.
    pub detection: Detection,
}

impl FrameData {
    /// Copies what is needed to log `detection`, which `det` just produced from `depth`. Costs
    /// copies of the depth image and the cloud, no per-pixel work (the label image is built by
    /// [`FrameData::label_image`], on the logging side).
    pub fn capture(
        det: &Detector,
        depth: &DepthImage,
        intrinsics: &Intrinsics,
        detection: &Detection,
    ) -> Self {
        let cloud = det.cloud().clone();
        let have_w = detection.status != Status::InvalidFrame;
        let confidence = (0..cloud.len())
            .map(|i| {
                if have_w {
                    det.confidence(i) as f32
                } else {
                    0.0
                }
            })
            .collect();
        Self {
            depth: depth.clone(),
            intrinsics: *intrinsics,
            cloud,
            point_labels: det.point_labels().to_vec(),
            confidence,
            detection: detection.clone(),
        }
    }

    /// Per-pixel labels (the same image as [`Detector::label_image`] of that frame): every
    /// valid pixel a point stands for carries the point's label. Empty if the cloud was not
    /// built from this image.
    pub fn label_image(&self) -> Vec<u16> {
        let mut out = Vec::new();
        if !self
            .cloud
            .pixel_image(&self.depth, &self.point_labels, LABEL_NONE, &mut out)
        {
            out.clear();
        }
        out
    }
}

/// The controller's side of one loop tick, for the time series of [`RerunLogger::log_control`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlSample {
    /// Loop time, s.
    pub time_s: f64,
    /// The command sent to the servo (0..=180, 90 = stationary, > 90 closes).
    pub servo_command: f64,
    /// The phase as a number for the plot (the caller documents the code; `exograsp run`: 0
    /// idle, 1 armed, 2 closing, 3 holding, 4 releasing).
    pub phase_code: f64,
    /// The phase in words.
    pub phase: &'static str,
    /// The safety supervisor's state in words.
    pub supervisor: &'static str,
    /// Glove closure 0..=1, if measured.
    pub closure: Option<f64>,
    /// Fingertip force, N, if measured.
    pub force_n: Option<f64>,
}

/// Logs frames of the pipeline to a Rerun recording stream (see the module docs for what goes
/// where). Cheap to clone (the stream is shared); each thread sets its own time
/// ([`RerunLogger::set_time`]).
#[derive(Clone)]
pub struct RerunLogger {
    rec: rerun::RecordingStream,
    last_control_text: std::sync::Arc<std::sync::Mutex<String>>,
}

impl RerunLogger {
    /// Writes the recording to `path`, an `.rrd` file. The file is created or **truncated**:
    /// the caller decides whether an existing file may be replaced.
    pub fn save(path: &Path) -> Result<Self, VizError> {
        let rec = rerun::RecordingStreamBuilder::new(APPLICATION_ID)
            .save(path)
            .map_err(|e| VizError::Rerun(format!("{}: {e}", path.display())))?;
        Self::from_stream(rec)
    }

    /// Streams to a Rerun viewer: the one already listening on the default port (9876), or a
    /// new one spawned from the `rerun` executable on `PATH`.
    pub fn spawn() -> Result<Self, VizError> {
        let rec = rerun::RecordingStreamBuilder::new(APPLICATION_ID)
            .spawn()
            .map_err(|e| {
                VizError::Rerun(format!(
                    "starting or reaching a Rerun viewer: {e} (install one of the SDK's version \
                     with `cargo install rerun-cli --locked --version 0.36.3`, or use \
                     --rerun-save FILE.rrd)"
                ))
            })?;
        Self::from_stream(rec)
    }

    /// Wraps an existing stream and logs the static parts (view coordinates, annotation context).
    pub fn from_stream(rec: rerun::RecordingStream) -> Result<Self, VizError> {
        rec.log_static("world", &rerun::ViewCoordinates::RDF())
            .map_err(err)?;
        let mut classes: Vec<(u16, String, rerun::Rgba32)> = vec![
            (LABEL_NONE, "none".into(), rgba(Rgb::NONE)),
            (LABEL_PLANE, "plane".into(), rgba(Rgb::PLANE)),
            (LABEL_NOISE, "noise".into(), rgba(Rgb::NOISE)),
        ];
        for k in 0..ANNOTATED_CLUSTERS {
            classes.push((
                LABEL_CLUSTER0 + k,
                format!("cluster {k}"),
                rgba(cluster_color(u32::from(k))),
            ));
        }
        let ctx = rerun::AnnotationContext::new(
            classes.iter().map(|(id, name, c)| (*id, name.as_str(), *c)),
        );
        rec.log_static("world/camera/labels", &ctx).map_err(err)?;
        Ok(Self {
            rec,
            last_control_text: Default::default(),
        })
    }

    /// The underlying stream (to log more of your own).
    pub fn stream(&self) -> &rerun::RecordingStream {
        &self.rec
    }

    /// Sets the timelines for what this thread logs next: `frame` = `index` if given, `time` =
    /// `time_s` seconds if given.
    pub fn set_time(&self, frame: Option<i64>, time_s: Option<f64>) {
        if let Some(i) = frame {
            self.rec.set_time_sequence("frame", i);
        }
        if let Some(t) = time_s {
            self.rec.set_duration_secs("time", t);
        }
    }

    fn scalar(&self, path: &str, v: f64) -> Result<(), VizError> {
        self.rec.log(path, &rerun::Scalars::single(v)).map_err(err)
    }

    /// Logs one frame (see the module docs for what goes where); `tau_mm` is the τ of eq. 15.
    /// Call [`RerunLogger::set_time`] first.
    pub fn log_frame(&self, f: &FrameData, tau_mm: Option<f64>) -> Result<(), VizError> {
        let rec = &self.rec;
        let (depth, intrinsics, detection) = (&f.depth, &f.intrinsics, &f.detection);
        let (w, h) = (depth.width, depth.height);
        rec.log(
            "world/camera",
            &rerun::Pinhole::from_focal_length_and_resolution(
                [intrinsics.fx as f32, intrinsics.fy as f32],
                [w as f32, h as f32],
            )
            .with_principal_point([intrinsics.cx as f32, intrinsics.cy as f32])
            .with_image_plane_distance(0.2f32),
        )
        .map_err(err)?;
        let bytes: Vec<u8> = depth.data.iter().flat_map(|d| d.to_le_bytes()).collect();
        rec.log(
            "world/camera/depth",
            &rerun::DepthImage::from_gray16(bytes, [w, h])
                .with_meter((1.0 / depth.depth_unit_m) as f32),
        )
        .map_err(err)?;
        let labels = f.label_image();
        if !labels.is_empty() {
            let lb: Vec<u8> = labels.iter().flat_map(|l| l.to_le_bytes()).collect();
            rec.log(
                "world/camera/labels",
                &rerun::SegmentationImage::new(
                    lb,
                    rerun::components::ImageFormat::segmentation(
                        [w, h],
                        rerun::datatypes::ChannelDatatype::U16,
                    ),
                ),
            )
            .map_err(err)?;
        }

        let cloud = &f.cloud;
        let pl = &f.point_labels;
        let n = cloud.len().min(pl.len()).min(f.confidence.len());
        let pos = |i: usize| {
            [
                cloud.x[i] / 1000.0,
                cloud.y[i] / 1000.0,
                cloud.z[i] / 1000.0,
            ]
        };
        let all: Vec<[f32; 3]> = (0..n).map(pos).collect();
        let wcol: Vec<rerun::Color> = (0..n)
            .map(|i| color(colormap(f64::from(f.confidence[i]))))
            .collect();
        rec.log(
            "world/points",
            &rerun::Points3D::new(all)
                .with_colors(wcol)
                .with_radii([0.002f32]),
        )
        .map_err(err)?;
        let select =
            |want: u16| -> Vec<[f32; 3]> { (0..n).filter(|&i| pl[i] == want).map(pos).collect() };
        rec.log(
            "world/plane",
            &rerun::Points3D::new(select(LABEL_PLANE))
                .with_colors([color(Rgb::PLANE)])
                .with_radii([0.003f32]),
        )
        .map_err(err)?;
        rec.log(
            "world/noise",
            &rerun::Points3D::new(select(LABEL_NOISE))
                .with_colors([color(Rgb::NOISE)])
                .with_radii([0.003f32]),
        )
        .map_err(err)?;
        rec.log("world/clusters", &rerun::Clear::recursive())
            .map_err(err)?;
        for c in &detection.clusters {
            let base = format!("world/clusters/{}", c.id);
            let label = u32::from(LABEL_CLUSTER0) + c.id;
            let col = color(cluster_color(c.id));
            let pts: Vec<[f32; 3]> = (0..n)
                .filter(|&i| u32::from(pl[i]) == label)
                .map(pos)
                .collect();
            rec.log(
                base.as_str(),
                &rerun::Points3D::new(pts)
                    .with_colors([col])
                    .with_radii([0.004f32]),
            )
            .map_err(err)?;
            let g = metres(c.centroid_mm);
            rec.log(
                format!("{base}/centroid").as_str(),
                &rerun::Points3D::new([g])
                    .with_colors([col])
                    .with_radii([0.01f32])
                    .with_labels([format!("#{}", c.id)]),
            )
            .map_err(err)?;
            let arrows: Vec<[f32; 3]> = (0..3)
                .map(|k| {
                    let len_m = 2.0 * c.eigenvalues_mm2[k].max(0.0).sqrt() / 1000.0;
                    [
                        (c.axes[k][0] * len_m) as f32,
                        (c.axes[k][1] * len_m) as f32,
                        (c.axes[k][2] * len_m) as f32,
                    ]
                })
                .collect();
            rec.log(
                format!("{base}/axes").as_str(),
                &rerun::Arrows3D::from_vectors(arrows)
                    .with_origins([g, g, g])
                    .with_colors([
                        rerun::Color::from_rgb(230, 60, 60),
                        rerun::Color::from_rgb(60, 200, 60),
                        rerun::Color::from_rgb(70, 110, 240),
                    ]),
            )
            .map_err(err)?;
        }
        let centre = |id: u32| {
            detection
                .clusters
                .iter()
                .find(|c| c.id == id)
                .map(|c| metres(c.centroid_mm))
        };
        let mut strips = Vec::new();
        let mut names = Vec::new();
        for e in &detection.edges {
            if let (Some(a), Some(b)) = (centre(e.a), centre(e.b)) {
                strips.push(vec![a, b]);
                names.push(format!("{:.0} mm", e.distance_mm));
            }
        }
        rec.log(
            "world/graph",
            &rerun::LineStrips3D::new(strips)
                .with_labels(names)
                .with_colors([rerun::Color::from_rgb(220, 220, 220)]),
        )
        .map_err(err)?;
        match detection.target {
            Some(t) => {
                rec.log(
                    "world/target",
                    &rerun::Points3D::new([metres(t.centroid_mm)])
                        .with_colors([color(Rgb::TARGET)])
                        .with_radii([0.02f32])
                        .with_labels([format!("target #{} {:.0} mm", t.id, t.distance_mm)]),
                )
                .map_err(err)?;
                self.scalar("plots/target_distance_mm", t.distance_mm)?;
                self.scalar("plots/target_z_mm", t.z_mm)?;
            }
            None => {
                rec.log("world/target", &rerun::Clear::flat())
                    .map_err(err)?;
            }
        }
        if let Some(tau) = tau_mm {
            self.scalar("plots/tau_mm", tau)?;
        }
        self.scalar("plots/control_state", f64::from(detection.control_state))?;
        let t = detection.timing_ms;
        for (name, v) in [
            ("cloud", t.cloud),
            ("density", t.density),
            ("prosac", t.prosac),
            ("residual", t.residual),
            ("dbscan", t.dbscan),
            ("scene", t.scene),
            ("total", t.total),
        ] {
            self.scalar(&format!("plots/timing_ms/{name}"), v)?;
        }
        let text = match &detection.reason {
            Some(r) => format!("{:?}: {r}", detection.status),
            None => format!("{:?}", detection.status),
        };
        rec.log("log/detect", &rerun::TextLog::new(text))
            .map_err(err)?;
        Ok(())
    }

    /// Logs the controller's side of a loop tick at `sample.time_s` on the `time` timeline:
    /// the servo command, the phase, closure and force as time series, and the phase and
    /// supervisor state in words whenever they change.
    pub fn log_control(&self, sample: &ControlSample) -> Result<(), VizError> {
        self.rec.set_duration_secs("time", sample.time_s);
        self.scalar("plots/servo_command", sample.servo_command)?;
        self.scalar("plots/phase", sample.phase_code)?;
        if let Some(c) = sample.closure {
            self.scalar("plots/closure", c)?;
        }
        if let Some(f) = sample.force_n {
            self.scalar("plots/force_n", f)?;
        }
        let text = format!("{}, supervisor {}", sample.phase, sample.supervisor);
        let changed = match self.last_control_text.lock() {
            Ok(mut last) if *last != text => {
                last.clone_from(&text);
                true
            }
            Ok(_) => false,
            Err(_) => true,
        };
        if changed {
            self.rec
                .log("log/controller", &rerun::TextLog::new(text))
                .map_err(err)?;
        }
        Ok(())
    }

    /// Blocks until everything logged so far reached the sink (file or viewer).
    pub fn flush(&self) -> Result<(), VizError> {
        self.rec.flush_blocking().map_err(err)
    }
}

/// The entity paths an `.rrd` file holds, each with the number of rows logged to it (one per
/// `log` call), without the leading `/` (e.g. `world/clusters/0/centroid`). For checks and
/// tests of what a recording contains.
pub fn recorded_entities(path: &Path) -> Result<std::collections::BTreeMap<String, u64>, VizError> {
    use re_log_encoding::Decoder;
    use rerun::log::{Chunk, LogMsg};
    let file = std::fs::File::open(path)
        .map_err(|e| VizError::Rerun(format!("{}: {e}", path.display())))?;
    let mut out = std::collections::BTreeMap::new();
    for msg in Decoder::<LogMsg>::decode_lazy(std::io::BufReader::new(file)) {
        let msg = msg.map_err(|e| VizError::Rerun(format!("{}: {e}", path.display())))?;
        if let LogMsg::ArrowMsg(_, arrow) = msg {
            let chunk = Chunk::from_arrow_msg(&arrow)
                .map_err(|e| VizError::Rerun(format!("{}: {e}", path.display())))?;
            let name = chunk.entity_path().to_string();
            let name = name.trim_start_matches('/').to_string();
            *out.entry(name).or_insert(0) += chunk.num_rows() as u64;
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use exograsp_core::{DetectConfig, NoClock};

    fn scene() -> (DepthImage, Intrinsics, Detector, Detection) {
        // A 160x120 table at 600 mm with two 20x20 px boxes 60 mm nearer.
        let (w, h) = (160u32, 120u32);
        let mut data = vec![600u16; (w * h) as usize];
        for v in 50..70 {
            for u in (30..50).chain(100..120) {
                data[(v * w + u) as usize] = 540;
            }
        }
        let depth = DepthImage::new(w, h, 0.001, data).unwrap();
        let k = Intrinsics::d415_640x480().scaled_to(w, h);
        let mut cfg = DetectConfig::default();
        cfg.cloud.decimation = 2;
        let mut det = Detector::new(cfg).unwrap();
        let d = det.detect(&depth, &k, &mut NoClock).unwrap();
        (depth, k, det, d)
    }

    #[test]
    fn captured_label_image_equals_the_detectors() {
        let (depth, k, det, d) = scene();
        let f = FrameData::capture(&det, &depth, &k, &d);
        let mut want = Vec::new();
        det.label_image(&depth, &mut want);
        assert_eq!(f.label_image(), want);
        assert!(want.iter().any(|&l| l >= LABEL_CLUSTER0));
        assert_eq!(f.confidence.len(), det.cloud().len());
    }

    #[test]
    fn a_saved_recording_holds_every_documented_stage() {
        let (depth, k, det, d) = scene();
        assert!(d.clusters.len() >= 2 && d.target.is_some(), "{d:?}");
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.rrd");
        let log = RerunLogger::save(&path).unwrap();
        let f = FrameData::capture(&det, &depth, &k, &d);
        for i in 0..3 {
            log.set_time(Some(i), Some(i as f64 * 0.1));
            log.log_frame(&f, Some(400.0)).unwrap();
            log.log_control(&ControlSample {
                time_s: i as f64 * 0.1,
                servo_command: 90.0,
                phase_code: 0.0,
                phase: "idle",
                supervisor: "ok",
                closure: Some(0.0),
                force_n: None,
            })
            .unwrap();
        }
        log.flush().unwrap();
        drop(log);
        let got = recorded_entities(&path).unwrap();
        for p in [
            "world",
            "world/camera",
            "world/camera/depth",
            "world/camera/labels",
            "world/points",
            "world/plane",
            "world/noise",
            "world/clusters",
            "world/clusters/0",
            "world/clusters/0/centroid",
            "world/clusters/0/axes",
            "world/clusters/1/centroid",
            "world/graph",
            "world/target",
            "plots/target_distance_mm",
            "plots/tau_mm",
            "plots/control_state",
            "plots/timing_ms/total",
            "plots/servo_command",
            "plots/phase",
            "plots/closure",
            "log/detect",
            "log/controller",
        ] {
            assert!(got.contains_key(p), "{p} missing from {got:?}");
        }
        assert_eq!(got["world/points"], 3);
        assert_eq!(got["plots/servo_command"], 3);
        // The controller text is logged on change only.
        assert_eq!(got["log/controller"], 1);
        assert!(!got.contains_key("plots/force_n"));
    }
}
