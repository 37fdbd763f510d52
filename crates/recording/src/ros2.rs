//! The depth stream of a ROS 2 `.db3` written by librealsense (≥ 2.57).
//!
//! A SQLite 3 database with tables `topics(id, name, type, serialization_format, …)` and
//! `messages(id, topic_id, timestamp, data)`, each `data` a CDR-serialised message. librealsense
//! writes `/device_<d>/sensor_<s>/Depth_<n>/image/data/compressedDepth`
//! (`sensor_msgs/msg/CompressedImage`, `16UC1; compressedDepth png`) or `…/image/data`
//! (`sensor_msgs/msg/Image`), `…/image/metadata` (`std_msgs/msg/String`,
//! `Frame number=…;timestamp=<ms>;…`, at the image's message timestamp), `…/camera_info`
//! (`std_msgs/msg/String`, `width=…;fx=…;ppx=…`) and/or `…/image/camera_info`
//! (`sensor_msgs/msg/CameraInfo`), `…/info` (`encoding=Z16;fps=10`) and
//! `/device_<d>/sensor_<s>/option/Depth_Units/value` (`std_msgs/msg/String`, metres per unit).
//!
//! Colour (unless asked for none): `…/Color_<n>/image/data/compressed`
//! (`sensor_msgs/msg/CompressedImage`, `rgb8; png compressed bgr8`) or `…/Color_<n>/image/data`
//! (`sensor_msgs/msg/Image`) of the same device, its `…/image/metadata` timestamps, its
//! intrinsics (`…/Color_<n>/camera_info` string or `…/image/camera_info`), and the streams' poses
//! `…/<Stream>_<n>/tf/ref_<k>` (`rotation=…;translation=…`, reference → stream), paired with the
//! depth frames and aligned to them ([`crate::color`]).

use std::path::Path;

use exograsp_io::source::{ColorMode, Frame};
use rusqlite::{Connection, OpenFlags, OptionalExtension};

use crate::align::Extrinsics;
use crate::color::{stream_intrinsics, ColorStream};
use crate::error::{ErrorKind, RecordingError};
use crate::info::{intrinsics_from, Format, RecordingInfo, StreamProfile};
use crate::msg::{self, Serialization};
use crate::topics;

/// The magic header of every SQLite 3 database.
pub const MAGIC: &[u8] = b"SQLite format 3\0";

/// How depth images are stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Payload {
    Raw,
    CompressedDepth,
}

/// Reads the depth frames of a ROS 2 SQLite bag.
pub struct Db3Source {
    db: Connection,
    info: RecordingInfo,
    depth_topic_id: i64,
    metadata_topic_id: Option<i64>,
    payload: Payload,
    /// Row id of the last depth message returned.
    last_id: i64,
    /// Frames returned so far (frame numbers when the recording has no metadata).
    returned: u64,
    /// The file is shorter than its SQLite header says (cut while being copied or written).
    truncated: Option<String>,
    /// Length of the file, bytes.
    file_len: u64,
    finished: bool,
    /// The colour frames: (timestamp s, message row id, payload), by timestamp.
    color_index: Vec<(f64, i64)>,
    color_payload: Payload,
}

impl Db3Source {
    /// Opens `path` read-only and reads the depth stream's description, with its colour stream
    /// where it has one.
    pub fn open(path: &Path) -> Result<Self, RecordingError> {
        Self::open_with(path, ColorMode::Auto)
    }

    /// [`Db3Source::open`], reading colour as `color` says.
    pub fn open_with(path: &Path, color: ColorMode) -> Result<Self, RecordingError> {
        let err = |kind| RecordingError::new(path, kind);
        let sql = |e: rusqlite::Error| err(ErrorKind::Sqlite(e.to_string()));
        let (file_len, truncated) = check_length(path)?;
        let sql_or_truncated = |e: rusqlite::Error| match &truncated {
            Some(t) => err(ErrorKind::Truncated {
                offset: file_len,
                detail: format!("{t}; SQLite: {e}"),
            }),
            None => sql(e),
        };
        let db = Connection::open_with_flags(
            path,
            OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_NO_MUTEX,
        )
        .map_err(sql)?;
        let topics: Vec<(i64, String, String, String)> = db
            .prepare("SELECT id, name, type, serialization_format FROM topics ORDER BY id")
            .and_then(|mut s| {
                s.query_map([], |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?)))?
                    .collect()
            })
            .map_err(|e| {
                if truncated.is_some() {
                    sql_or_truncated(e)
                } else {
                    err(ErrorKind::Sqlite(format!(
                        "{e} (expected a ROS 2 bag with a `topics` table)"
                    )))
                }
            })?;
        let list = || {
            topics
                .iter()
                .map(|t| t.1.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        };
        let pairs = || topics.iter().map(|t| (t.1.as_str(), t.2.as_str()));
        let (prefix, depth_topic, payload) = if let Some((p, n)) =
            topics::find_depth_stream(pairs(), "image/data/compressedDepth", |t| {
                t == "sensor_msgs/msg/CompressedImage"
            }) {
            (p, n, Payload::CompressedDepth)
        } else if let Some((p, n)) =
            topics::find_depth_stream(pairs(), "image/data", |t| t == "sensor_msgs/msg/Image")
        {
            (p, n, Payload::Raw)
        } else {
            return Err(err(ErrorKind::MissingTopic {
                topic: "/device_<d>/sensor_<s>/Depth_<n>/image/data[/compressedDepth]".into(),
                detail: format!(
                    "no depth stream (sensor_msgs/msg/Image or CompressedImage); its topics are: {}",
                    list()
                ),
            }));
        };
        let topic_id = |name: &str| topics.iter().find(|t| t.1 == name).map(|t| t.0);
        let Some(depth_topic_id) = topic_id(&depth_topic) else {
            return Err(err(ErrorKind::MissingTopic {
                topic: depth_topic,
                detail: "listed but without an id".into(),
            }));
        };
        if let Some(t) = topics.iter().find(|t| t.0 == depth_topic_id) {
            if t.3 != "cdr" {
                return Err(err(ErrorKind::Unsupported(format!(
                    "topic `{}` is serialised as `{}` (expected cdr)",
                    t.1, t.3
                ))));
            }
        }
        let first_message = |id: i64| -> Result<Option<Vec<u8>>, RecordingError> {
            db.query_row(
                "SELECT data FROM messages WHERE topic_id = ?1 ORDER BY id LIMIT 1",
                [id],
                |r| r.get(0),
            )
            .optional()
            .map_err(sql_or_truncated)
        };
        let first_of = |name: &str| -> Result<Option<Vec<u8>>, RecordingError> {
            match topic_id(name) {
                Some(id) => first_message(id),
                None => Ok(None),
            }
        };
        let bad = |topic: &str, detail: String| {
            err(ErrorKind::BadMessage {
                topic: topic.to_string(),
                detail,
            })
        };
        let base = prefix.path();
        let metadata_topic = format!("{base}/image/metadata");
        let metadata_topic_id = topic_id(&metadata_topic);

        // Intrinsics: librealsense's per-stream `key=value` string, else a sensor_msgs CameraInfo.
        let kv_topic = format!("{base}/camera_info");
        let ci_topic = format!("{base}/image/camera_info");
        let (intrinsics, distortion_model, distortion_coeffs) = match stream_intrinsics_of(
            first_of(&kv_topic)?,
            &kv_topic,
            first_of(&ci_topic)?,
            &ci_topic,
        )
        .map_err(|(t, e)| bad(&t, e))?
        {
            Some(k) => k,
            None => {
                return Err(err(ErrorKind::MissingTopic {
                    topic: kv_topic,
                    detail: format!("needed for the intrinsics (nor is there `{ci_topic}`)"),
                }))
            }
        };

        // Depth units: the sensor option, else the first frame's metadata.
        let units_topic = prefix.depth_units_topic();
        let depth_unit_m = if let Some(d) = first_of(&units_topic)? {
            let text = msg::string(Serialization::Cdr, &d)
                .map_err(|e| bad(&units_topic, format!("not a std_msgs/msg/String: {e}")))?;
            parse_positive(text.trim()).ok_or_else(|| {
                bad(
                    &units_topic,
                    format!("depth units `{text}` (expected a number > 0)"),
                )
            })?
        } else if let Some(units) = first_of(&metadata_topic)?
            .and_then(|d| msg::string(Serialization::Cdr, &d).ok())
            .and_then(|t| msg::kv_lookup(&t, "depth_units").and_then(parse_positive))
        {
            units
        } else {
            return Err(err(ErrorKind::MissingTopic {
                topic: units_topic,
                detail:
                    "needed for the depth units (nor do the frames' metadata hold `depth_units`)"
                        .into(),
            }));
        };

        let stream_text = first_of(&format!("{base}/info"))?
            .and_then(|d| msg::string(Serialization::Cdr, &d).ok());
        let file_version = first_of("/file_version")?
            .and_then(|d| msg::reader(Serialization::Cdr, &d).ok()?.u32("data").ok());
        let frame_count: Option<u64> = db
            .query_row(
                "SELECT COUNT(*) FROM messages WHERE topic_id = ?1",
                [depth_topic_id],
                |r| r.get::<_, i64>(0),
            )
            .ok()
            .and_then(|n| u64::try_from(n).ok());
        let duration_s = metadata_topic_id.and_then(|id| {
            let ts = |order: &str| -> Option<f64> {
                let d: Vec<u8> = db
                    .query_row(
                        &format!(
                            "SELECT data FROM messages WHERE topic_id = ?1 ORDER BY id {order} LIMIT 1"
                        ),
                        [id],
                        |r| r.get(0),
                    )
                    .ok()?;
                let t = msg::string(Serialization::Cdr, &d).ok()?;
                msg::kv_lookup(&t, "timestamp")?.parse::<f64>().ok()
            };
            Some((ts("DESC")? - ts("ASC")?) / 1000.0)
        });

        let info = RecordingInfo {
            path: path.to_path_buf(),
            format: Format::Ros2Db3,
            stream: StreamProfile {
                topic: depth_topic,
                width: intrinsics.width,
                height: intrinsics.height,
                encoding: stream_text
                    .as_deref()
                    .and_then(|t| msg::kv_lookup(t, "encoding"))
                    .unwrap_or("Z16")
                    .to_string(),
                fps: stream_text
                    .as_deref()
                    .and_then(|t| msg::kv_lookup(t, "fps"))
                    .and_then(parse_positive),
            },
            intrinsics,
            distortion_model,
            distortion_coeffs,
            depth_unit_m,
            frame_count,
            duration_s,
            file_version,
            color: None,
        };
        let found = describe_color(&db, &topics, &prefix, &info, color).map_err(|e| match e {
            ColorLookup::Sql(e) => sql_or_truncated(e),
            ColorLookup::Missing { topic, detail } => {
                err(ErrorKind::MissingTopic { topic, detail })
            }
            ColorLookup::Bad { topic, detail } => err(ErrorKind::BadMessage { topic, detail }),
        })?;
        let (color_stream, color_index, color_payload) = match found {
            Some((s, index, payload)) => (Some(s), index, payload),
            None => (None, Vec::new(), Payload::Raw),
        };
        let mut info = info;
        info.color = color_stream;
        Ok(Self {
            db,
            info,
            depth_topic_id,
            metadata_topic_id,
            payload,
            last_id: i64::MIN,
            returned: 0,
            truncated,
            file_len,
            finished: false,
            color_index,
            color_payload,
        })
    }

    /// The recording's metadata.
    pub fn info(&self) -> &RecordingInfo {
        &self.info
    }

    fn error(&self, kind: ErrorKind) -> RecordingError {
        RecordingError::new(&self.info.path, kind)
    }

    fn sql_error(&self, e: rusqlite::Error) -> RecordingError {
        match &self.truncated {
            Some(t) => self.error(ErrorKind::Truncated {
                offset: self.file_len,
                detail: format!("{t}; SQLite: {e}"),
            }),
            None => self.error(ErrorKind::Sqlite(e.to_string())),
        }
    }

    /// The next depth frame, `Ok(None)` at the end; after an error, `Ok(None)`.
    pub fn next_frame(&mut self) -> Result<Option<Frame>, RecordingError> {
        if self.finished {
            return Ok(None);
        }
        let result = self.read_next();
        if !matches!(result, Ok(Some(_))) {
            self.finished = true;
        }
        result
    }

    fn read_next(&mut self) -> Result<Option<Frame>, RecordingError> {
        let row: Option<(i64, i64, Vec<u8>)> = self
            .db
            .prepare_cached(
                "SELECT id, timestamp, data FROM messages WHERE topic_id = ?1 AND id > ?2 \
                 ORDER BY id LIMIT 1",
            )
            .and_then(|mut s| {
                s.query_row([self.depth_topic_id, self.last_id], |r| {
                    Ok((r.get(0)?, r.get(1)?, r.get(2)?))
                })
                .optional()
            })
            .map_err(|e| self.sql_error(e))?;
        let Some((id, message_time, data)) = row else {
            // SQLite may not notice missing pages; a short file is still an error.
            return match &self.truncated {
                Some(t) => Err(self.error(ErrorKind::Truncated {
                    offset: self.file_len,
                    detail: format!("{t}; {} frames were readable", self.returned),
                })),
                None => Ok(None),
            };
        };
        self.last_id = id;
        let metadata = match self.metadata_topic_id {
            Some(meta) => self
                .db
                .prepare_cached(
                    "SELECT data FROM messages WHERE topic_id = ?1 AND timestamp = ?2 \
                     ORDER BY id LIMIT 1",
                )
                .and_then(|mut s| s.query_row([meta, message_time], |r| r.get(0)).optional())
                .map_err(|e| self.sql_error(e))?
                .and_then(|d: Vec<u8>| msg::string(Serialization::Cdr, &d).ok()),
            None => None,
        };
        let mut frame = self.decode(&data, metadata.as_deref())?;
        if self.info.color.is_some() {
            self.attach_color(&mut frame)?;
        }
        self.returned += 1;
        Ok(Some(frame))
    }

    /// Aligns the colour frame nearest in time to `frame` (within the stream's gap) to it.
    fn attach_color(&self, frame: &mut Frame) -> Result<(), RecordingError> {
        let Some(stream) = &self.info.color else {
            return Ok(());
        };
        let t = frame.timestamp_s;
        let gap = stream.max_gap_s(self.info.stream.fps);
        let at = self.color_index.partition_point(|(s, _)| *s < t);
        let around = at.saturating_sub(1)..(at + 1).min(self.color_index.len());
        let pick = crate::color::nearest(around.map(|i| (i, self.color_index[i].0)), t, gap);
        let bad = |detail: String| {
            self.error(ErrorKind::BadMessage {
                topic: stream.topic.clone(),
                detail,
            })
        };
        let required = stream.required(pick, frame.frame_number, t, self.info.stream.fps);
        let Some(i) = required.map_err(bad)? else {
            return Ok(());
        };
        let data: Vec<u8> = self
            .db
            .prepare_cached("SELECT data FROM messages WHERE id = ?1")
            .and_then(|mut s| s.query_row([self.color_index[i].1], |r| r.get(0)))
            .map_err(|e| self.sql_error(e))?;
        let which = |e: String| {
            bad(format!(
                "colour frame of depth frame {}: {e}",
                frame.frame_number
            ))
        };
        let (w, h, rgb) = match self.color_payload {
            Payload::Raw => {
                let img = msg::image(Serialization::Cdr, &data)
                    .map_err(|e| which(format!("not a sensor_msgs/msg/Image: {e}")))?;
                let rgb = msg::image_rgb(&img).map_err(|e| which(e.to_string()))?;
                (img.width, img.height, rgb)
            }
            Payload::CompressedDepth => {
                let img = msg::compressed_image(Serialization::Cdr, &data)
                    .map_err(|e| which(format!("not a sensor_msgs/msg/CompressedImage: {e}")))?;
                msg::compressed_rgb(&img).map_err(|e| which(e.to_string()))?
            }
        };
        frame.color = Some(stream.align(&frame.depth, w, h, &rgb).map_err(which)?);
        Ok(())
    }

    fn decode(&self, data: &[u8], metadata: Option<&str>) -> Result<Frame, RecordingError> {
        let topic = &self.info.stream.topic;
        let bad = |detail: String| {
            self.error(ErrorKind::BadMessage {
                topic: topic.clone(),
                detail,
            })
        };
        let frame_number = metadata
            .and_then(|t| msg::kv_lookup(t, "Frame number"))
            .and_then(|n| n.parse::<u64>().ok())
            .unwrap_or(self.returned);
        let meta_timestamp_s = metadata
            .and_then(|t| msg::kv_lookup(t, "timestamp"))
            .and_then(|ms| ms.parse::<f64>().ok())
            .filter(|ms| ms.is_finite())
            .map(|ms| ms / 1000.0);
        let (width, height, depth, stamp_s) = match self.payload {
            Payload::Raw => {
                let img = msg::image(Serialization::Cdr, data)
                    .map_err(|e| bad(format!("not a sensor_msgs/msg/Image: {e}")))?;
                let depth = msg::image_depth(&img)
                    .map_err(|e| bad(format!("frame {frame_number}: {e}")))?;
                (img.width, img.height, depth, img.header.stamp_s)
            }
            Payload::CompressedDepth => {
                let img = msg::compressed_image(Serialization::Cdr, data)
                    .map_err(|e| bad(format!("not a sensor_msgs/msg/CompressedImage: {e}")))?;
                let (w, h, depth) = msg::compressed_depth(&img)
                    .map_err(|e| bad(format!("frame {frame_number}: {e}")))?;
                (w, h, depth, img.header.stamp_s)
            }
        };
        self.info.frame(
            width,
            height,
            depth,
            frame_number,
            meta_timestamp_s.unwrap_or(stamp_s),
        )
    }
}

/// A stream's intrinsics, distortion model and coefficients.
type StreamCalibration = (exograsp_core::Intrinsics, String, Vec<f64>);

/// A stream's calibration from its first `key=value` camera info (`kv`, on topic `kv_topic`),
/// else its first `sensor_msgs/msg/CameraInfo` (`ci`); `None` when it has neither; an error
/// names the topic.
fn stream_intrinsics_of(
    kv: Option<Vec<u8>>,
    kv_topic: &str,
    ci: Option<Vec<u8>>,
    ci_topic: &str,
) -> Result<Option<StreamCalibration>, (String, String)> {
    if let Some(d) = kv {
        let text = msg::string(Serialization::Cdr, &d).map_err(|e| {
            (
                kv_topic.to_string(),
                format!("not a std_msgs/msg/String: {e}"),
            )
        })?;
        return parse_kv_intrinsics(&text)
            .map(Some)
            .map_err(|e| (kv_topic.to_string(), e));
    }
    let Some(d) = ci else {
        return Ok(None);
    };
    let bad = |e: String| (ci_topic.to_string(), e);
    let ci = msg::camera_info(Serialization::Cdr, &d)
        .map_err(|e| bad(format!("not a sensor_msgs/msg/CameraInfo: {e}")))?;
    let k = ci.k.map(msg::f64_maybe_f32);
    let intr = intrinsics_from(ci.width, ci.height, k[0], k[4], k[2], k[5])
        .map_err(|e| bad(format!("unusable intrinsics: {e}")))?;
    Ok(Some((intr, ci.distortion_model, ci.d)))
}

/// Why the colour stream could not be described.
enum ColorLookup {
    Sql(rusqlite::Error),
    Missing { topic: String, detail: String },
    Bad { topic: String, detail: String },
}

type ColorFound = Option<(ColorStream, Vec<(f64, i64)>, Payload)>;

/// The colour stream of the depth stream's device, with the timestamps of its frames (`None`
/// when colour is off, or absent and not required). `Payload::CompressedDepth` here means a
/// compressed (PNG / JPEG) colour image.
fn describe_color(
    db: &Connection,
    topics: &[(i64, String, String, String)],
    depth: &topics::StreamPrefix,
    info: &RecordingInfo,
    mode: ColorMode,
) -> Result<ColorFound, ColorLookup> {
    if !mode.wanted() {
        return Ok(None);
    }
    let pairs = || topics.iter().map(|t| (t.1.as_str(), t.2.as_str()));
    let found = topics::find_color_stream(pairs(), depth, "image/data/compressed", |t| {
        t == "sensor_msgs/msg/CompressedImage"
    })
    .map(|(p, n)| (p, n, Payload::CompressedDepth))
    .or_else(|| {
        topics::find_color_stream(pairs(), depth, "image/data", |t| {
            t == "sensor_msgs/msg/Image"
        })
        .map(|(p, n)| (p, n, Payload::Raw))
    });
    let Some((prefix, topic, payload)) = found else {
        return match mode {
            ColorMode::Require => Err(ColorLookup::Missing {
                topic: "/device_<d>/sensor_<s>/Color_<n>/image/data[/compressed]".into(),
                detail: "colour is required but the recording has no colour stream".into(),
            }),
            _ => Ok(None),
        };
    };
    let id_of = |name: &str| topics.iter().find(|t| t.1 == name).map(|t| t.0);
    let first = |name: &str| -> Result<Option<Vec<u8>>, ColorLookup> {
        let Some(id) = id_of(name) else {
            return Ok(None);
        };
        db.query_row(
            "SELECT data FROM messages WHERE topic_id = ?1 ORDER BY id LIMIT 1",
            [id],
            |r| r.get(0),
        )
        .optional()
        .map_err(ColorLookup::Sql)
    };
    let bad = |topic: &str, detail: String| ColorLookup::Bad {
        topic: topic.to_string(),
        detail,
    };
    let base = prefix.color_path();
    let kv_topic = format!("{base}/camera_info");
    let ci_topic = format!("{base}/image/camera_info");
    let Some((intr, model, coeffs)) =
        stream_intrinsics_of(first(&kv_topic)?, &kv_topic, first(&ci_topic)?, &ci_topic)
            .map_err(|(t, e)| bad(&t, e))?
    else {
        return Err(ColorLookup::Missing {
            topic: kv_topic,
            detail: format!(
                "needed for the colour stream's intrinsics (nor is there `{ci_topic}`)"
            ),
        });
    };
    let intrinsics = stream_intrinsics(&intr, &model, &coeffs).map_err(|e| bad(&kv_topic, e))?;
    let depth_intrinsics = stream_intrinsics(
        &info.intrinsics,
        &info.distortion_model,
        &info.distortion_coeffs,
    )
    .map_err(|e| bad(&info.stream.topic, e))?;
    // The poses, reference → stream, for one reference both streams name.
    let poses = |path: &str| -> Vec<(String, String)> {
        let head = format!("{path}/tf/");
        let mut v: Vec<(String, String)> = topics
            .iter()
            .filter_map(|t| Some((t.1.strip_prefix(&head)?.to_string(), t.1.clone())))
            .collect();
        v.sort();
        v
    };
    let pose = |topic: &str| -> Result<Extrinsics, ColorLookup> {
        let d = first(topic)?.ok_or_else(|| ColorLookup::Missing {
            topic: topic.to_string(),
            detail: "listed without a message".into(),
        })?;
        let text = msg::string(Serialization::Cdr, &d)
            .map_err(|e| bad(topic, format!("not a std_msgs/msg/String: {e}")))?;
        msg::kv_extrinsics(&text).map_err(|e| bad(topic, e))
    };
    let color_poses = poses(&base);
    let Some((reference, color_tf)) = color_poses.first() else {
        return Err(ColorLookup::Missing {
            topic: format!("{base}/tf/ref_<k>"),
            detail: "the colour stream has no extrinsics, so it cannot be aligned to depth \
                     (pass color=off to read depth alone)"
                .into(),
        });
    };
    let ref_to_color = pose(color_tf)?;
    let ref_to_depth = match poses(&depth.path()).iter().find(|(r, _)| r == reference) {
        Some((_, t)) => pose(t)?,
        None => Extrinsics::IDENTITY,
    };
    let stream_text =
        first(&format!("{base}/info"))?.and_then(|d| msg::string(Serialization::Cdr, &d).ok());
    let index = color_frame_times(db, id_of(&topic), id_of(&format!("{base}/image/metadata")))?;
    Ok(Some((
        ColorStream {
            topic,
            encoding: stream_text
                .as_deref()
                .and_then(|t| msg::kv_lookup(t, "encoding"))
                .unwrap_or("")
                .to_string(),
            fps: stream_text
                .as_deref()
                .and_then(|t| msg::kv_lookup(t, "fps"))
                .and_then(parse_positive),
            intrinsics,
            depth_intrinsics,
            depth_to_color: crate::color::depth_to_color(&ref_to_depth, &ref_to_color),
            mode,
        },
        index,
        payload,
    )))
}

/// (timestamp s, row id) of every colour frame, by timestamp: the metadata's `timestamp` (ms, on
/// the camera's clock, as the depth frames' times) at the image's message time, else the
/// message time itself.
fn color_frame_times(
    db: &Connection,
    image_topic: Option<i64>,
    metadata_topic: Option<i64>,
) -> Result<Vec<(f64, i64)>, ColorLookup> {
    let Some(image_topic) = image_topic else {
        return Ok(Vec::new());
    };
    let rows: Vec<(i64, i64)> = db
        .prepare("SELECT id, timestamp FROM messages WHERE topic_id = ?1 ORDER BY id")
        .and_then(|mut s| {
            s.query_map([image_topic], |r| Ok((r.get(0)?, r.get(1)?)))?
                .collect()
        })
        .map_err(ColorLookup::Sql)?;
    let mut meta: std::collections::HashMap<i64, f64> = std::collections::HashMap::new();
    if let Some(m) = metadata_topic {
        let texts: Vec<(i64, Vec<u8>)> = db
            .prepare("SELECT timestamp, data FROM messages WHERE topic_id = ?1")
            .and_then(|mut s| s.query_map([m], |r| Ok((r.get(0)?, r.get(1)?)))?.collect())
            .map_err(ColorLookup::Sql)?;
        for (t, d) in texts {
            if let Some(ms) = msg::string(Serialization::Cdr, &d)
                .ok()
                .and_then(|text| msg::kv_lookup(&text, "timestamp")?.parse::<f64>().ok())
                .filter(|ms| ms.is_finite())
            {
                meta.insert(t, ms / 1000.0);
            }
        }
    }
    let mut index: Vec<(f64, i64)> = rows
        .into_iter()
        .map(|(id, t)| (meta.get(&t).copied().unwrap_or(t as f64 / 1e9), id))
        .collect();
    index.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    Ok(index)
}

fn parse_positive(s: &str) -> Option<f64> {
    s.trim()
        .parse::<f64>()
        .ok()
        .filter(|v| v.is_finite() && *v > 0.0)
}

/// Parses librealsense's `width=640;height=480;fx=…;ppx=…;fy=…;ppy=…;model=…;coeffs=a,b,c,d,e`.
/// The values were `float`s printed with six decimals; they are rounded back to the `float` and
/// read as its shortest decimal.
fn parse_kv_intrinsics(
    text: &str,
) -> Result<(exograsp_core::Intrinsics, String, Vec<f64>), String> {
    let field = |key: &str| {
        msg::kv_lookup(text, key).ok_or_else(|| format!("camera info `{text}` has no `{key}`"))
    };
    let number = |key: &str| -> Result<f64, String> {
        let v = field(key)?;
        let x: f32 = v
            .parse()
            .map_err(|_| format!("camera info `{key}={v}` is not a number"))?;
        Ok(msg::f32_as_decimal(x))
    };
    let size = |key: &str| -> Result<u32, String> {
        let v = field(key)?;
        v.parse()
            .map_err(|_| format!("camera info `{key}={v}` is not a pixel count"))
    };
    let intr = intrinsics_from(
        size("width")?,
        size("height")?,
        number("fx")?,
        number("fy")?,
        number("ppx")?,
        number("ppy")?,
    )
    .map_err(|e| format!("unusable intrinsics: {e}"))?;
    let model = msg::kv_lookup(text, "model").unwrap_or("").to_string();
    let coeffs = msg::kv_lookup(text, "coeffs")
        .map(|c| {
            c.split(',')
                .filter_map(|x| x.trim().parse::<f64>().ok())
                .collect()
        })
        .unwrap_or_default();
    Ok((intr, model, coeffs))
}

/// Compares the file's length with the size its SQLite header states (page size × page count),
/// describing the shortfall if it is short.
fn check_length(path: &Path) -> Result<(u64, Option<String>), RecordingError> {
    use std::io::Read;
    let err = |e| RecordingError::new(path, ErrorKind::Io(e));
    let mut f = std::fs::File::open(path).map_err(err)?;
    let len = f.metadata().map_err(err)?.len();
    let mut header = [0u8; 100];
    if len < 100 {
        return Ok((
            len,
            Some(format!(
                "the file is {len} bytes, shorter than a SQLite header"
            )),
        ));
    }
    f.read_exact(&mut header).map_err(err)?;
    let page_size = match u16::from_be_bytes([header[16], header[17]]) {
        1 => 65536u64,
        n => u64::from(n),
    };
    let pages = u64::from(u32::from_be_bytes([
        header[28], header[29], header[30], header[31],
    ]));
    let expected = page_size * pages;
    let short = (expected > len)
        .then(|| format!("the file has {len} of the {expected} bytes its SQLite header states"));
    Ok((len, short))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn librealsense_camera_info_strings() {
        let (k, model, coeffs) = parse_kv_intrinsics(
            "width=640;height=480;fx=612.937012;ppx=322.549011;fy=613.172974;ppy=248.158005;\
             model=Brown Conrady;coeffs=0,0,0,0,0",
        )
        .unwrap();
        assert_eq!((k.width, k.height), (640, 480));
        assert_eq!(
            (k.fx, k.fy, k.cx, k.cy),
            (612.937, 613.173, 322.549, 248.158)
        );
        assert_eq!(model, "Brown Conrady");
        assert_eq!(coeffs, vec![0.0; 5]);
        assert!(parse_kv_intrinsics("width=640;height=480;fx=1").is_err());
        assert!(parse_kv_intrinsics("width=0;height=480;fx=1;fy=1;ppx=1;ppy=1").is_err());
    }
}
