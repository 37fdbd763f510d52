//! The depth stream of a ROS 1 `.bag` written by librealsense (≤ 2.56, RealSense Viewer).
//!
//! Layout (librealsense file format v4): `/device_<d>/sensor_<s>/Depth_<n>/image/data`
//! (`sensor_msgs/Image`, `mono16`; `header.seq` = frame number, `header.stamp` = frame timestamp),
//! `…/Depth_<n>/info` (`realsense_msgs/StreamInfo`: fps, encoding),
//! `…/Depth_<n>/info/camera_info` (`sensor_msgs/CameraInfo`), and
//! `/device_<d>/sensor_<s>/option/Depth_Units/value` (`std_msgs/Float32`, metres per unit).
//!
//! Colour (unless asked for none): `…/Color_<n>/image/data` (`sensor_msgs/Image`, `rgb8`,
//! `bgr8`, `rgba8`, `bgra8`) of the same device, with `…/Color_<n>/info/camera_info` and the
//! streams' poses `…/Depth_<n>/tf/<ref>`, `…/Color_<n>/tf/<ref>` (`geometry_msgs/Transform`,
//! reference → stream), paired with the depth frames and aligned to them ([`crate::color`]).

use std::collections::{HashMap, VecDeque};
use std::path::Path;

use exograsp_io::source::{ColorMode, Frame};

use crate::align::Extrinsics;
use crate::bag::{BagIndex, BagMessage, BagReader};
use crate::color::{nearest, stream_intrinsics, ColorStream};
use crate::error::{ErrorKind, RecordingError};
use crate::info::{intrinsics_from, Format, RecordingInfo, StreamProfile};
use crate::msg::{self, Serialization};
use crate::topics::{self, StreamPrefix};

/// Largest metadata message kept while looking for the stream's description.
const MAX_METADATA_BYTES: usize = 1 << 20;

const IMAGE_TYPE: &str = "sensor_msgs/Image";

/// Colour frames kept while waiting for the depth frame they belong to.
const MAX_PENDING_COLOR: usize = 4;

/// Messages read past the first depth frame while looking for the streams' extrinsics
/// (librealsense writes them when the first frames arrive, after the first depth image).
const MAX_LOOKAHEAD_MESSAGES: usize = 256;

/// Reads the depth frames of a ROS 1 bag.
pub struct BagSource {
    reader: BagReader,
    info: RecordingInfo,
    depth_conn: u32,
    /// The next depth message, read ahead (the first while opening, later while looking for the
    /// colour frame of the one before).
    peeked: Option<BagMessage>,
    /// Connection of the colour images, once seen.
    color_conn: Option<u32>,
    /// Colour frames read but not yet past: (stamp s, message).
    pending: VecDeque<(f64, BagMessage)>,
    /// Messages read ahead while opening, handed on before the reader's next ones.
    ahead: VecDeque<BagMessage>,
}

impl BagSource {
    /// Opens `path` and reads the depth stream's description (everything before its first frame),
    /// with its colour stream where it has one.
    pub fn open(path: &Path) -> Result<Self, RecordingError> {
        Self::open_with(path, ColorMode::Auto)
    }

    /// [`BagSource::open`], reading colour as `color` says.
    pub fn open_with(path: &Path, color: ColorMode) -> Result<Self, RecordingError> {
        let mut reader = BagReader::open(path)?;
        // A damaged index only costs the frame count; the messages are read front to back.
        let index = reader.read_index().ok().flatten();
        let mut latest: HashMap<String, Vec<u8>> = HashMap::new();
        let mut topics_seen: Vec<String> = Vec::new();
        let mut early_color: Vec<(u32, BagMessage)> = Vec::new();
        let (depth_conn, prefix, first) = loop {
            let Some(m) = reader.next_message()? else {
                let pattern = "/device_<d>/sensor_<s>/Depth_<n>/image/data";
                return Err(RecordingError::new(
                    path,
                    ErrorKind::MissingTopic {
                        topic: pattern.into(),
                        detail: format!(
                            "no depth stream ({IMAGE_TYPE}) in the recording; its topics are: {}",
                            topics_seen.join(", ")
                        ),
                    },
                ));
            };
            let Some(conn) = reader.connection(m.conn) else {
                continue;
            };
            if !topics_seen.contains(&conn.topic) {
                topics_seen.push(conn.topic.clone());
            }
            if conn.msg_type == IMAGE_TYPE {
                if let Some(prefix) = topics::depth_topic(&conn.topic, "image/data") {
                    break (m.conn, prefix, m);
                }
                if color.wanted()
                    && topics::stream_topic(&conn.topic, "Color", "image/data").is_some()
                {
                    early_color.push((m.conn, m));
                    continue;
                }
            }
            if m.data.len() <= MAX_METADATA_BYTES {
                latest.insert(conn.topic.clone(), m.data);
            }
        };
        let topic = reader
            .connection(depth_conn)
            .map(|c| c.topic.clone())
            .unwrap_or_default();
        let mut info = describe(path, &prefix, &topic, &latest)?;
        let ahead = if color.wanted() {
            look_ahead_for_poses(&mut reader, &prefix, &mut latest)?
        } else {
            VecDeque::new()
        };
        info.color = describe_color(path, &prefix, &info, &latest, color)?;
        info.frame_count = index.as_ref().map(|i| i.message_count(depth_conn));
        let first_stamp_s = msg::image(Serialization::Ros1, &first.data)
            .ok()
            .map(|m| m.header.stamp_s);
        info.duration_s = match (first_stamp_s, index.as_ref()) {
            (Some(first_s), Some(index)) => {
                last_stamp_s(&mut reader, index, depth_conn).map(|last_s| last_s - first_s)
            }
            _ => None,
        };
        let mut source = Self {
            reader,
            info,
            depth_conn,
            peeked: Some(first),
            color_conn: None,
            pending: VecDeque::new(),
            ahead,
        };
        for (conn, m) in early_color {
            if source.is_color(conn) {
                source.keep_color(m);
            }
        }
        Ok(source)
    }

    /// The next message: one read ahead while opening, else the reader's next.
    fn next_raw(&mut self) -> Result<Option<BagMessage>, RecordingError> {
        match self.ahead.pop_front() {
            Some(m) => Ok(Some(m)),
            None => self.reader.next_message(),
        }
    }

    /// Whether messages on `conn` are the colour stream's images.
    fn is_color(&mut self, conn: u32) -> bool {
        let Some(stream) = &self.info.color else {
            return false;
        };
        if let Some(c) = self.color_conn {
            return c == conn;
        }
        let yes = self
            .reader
            .connection(conn)
            .is_some_and(|c| c.topic == stream.topic && c.msg_type == IMAGE_TYPE);
        if yes {
            self.color_conn = Some(conn);
        }
        yes
    }

    fn keep_color(&mut self, m: BagMessage) {
        // A message whose header cannot be read is reported when (if) it is chosen: it keeps the
        // stamp -inf and is never nearest.
        let stamp = msg::image(Serialization::Ros1, &m.data)
            .map(|i| i.header.stamp_s)
            .unwrap_or(f64::NEG_INFINITY);
        if self.pending.len() == MAX_PENDING_COLOR {
            self.pending.pop_front();
        }
        self.pending.push_back((stamp, m));
    }

    /// The recording's metadata.
    pub fn info(&self) -> &RecordingInfo {
        &self.info
    }

    /// The next depth frame, `Ok(None)` at the end.
    pub fn next_frame(&mut self) -> Result<Option<Frame>, RecordingError> {
        let m = loop {
            let m = match self.peeked.take() {
                Some(m) => m,
                None => match self.next_raw()? {
                    Some(m) => m,
                    None => return Ok(None),
                },
            };
            if m.conn == self.depth_conn {
                break m;
            }
            if self.is_color(m.conn) {
                self.keep_color(m);
            }
        };
        let mut frame = self.decode(&m.data)?;
        if self.info.color.is_some() {
            self.attach_color(&mut frame)?;
        }
        Ok(Some(frame))
    }

    /// Reads on until the colour frames around `frame`'s time are known (a colour frame stamped
    /// after it, the next depth frame, or the end), then aligns the nearest one to it.
    fn attach_color(&mut self, frame: &mut Frame) -> Result<(), RecordingError> {
        let t = frame.timestamp_s;
        while self.peeked.is_none() && self.pending.back().is_none_or(|(s, _)| *s < t) {
            match self.next_raw()? {
                None => break,
                Some(m) if m.conn == self.depth_conn => self.peeked = Some(m),
                Some(m) => {
                    if self.is_color(m.conn) {
                        self.keep_color(m);
                    }
                }
            }
        }
        let Some(stream) = &self.info.color else {
            return Ok(());
        };
        let gap = stream.max_gap_s(self.info.stream.fps);
        let pick = nearest(
            self.pending.iter().enumerate().map(|(i, (s, _))| (i, *s)),
            t,
            gap,
        );
        let bad = |detail: String| {
            RecordingError::new(
                self.reader.path(),
                ErrorKind::BadMessage {
                    topic: stream.topic.clone(),
                    detail,
                },
            )
        };
        let required = stream.required(pick, frame.frame_number, t, self.info.stream.fps);
        let Some(i) = required.map_err(bad)? else {
            return Ok(());
        };
        // Older colour frames cannot be nearer to a later depth frame.
        self.pending.drain(..i);
        let data = &self.pending[0].1.data;
        let img = msg::image(Serialization::Ros1, data)
            .map_err(|e| bad(format!("not a {IMAGE_TYPE}: {e}")))?;
        let rgb = msg::image_rgb(&img).map_err(|e| {
            bad(format!(
                "colour frame of depth frame {}: {e}",
                frame.frame_number
            ))
        })?;
        let color = stream
            .align(&frame.depth, img.width, img.height, &rgb)
            .map_err(|e| {
                bad(format!(
                    "colour frame of depth frame {}: {e}",
                    frame.frame_number
                ))
            })?;
        frame.color = Some(color);
        Ok(())
    }

    fn decode(&self, data: &[u8]) -> Result<Frame, RecordingError> {
        let bad = |detail: String| {
            RecordingError::new(
                self.reader.path(),
                ErrorKind::BadMessage {
                    topic: self.info.stream.topic.clone(),
                    detail,
                },
            )
        };
        let img = msg::image(Serialization::Ros1, data)
            .map_err(|e| bad(format!("not a {IMAGE_TYPE}: {e}")))?;
        let frame_number = u64::from(img.header.seq.unwrap_or(0));
        let depth =
            msg::image_depth(&img).map_err(|e| bad(format!("frame {frame_number}: {e}")))?;
        self.info.frame(
            img.width,
            img.height,
            depth,
            frame_number,
            img.header.stamp_s,
        )
    }
}

/// Stamp of the last message on `conn`, read from the last chunk the index lists for it.
fn last_stamp_s(reader: &mut BagReader, index: &BagIndex, conn: u32) -> Option<f64> {
    let pos = index.last_chunk_with(conn)?;
    let messages = reader.messages_of_chunk_at(pos).ok()?;
    let last = messages.iter().rev().find(|m| m.conn == conn)?;
    Some(
        msg::image(Serialization::Ros1, &last.data)
            .ok()?
            .header
            .stamp_s,
    )
}

/// When the recording has a colour stream whose pose (`…/Color_<n>/tf/<ref>`) is not among the
/// metadata read so far, reads on (at most [`MAX_LOOKAHEAD_MESSAGES`] messages, until it is
/// there) keeping every small message's latest value in `latest`; returns the messages read, to
/// be handed on in order.
fn look_ahead_for_poses(
    reader: &mut BagReader,
    depth: &StreamPrefix,
    latest: &mut HashMap<String, Vec<u8>>,
) -> Result<VecDeque<BagMessage>, RecordingError> {
    let mut ahead = VecDeque::new();
    let has_pose = |latest: &HashMap<String, Vec<u8>>| {
        let color = topics::find_color_stream(
            latest.keys().map(|k| (k.as_str(), IMAGE_TYPE)),
            depth,
            "info/camera_info",
            |_| true,
        );
        match color {
            None => true,
            Some((p, _)) => {
                let head = format!("{}/tf/", p.color_path());
                latest.keys().any(|k| k.starts_with(&head))
            }
        }
    };
    while !has_pose(latest) && ahead.len() < MAX_LOOKAHEAD_MESSAGES {
        let Some(m) = reader.next_message()? else {
            break;
        };
        if let Some(conn) = reader.connection(m.conn) {
            if m.data.len() <= MAX_METADATA_BYTES && conn.msg_type != IMAGE_TYPE {
                latest.insert(conn.topic.clone(), m.data.clone());
            }
        }
        ahead.push_back(m);
    }
    Ok(ahead)
}

/// The colour stream's description from the metadata before the first depth frame: `None` when
/// colour is off or (with [`ColorMode::Auto`]) the recording has none; an error when it is
/// required and absent, or present but not alignable (no intrinsics, no extrinsics).
fn describe_color(
    path: &Path,
    depth: &StreamPrefix,
    info: &RecordingInfo,
    latest: &HashMap<String, Vec<u8>>,
    mode: ColorMode,
) -> Result<Option<ColorStream>, RecordingError> {
    if !mode.wanted() {
        return Ok(None);
    }
    let err = |kind| RecordingError::new(path, kind);
    let found = topics::find_color_stream(
        latest.keys().map(|k| (k.as_str(), IMAGE_TYPE)),
        depth,
        "info/camera_info",
        |_| true,
    );
    let Some((prefix, _)) = found else {
        return match mode {
            ColorMode::Require => Err(err(ErrorKind::MissingTopic {
                topic: "/device_<d>/sensor_<s>/Color_<n>/info/camera_info".into(),
                detail: "colour is required but the recording has no colour stream".into(),
            })),
            _ => Ok(None),
        };
    };
    let base = prefix.color_path();
    let bad = |topic: &str, detail: String| {
        err(ErrorKind::BadMessage {
            topic: topic.to_string(),
            detail,
        })
    };
    let ci_topic = format!("{base}/info/camera_info");
    let ci = msg::camera_info(Serialization::Ros1, &latest[&ci_topic])
        .map_err(|e| bad(&ci_topic, format!("not a sensor_msgs/CameraInfo: {e}")))?;
    let k = ci.k.map(msg::f64_maybe_f32);
    let intr = intrinsics_from(ci.width, ci.height, k[0], k[4], k[2], k[5])
        .map_err(|e| bad(&ci_topic, format!("unusable colour intrinsics: {e}")))?;
    let intrinsics =
        stream_intrinsics(&intr, &ci.distortion_model, &ci.d).map_err(|e| bad(&ci_topic, e))?;
    let depth_intrinsics = stream_intrinsics(
        &info.intrinsics,
        &info.distortion_model,
        &info.distortion_coeffs,
    )
    .map_err(|e| bad(&info.stream.topic, e))?;
    // The poses: reference → stream, for one reference both streams name.
    let pose = |stream_path: &str| -> Vec<(String, &Vec<u8>)> {
        let head = format!("{stream_path}/tf/");
        let mut v: Vec<(String, &Vec<u8>)> = latest
            .iter()
            .filter_map(|(k, d)| Some((k.strip_prefix(&head)?.to_string(), d)))
            .collect();
        v.sort();
        v
    };
    let color_poses = pose(&base);
    let depth_poses = pose(&depth.path());
    let Some((reference, color_tf)) = color_poses.first() else {
        return Err(err(ErrorKind::MissingTopic {
            topic: format!("{base}/tf/<reference>"),
            detail: "the colour stream has no extrinsics, so it cannot be aligned to depth \
                     (pass color=off to read depth alone)"
                .into(),
        }));
    };
    let transform = |topic: String, data: &[u8]| -> Result<Extrinsics, RecordingError> {
        let (t, q) = msg::ros1_transform(data)
            .map_err(|e| bad(&topic, format!("not a geometry_msgs/Transform: {e}")))?;
        Extrinsics::from_quaternion(q, t).map_err(|e| bad(&topic, e))
    };
    let ref_to_color = transform(format!("{base}/tf/{reference}"), color_tf)?;
    // The depth stream's pose to the same reference; none recorded = the depth stream is the
    // reference.
    let ref_to_depth = match depth_poses.iter().find(|(r, _)| r == reference) {
        Some((r, d)) => transform(format!("{}/tf/{r}", depth.path()), d)?,
        None => Extrinsics::IDENTITY,
    };
    let fps = latest
        .get(&format!("{base}/info"))
        .and_then(|d| msg::ros1_stream_info(d).ok());
    Ok(Some(ColorStream {
        topic: format!("{base}/image/data"),
        encoding: fps.as_ref().map(|(_, e)| e.clone()).unwrap_or_default(),
        fps: fps.map(|(f, _)| f64::from(f)).filter(|&f| f > 0.0),
        intrinsics,
        depth_intrinsics,
        depth_to_color: crate::color::depth_to_color(&ref_to_depth, &ref_to_color),
        mode,
    }))
}

/// Builds the stream description from the metadata messages before the first frame.
fn describe(
    path: &Path,
    prefix: &StreamPrefix,
    depth_topic: &str,
    latest: &HashMap<String, Vec<u8>>,
) -> Result<RecordingInfo, RecordingError> {
    let err = |kind| RecordingError::new(path, kind);
    let bad = |topic: &str, detail: String| {
        err(ErrorKind::BadMessage {
            topic: topic.to_string(),
            detail,
        })
    };
    let need = |topic: String, what: &str| -> Result<(&Vec<u8>, String), RecordingError> {
        match latest.get(&topic) {
            Some(d) => Ok((d, topic)),
            None => Err(err(ErrorKind::MissingTopic {
                topic,
                detail: format!(
                    "needed for the depth stream's {what}; not recorded before its first frame"
                ),
            })),
        }
    };

    let (data, topic) = need(format!("{}/info/camera_info", prefix.path()), "intrinsics")?;
    let ci = msg::camera_info(Serialization::Ros1, data)
        .map_err(|e| bad(&topic, format!("not a sensor_msgs/CameraInfo: {e}")))?;
    let k = ci.k.map(msg::f64_maybe_f32);
    let intrinsics = intrinsics_from(ci.width, ci.height, k[0], k[4], k[2], k[5])
        .map_err(|e| bad(&topic, format!("unusable intrinsics: {e}")))?;

    let (data, topic) = need(prefix.depth_units_topic(), "depth units")?;
    let units = msg::float32(Serialization::Ros1, data)
        .map_err(|e| bad(&topic, format!("not a std_msgs/Float32: {e}")))?;
    let depth_unit_m = msg::f32_as_decimal(units);
    if !(depth_unit_m.is_finite() && depth_unit_m > 0.0) {
        return Err(bad(
            &topic,
            format!("depth units {depth_unit_m} m (expected > 0)"),
        ));
    }

    let stream_info = latest
        .get(&format!("{}/info", prefix.path()))
        .and_then(|d| msg::ros1_stream_info(d).ok());
    let file_version = latest
        .get("/file_version")
        .and_then(|d| msg::reader(Serialization::Ros1, d).ok()?.u32("data").ok());

    Ok(RecordingInfo {
        path: path.to_path_buf(),
        format: Format::Ros1Bag,
        stream: StreamProfile {
            topic: depth_topic.to_string(),
            width: intrinsics.width,
            height: intrinsics.height,
            encoding: stream_info
                .as_ref()
                .map(|(_, e)| e.clone())
                .unwrap_or_else(|| "mono16".into()),
            fps: stream_info
                .as_ref()
                .map(|(fps, _)| f64::from(*fps))
                .filter(|&f| f > 0.0),
        },
        intrinsics,
        distortion_model: ci.distortion_model,
        distortion_coeffs: ci.d,
        depth_unit_m,
        frame_count: None,
        duration_s: None,
        file_version,
        color: None,
    })
}
