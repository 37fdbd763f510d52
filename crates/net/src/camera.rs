//! The camera node's publisher and the host's subscriber (`--source zenoh[:KEYEXPR]`).
//!
//! The publisher puts every frame on `KEYEXPR` ([`crate::codec`] message) and, for ROS 2, on
//! `<namespace>/camera/depth/image_raw` (`sensor_msgs/msg/Image`, `16UC1`) and
//! `<namespace>/camera/depth/camera_info`, each sample with rmw_zenoh's attachment; it holds a
//! liveliness token `KEYEXPR/alive/<zid>` and the ROS graph's tokens.
//!
//! The subscriber is a [`CameraBackend`], so the host reads it through the live source's
//! supervisor ([`exograsp_recording::live::supervisor::LiveSource`]): the newest frame wins (a
//! frame not taken before the next arrives is overwritten and counted), duplicates are dropped,
//! gaps in the frame numbers counted, frame timeouts and a camera node that goes away (its
//! token disappears) are recoverable errors the run loop's supervisor sees, and the stream is
//! picked up again when the node comes back.

use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

use exograsp_io::source::Frame;
use exograsp_recording::live::supervisor::{CameraBackend, CameraError, RawFrame, StreamInfo};
use zenoh::sample::SampleKind;
use zenoh::Wait;

use crate::cdr::{CameraInfoMsg, DepthImageMsg, Header, Time};
use crate::codec::{decode_end, decode_frame, encode_end, encode_frame, Codec};
use crate::now_unix_ns;
use crate::ros2::{self, Attachment, Endpoint, EntityKind, NodeIdentity, Qos, RosType};
use crate::session::NetConfig;

/// The liveliness key of a node on `key`: `key/alive/<zid>`.
pub fn alive_key(key: &str, zid: &str) -> String {
    format!("{key}/alive/{zid}")
}

/// A ROS 2 publisher: its key, GID, sequence and token.
pub struct RosPublisher {
    publisher: zenoh::pubsub::Publisher<'static>,
    gid: [u8; 16],
    seq: i64,
    _token: zenoh::liveliness::LivelinessToken,
}

impl RosPublisher {
    fn declare(
        session: &zenoh::Session,
        node: &NodeIdentity,
        entity_id: u32,
        topic: &str,
        ty: &RosType,
    ) -> anyhow::Result<Self> {
        let key = ros2::topic_key(node.domain, topic, ty);
        let endpoint = Endpoint {
            entity_id,
            kind: EntityKind::Publisher,
            topic,
            ty,
            qos: Qos::default(),
        };
        let token_key = node.entity_token(&endpoint);
        let publisher = session
            .declare_publisher(key.clone())
            .wait()
            .map_err(|e| anyhow::anyhow!("declaring the ROS 2 publisher {key}: {e}"))?;
        let token = session
            .liveliness()
            .declare_token(token_key.clone())
            .wait()
            .map_err(|e| anyhow::anyhow!("declaring the ROS 2 token {token_key}: {e}"))?;
        Ok(Self {
            publisher,
            gid: node.entity_gid(&endpoint),
            seq: 0,
            _token: token,
        })
    }

    /// Publishes a CDR payload with rmw_zenoh's attachment.
    pub fn put(&mut self, payload: Vec<u8>) -> anyhow::Result<()> {
        self.seq += 1;
        let a = Attachment {
            sequence_number: self.seq,
            source_timestamp_ns: now_unix_ns(),
            source_gid: self.gid,
        };
        self.publisher
            .put(payload)
            .attachment(a.encode().to_vec())
            .wait()
            .map_err(|e| anyhow::anyhow!("publishing on {}: {e}", self.publisher.key_expr()))
    }
}

/// The ROS 2 side of a node: its identity and node token.
pub struct RosNode {
    /// Who the node is.
    pub identity: NodeIdentity,
    next_entity: u32,
    _token: zenoh::liveliness::LivelinessToken,
}

impl RosNode {
    /// Declares node `name` in `config`'s domain and namespace.
    pub fn declare(
        session: &zenoh::Session,
        config: &NetConfig,
        name: &str,
    ) -> anyhow::Result<Self> {
        ros2::check_node_name(name)?;
        let identity = NodeIdentity {
            domain: config.domain,
            zid: session.zid().to_string(),
            node_id: 0,
            namespace: config.namespace.clone(),
            name: name.to_string(),
        };
        let token = session
            .liveliness()
            .declare_token(identity.node_token())
            .wait()
            .map_err(|e| anyhow::anyhow!("declaring the ROS 2 node token: {e}"))?;
        Ok(Self {
            identity,
            next_entity: 1,
            _token: token,
        })
    }

    /// Declares a publisher of `ty` on `<namespace>/<relative>`, with its token.
    pub fn publisher(
        &mut self,
        session: &zenoh::Session,
        relative: &str,
        ty: &RosType,
    ) -> anyhow::Result<RosPublisher> {
        let topic = ros2::qualify(&self.identity.namespace, relative);
        ros2::check_name(&topic, "topic")?;
        let id = self.next_entity;
        self.next_entity += 1;
        RosPublisher::declare(session, &self.identity, id, &topic, ty)
    }
}

/// The ROS 2 topics of the camera node, relative to the namespace.
pub const ROS_IMAGE_TOPIC: &str = "camera/depth/image_raw";
/// The camera info topic.
pub const ROS_CAMERA_INFO_TOPIC: &str = "camera/depth/camera_info";
/// The `frame_id` of the depth images (the camera's optical frame).
pub const DEPTH_FRAME_ID: &str = "exograsp_depth_optical_frame";

/// What publishing one frame cost.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PublishCost {
    /// Bytes of the frame message.
    pub bytes: usize,
    /// CPU time of compressing it (wall time on the publishing thread), s.
    pub encode_s: f64,
    /// Wall time of all puts (own message and ROS 2), s.
    pub put_s: f64,
}

/// The camera node's publishers.
pub struct CameraPublisher {
    session: zenoh::Session,
    frames: zenoh::pubsub::Publisher<'static>,
    codec: Codec,
    nominal_fps: f64,
    ros: Option<(RosNode, RosPublisher, RosPublisher)>,
    _alive: zenoh::liveliness::LivelinessToken,
}

impl CameraPublisher {
    /// Opens the session and declares the publishers and tokens.
    pub fn open(
        config: &NetConfig,
        key: &str,
        codec: Codec,
        nominal_fps: f64,
    ) -> anyhow::Result<Self> {
        crate::session::check_key(key)?;
        let session = config.open()?;
        let frames = session
            .declare_publisher(key.to_string())
            .congestion_control(zenoh::qos::CongestionControl::Drop)
            .wait()
            .map_err(|e| anyhow::anyhow!("declaring the publisher {key}: {e}"))?;
        let alive = session
            .liveliness()
            .declare_token(alive_key(key, &session.zid().to_string()))
            .wait()
            .map_err(|e| anyhow::anyhow!("declaring the camera's liveliness token: {e}"))?;
        let ros = if config.ros {
            let mut node = RosNode::declare(&session, config, "exograsp_camera")?;
            let image = node.publisher(&session, ROS_IMAGE_TOPIC, &ros2::IMAGE)?;
            let info = node.publisher(&session, ROS_CAMERA_INFO_TOPIC, &ros2::CAMERA_INFO)?;
            Some((node, image, info))
        } else {
            None
        };
        Ok(Self {
            session,
            frames,
            codec,
            nominal_fps,
            ros,
            _alive: alive,
        })
    }

    /// Waits up to `timeout` until a subscriber matches the frames or the ROS 2 image topic;
    /// whether one did.
    pub fn wait_for_subscriber(&self, timeout: Duration) -> anyhow::Result<bool> {
        let start = Instant::now();
        loop {
            let mut matching = self
                .frames
                .matching_status()
                .wait()
                .map_err(|e| anyhow::anyhow!("matching status: {e}"))?
                .matching();
            if let Some((_, image, _)) = &self.ros {
                matching |= image
                    .publisher
                    .matching_status()
                    .wait()
                    .map_err(|e| anyhow::anyhow!("matching status: {e}"))?
                    .matching();
            }
            if matching {
                return Ok(true);
            }
            if start.elapsed() >= timeout {
                return Ok(false);
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    /// Tells the hosts that the stream has ended after `frames` frames.
    pub fn end(&self, frames: u64) -> anyhow::Result<()> {
        self.frames
            .put(encode_end(frames))
            .wait()
            .map_err(|e| anyhow::anyhow!("publishing the end of the stream: {e}"))
    }

    /// The session's id.
    pub fn zid(&self) -> String {
        self.session.zid().to_string()
    }

    /// Publishes one frame on every topic.
    pub fn publish(&mut self, frame: &Frame) -> anyhow::Result<PublishCost> {
        let t0 = Instant::now();
        let msg = encode_frame(frame, self.codec, self.nominal_fps)?;
        let encode_s = t0.elapsed().as_secs_f64();
        let bytes = msg.len();
        let t1 = Instant::now();
        self.frames
            .put(msg)
            .attachment(now_unix_ns().to_le_bytes().to_vec())
            .wait()
            .map_err(|e| anyhow::anyhow!("publishing frame {}: {e}", frame.frame_number))?;
        if let Some((_, image, info)) = &mut self.ros {
            let header = Header {
                stamp: Time::from_s(frame.timestamp_s),
                frame_id: DEPTH_FRAME_ID.into(),
            };
            let d = &frame.depth;
            image.put(DepthImageMsg::encode_parts(
                &header, d.width, d.height, &d.data,
            ))?;
            let i = &frame.intrinsics;
            info.put(
                CameraInfoMsg::pinhole(header, i.width, i.height, i.fx, i.fy, i.cx, i.cy).encode(),
            )?;
        }
        Ok(PublishCost {
            bytes,
            encode_s,
            put_s: t1.elapsed().as_secs_f64(),
        })
    }
}

/// The newest frame message received, and what the subscriber counted.
#[derive(Default)]
struct Inbox {
    newest: Option<(Vec<u8>, i64)>,
    received: u64,
    overwritten: u64,
    cameras: std::collections::BTreeSet<String>,
    camera_left: bool,
    /// The camera node said its stream has ended.
    ended: bool,
}

struct Shared {
    inbox: Mutex<Inbox>,
    ready: Condvar,
}

impl Shared {
    fn lock(&self) -> std::sync::MutexGuard<'_, Inbox> {
        self.inbox.lock().unwrap_or_else(|e| e.into_inner())
    }
}

/// Publication times (ns since the Unix epoch, from the camera node's attachment) of the last
/// frames this process received, by frame number — for the frame → glove-node command latency.
static PUBLISHED: Mutex<std::collections::VecDeque<(u64, i64)>> =
    Mutex::new(std::collections::VecDeque::new());

/// How many publication times [`published_ns_of`] remembers.
const PUBLISHED_KEPT: usize = 256;

fn remember_published(frame_number: u64, ns: i64) {
    let mut p = PUBLISHED.lock().unwrap_or_else(|e| e.into_inner());
    if p.len() == PUBLISHED_KEPT {
        p.pop_front();
    }
    p.push_back((frame_number, ns));
}

/// When the camera node published frame `frame_number` (one of the last 256 received), ns
/// since the Unix epoch.
pub fn published_ns_of(frame_number: u64) -> Option<i64> {
    let p = PUBLISHED.lock().unwrap_or_else(|e| e.into_inner());
    p.iter()
        .rev()
        .find(|(n, _)| *n == frame_number)
        .map(|(_, ns)| *ns)
}

/// The host's side: frames from a camera node as a [`CameraBackend`].
pub struct ZenohCamera {
    session: zenoh::Session,
    key: String,
    config: NetConfig,
    shared: Arc<Shared>,
    subscribers: Option<(zenoh::pubsub::Subscriber<()>, zenoh::pubsub::Subscriber<()>)>,
    opened_once: bool,
    nominal_fps: f64,
    /// A frame read by `open` (for the stream's intrinsics), handed on first.
    pending: Option<RawFrame>,
}

impl ZenohCamera {
    /// Opens the session (nothing is subscribed until [`CameraBackend::open`]).
    pub fn new(key: &str, config: NetConfig) -> anyhow::Result<Self> {
        let session = config.open()?;
        Ok(Self {
            session,
            key: key.to_string(),
            config,
            shared: Arc::new(Shared {
                inbox: Mutex::new(Inbox::default()),
                ready: Condvar::new(),
            }),
            subscribers: None,
            opened_once: false,
            nominal_fps: 0.0,
            pending: None,
        })
    }

    /// Frames received and frames overwritten before they were taken.
    pub fn counts(&self) -> (u64, u64) {
        let i = self.shared.lock();
        (i.received, i.overwritten)
    }

    fn subscribe(&mut self) -> Result<(), CameraError> {
        if self.subscribers.is_some() {
            return Ok(());
        }
        let sh = Arc::clone(&self.shared);
        let frames = self
            .session
            .declare_subscriber(self.key.clone())
            .callback(move |sample| {
                let published = sample
                    .attachment()
                    .and_then(|a| <[u8; 8]>::try_from(a.to_bytes().as_ref()).ok())
                    .map_or(0, i64::from_le_bytes);
                let bytes = sample.payload().to_bytes().into_owned();
                let mut i = sh.lock();
                if decode_end(&bytes).is_some() {
                    // After the last frame, not instead of it.
                    i.ended = true;
                } else {
                    i.received += 1;
                    i.ended = false;
                    if i.newest.replace((bytes, published)).is_some() {
                        i.overwritten += 1;
                    }
                }
                drop(i);
                sh.ready.notify_all();
            })
            .wait()
            .map_err(|e| CameraError::Fatal(format!("subscribing to {}: {e}", self.key)))?;
        let sh = Arc::clone(&self.shared);
        let alive = self
            .session
            .liveliness()
            .declare_subscriber(format!("{}/alive/*", self.key))
            .history(true)
            .callback(move |sample| {
                let who = sample.key_expr().as_str().to_string();
                let mut i = sh.lock();
                match sample.kind() {
                    SampleKind::Put => {
                        i.cameras.insert(who);
                    }
                    SampleKind::Delete => {
                        i.cameras.remove(&who);
                        i.camera_left = i.cameras.is_empty();
                    }
                }
                drop(i);
                sh.ready.notify_all();
            })
            .wait()
            .map_err(|e| {
                CameraError::Fatal(format!("watching the camera node's liveliness: {e}"))
            })?;
        self.subscribers = Some((frames, alive));
        Ok(())
    }

    /// Waits up to `timeout` for a frame message newer than the last taken.
    fn take(&mut self, timeout: Duration) -> Result<RawFrame, CameraError> {
        let deadline = Instant::now() + timeout;
        let mut i = self.shared.lock();
        loop {
            if let Some((bytes, published)) = i.newest.take() {
                drop(i);
                let d = decode_frame(&bytes, &format!("zenoh:{}", self.key)).map_err(|e| {
                    CameraError::Disconnected(format!("a broken frame message: {e}"))
                })?;
                self.nominal_fps = d.nominal_fps;
                let f = d.frame;
                remember_published(f.frame_number, published);
                return Ok(RawFrame {
                    width: f.depth.width,
                    height: f.depth.height,
                    data: f.depth.data,
                    depth_unit_m: f.depth.depth_unit_m,
                    intrinsics: f.intrinsics,
                    frame_number: f.frame_number,
                    timestamp_ms: f.timestamp_s * 1000.0,
                });
            }
            if i.ended {
                return Err(CameraError::EndOfStream);
            }
            if i.camera_left {
                i.camera_left = false;
                return Err(CameraError::Disconnected(format!(
                    "the camera node publishing `{}` went away (its liveliness token ended)",
                    self.key
                )));
            }
            let now = Instant::now();
            if now >= deadline {
                return Err(CameraError::Timeout);
            }
            i = match self.shared.ready.wait_timeout(i, deadline - now) {
                Ok((g, _)) => g,
                Err(e) => e.into_inner().0,
            };
        }
    }
}

impl Drop for ZenohCamera {
    /// What the network delivered, on stderr (the loop's own counters cover what it took).
    fn drop(&mut self) {
        let (received, overwritten) = self.counts();
        eprintln!(
            "zenoh:{}: {received} frame messages received, {overwritten} overwritten by a newer \
             one before they were taken",
            self.key
        );
    }
}

impl CameraBackend for ZenohCamera {
    fn open(&mut self) -> Result<StreamInfo, CameraError> {
        self.subscribe()?;
        // The first open waits the peer timeout for a frame; reopens after a loss look briefly
        // (the supervisor retries with its backoff).
        let wait = if self.opened_once {
            Duration::from_millis(200)
        } else {
            self.config.peer_timeout()
        };
        let first = self.take(wait).map_err(|e| match e {
            CameraError::Timeout => CameraError::NotFound(format!(
                "no frame on `{}` within {} ms ({}): is `exograsp node camera` running and \
                 reachable there?",
                self.key,
                wait.as_millis(),
                self.config.describe()
            )),
            other => other,
        })?;
        self.opened_once = true;
        let info = StreamInfo {
            serial: self.key.clone(),
            name: "exograsp camera node".into(),
            fps: self.nominal_fps,
            intrinsics: first.intrinsics,
            depth_unit_m: first.depth_unit_m,
        };
        self.pending = Some(first);
        Ok(info)
    }

    fn wait_frame(&mut self, timeout: Duration) -> Result<RawFrame, CameraError> {
        if let Some(f) = self.pending.take() {
            return Ok(f);
        }
        self.take(timeout)
    }

    fn close(&mut self) {
        self.pending = None;
    }

    fn hardware_reset(&mut self) -> Result<(), CameraError> {
        Err(CameraError::Fatal(
            "a camera node cannot be reset from the host".into(),
        ))
    }

    fn origin(&self) -> String {
        format!("zenoh:{}", self.key)
    }
}
