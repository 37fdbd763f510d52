//! ROS 2 over Zenoh as `rmw_zenoh_cpp` lays it out (its `docs/design.md` and
//! `liveliness_utils.cpp`, the Jazzy / Kilted / Rolling layout, rmw_zenoh 0.2 – 0.6): so a ROS 2
//! system running `rmw_zenoh_cpp` lists, echoes and records exograsp's topics without exograsp
//! linking ROS.
//!
//! - Data: key `<domain>/<topic without leading or trailing />/<DDS type name>/<type hash>`,
//!   e.g. `0/exograsp/camera/depth/image_raw/sensor_msgs::msg::dds_::Image_/RIHS01_d31d…`;
//!   the payload is the CDR message ([`crate::cdr`]).
//! - Attachment of every sample: `int64` sequence number, `int64` source timestamp (ns since the
//!   Unix epoch), the 16-byte publisher GID, in Zenoh's serialisation (little-endian integers,
//!   the array as a LEB128 length and its bytes: 33 bytes).
//! - Discovery: liveliness tokens
//!   `@ros2_lv/<domain>/<zid>/<node id>/<entity id>/<NN|MP|MS|SS|SC>/<enclave>/<namespace>/<node>`
//!   and, for publishers and subscriptions, `/<topic>/<type>/<type hash>/<QoS>`, every name
//!   with `/` replaced by `%`.
//!
//! The type hashes are ROS 2 Jazzy's (`RIHS01_` + the SHA-256 of the type description, as
//! `rosidl` generates them into `share/<package>/msg/<Type>.json`).

/// A ROS 2 message type exograsp publishes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RosType {
    /// `package/msg/Name`.
    pub name: &'static str,
    /// The DDS-mangled name rmw_zenoh puts in keys: `package::msg::dds_::Name_`.
    pub dds_name: &'static str,
    /// The type hash, `RIHS01_<sha256 hex>`.
    pub hash: &'static str,
}

/// `sensor_msgs/msg/Image`.
pub const IMAGE: RosType = RosType {
    name: "sensor_msgs/msg/Image",
    dds_name: "sensor_msgs::msg::dds_::Image_",
    hash: "RIHS01_d31d41a9a4c4bc8eae9be757b0beed306564f7526c88ea6a4588fb9582527d47",
};

/// `sensor_msgs/msg/CameraInfo`.
pub const CAMERA_INFO: RosType = RosType {
    name: "sensor_msgs/msg/CameraInfo",
    dds_name: "sensor_msgs::msg::dds_::CameraInfo_",
    hash: "RIHS01_b3dfd68ff46c9d56c80fd3bd4ed22c7a4ddce8c8348f2f59c299e73118e7e275",
};

/// `sensor_msgs/msg/JointState`.
pub const JOINT_STATE: RosType = RosType {
    name: "sensor_msgs/msg/JointState",
    dds_name: "sensor_msgs::msg::dds_::JointState_",
    hash: "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e",
};

/// The largest ROS 2 domain id rmw_zenoh accepts (`RMW_DEFAULT_DOMAIN_ID` range of rcl, 0..=232).
pub const MAX_DOMAIN_ID: u32 = 232;

/// A ROS name (topic, namespace, node) that rmw_zenoh could not use; the message says why.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("ROS 2 name `{name}`: {message}")]
pub struct NameError {
    /// The name.
    pub name: String,
    /// What was wrong.
    pub message: String,
}

/// Checks a ROS 2 namespace or topic name: `/`-separated tokens of `[A-Za-z0-9_]`, not starting
/// with a digit, no empty token; a namespace may be `/` alone.
pub fn check_name(name: &str, what: &str) -> Result<(), NameError> {
    let bad = |message: String| NameError {
        name: name.to_string(),
        message,
    };
    if name == "/" && what == "namespace" {
        return Ok(());
    }
    let rest = name
        .strip_prefix('/')
        .ok_or_else(|| bad(format!("a {what} is absolute: it starts with `/`")))?;
    for token in rest.split('/') {
        if token.is_empty() {
            return Err(bad(format!(
                "a {what} has no empty part (`//` or a trailing `/`)"
            )));
        }
        if token.starts_with(|c: char| c.is_ascii_digit()) {
            return Err(bad(format!(
                "`{token}`: a part does not start with a digit"
            )));
        }
        if let Some(c) = token
            .chars()
            .find(|c| !(c.is_ascii_alphanumeric() || *c == '_'))
        {
            return Err(bad(format!(
                "`{c}`: a part has letters, digits and `_` only"
            )));
        }
    }
    Ok(())
}

/// Checks a ROS 2 node name: `[A-Za-z_][A-Za-z0-9_]*`.
pub fn check_node_name(name: &str) -> Result<(), NameError> {
    let ok = name.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_')
        && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
    if ok {
        Ok(())
    } else {
        Err(NameError {
            name: name.to_string(),
            message: "a node name is a letter or `_`, then letters, digits and `_`".into(),
        })
    }
}

/// The fully qualified topic `namespace` + `/` + `relative`, e.g. `/exograsp` and
/// `camera/depth/image_raw` → `/exograsp/camera/depth/image_raw`.
pub fn qualify(namespace: &str, relative: &str) -> String {
    let ns = namespace.trim_end_matches('/');
    format!("{ns}/{}", relative.trim_start_matches('/'))
}

/// rmw_zenoh's name mangling in liveliness tokens: every `/` becomes `%`.
pub fn mangle(name: &str) -> String {
    name.replace('/', "%")
}

/// The data key of `topic` (fully qualified) of type `ty` in `domain`.
pub fn topic_key(domain: u32, topic: &str, ty: &RosType) -> String {
    format!(
        "{domain}/{}/{}/{}",
        topic.trim_matches('/'),
        ty.dds_name,
        ty.hash
    )
}

/// QoS of a topic in the form rmw_zenoh writes into tokens: each field left empty when it is
/// the default (reliable, volatile, keep last 10, no deadline / lifespan, automatic liveliness).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Qos {
    /// Best effort instead of reliable.
    pub best_effort: bool,
    /// History depth, `None` for the default (10).
    pub depth: Option<u32>,
}

impl Qos {
    /// `<reliability>:<durability>:<history>,<depth>:<deadline s>,<ns>:<lifespan s>,<ns>:<liveliness>,<s>,<ns>`.
    pub fn token(&self) -> String {
        // rmw_qos_reliability_policy_e: 2 = best effort.
        let reliability = if self.best_effort { "2" } else { "" };
        let depth = self.depth.map(|d| d.to_string()).unwrap_or_default();
        format!("{reliability}::,{depth}:,:,:,,")
    }
}

/// What an entity is, as its token says.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EntityKind {
    /// `NN`.
    Node,
    /// `MP`.
    Publisher,
    /// `MS`.
    Subscription,
}

impl EntityKind {
    fn code(self) -> &'static str {
        match self {
            EntityKind::Node => "NN",
            EntityKind::Publisher => "MP",
            EntityKind::Subscription => "MS",
        }
    }
}

/// A ROS 2 node as the graph sees it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeIdentity {
    /// Domain id.
    pub domain: u32,
    /// The Zenoh session id, hex.
    pub zid: String,
    /// The node's id within its session.
    pub node_id: u32,
    /// Namespace, `/` or `/a/b`.
    pub namespace: String,
    /// Node name.
    pub name: String,
}

impl NodeIdentity {
    fn prefix(&self, entity_id: u32, kind: EntityKind) -> String {
        format!(
            "@ros2_lv/{}/{}/{}/{}/{}/%/{}/{}",
            self.domain,
            self.zid,
            self.node_id,
            entity_id,
            kind.code(),
            mangle(&self.namespace),
            mangle(&self.name)
        )
    }

    /// The node's own token (its entity id is its node id).
    pub fn node_token(&self) -> String {
        self.prefix(self.node_id, EntityKind::Node)
    }

    /// The token of a publisher or subscription `entity_id` of this node on `topic`.
    pub fn entity_token(
        &self,
        entity_id: u32,
        kind: EntityKind,
        topic: &str,
        ty: &RosType,
        qos: Qos,
    ) -> String {
        format!(
            "{}/{}/{}/{}/{}",
            self.prefix(entity_id, kind),
            mangle(topic),
            ty.dds_name,
            ty.hash,
            qos.token()
        )
    }
}

/// A publisher's 16-byte GID: derived from its liveliness token (rmw_zenoh hashes the token
/// with XXH3-128; exograsp uses FNV-1a 128, which gives a different but equally stable and
/// distinct id — subscribers only compare GIDs).
pub fn gid_of(token: &str) -> [u8; 16] {
    const OFFSET: u128 = 0x6c62272e07bb014262b821756295c58d;
    const PRIME: u128 = 0x0000000001000000000000000000013B;
    let mut h = OFFSET;
    for b in token.bytes() {
        h ^= u128::from(b);
        h = h.wrapping_mul(PRIME);
    }
    h.to_le_bytes()
}

/// The attachment of a sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Attachment {
    /// The publisher's sequence number, from 1.
    pub sequence_number: i64,
    /// Publication time, ns since the Unix epoch.
    pub source_timestamp_ns: i64,
    /// The publisher's GID.
    pub source_gid: [u8; 16],
}

/// Length of an encoded [`Attachment`].
pub const ATTACHMENT_LEN: usize = 8 + 8 + 1 + 16;

impl Attachment {
    /// Zenoh serialisation: `i64` LE, `i64` LE, LEB128 length 16, the 16 bytes.
    pub fn encode(&self) -> [u8; ATTACHMENT_LEN] {
        let mut b = [0u8; ATTACHMENT_LEN];
        b[..8].copy_from_slice(&self.sequence_number.to_le_bytes());
        b[8..16].copy_from_slice(&self.source_timestamp_ns.to_le_bytes());
        b[16] = 16;
        b[17..].copy_from_slice(&self.source_gid);
        b
    }

    /// Decodes an attachment; anything but the 33-byte layout is an error.
    pub fn decode(b: &[u8]) -> Result<Attachment, String> {
        if b.len() != ATTACHMENT_LEN || b[16] != 16 {
            return Err(format!(
                "rmw_zenoh attachment: expected {ATTACHMENT_LEN} bytes (i64, i64, 16-byte GID \
                 with its length 16), got {} bytes",
                b.len()
            ));
        }
        let i = |r: std::ops::Range<usize>| {
            let mut a = [0u8; 8];
            a.copy_from_slice(&b[r]);
            i64::from_le_bytes(a)
        };
        let mut gid = [0u8; 16];
        gid.copy_from_slice(&b[17..]);
        Ok(Attachment {
            sequence_number: i(0..8),
            source_timestamp_ns: i(8..16),
            source_gid: gid,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn node() -> NodeIdentity {
        NodeIdentity {
            domain: 0,
            zid: "aac3178e146ba6f1fc6e6a4085e77f21".into(),
            node_id: 0,
            namespace: "/exograsp".into(),
            name: "camera".into(),
        }
    }

    #[test]
    fn keys_follow_rmw_zenoh() {
        assert_eq!(
            topic_key(0, "/exograsp/camera/depth/image_raw", &IMAGE),
            "0/exograsp/camera/depth/image_raw/sensor_msgs::msg::dds_::Image_/\
             RIHS01_d31d41a9a4c4bc8eae9be757b0beed306564f7526c88ea6a4588fb9582527d47"
        );
        assert_eq!(qualify("/", "depth"), "/depth");
        assert_eq!(
            qualify("/exograsp/", "/camera/info"),
            "/exograsp/camera/info"
        );
    }

    #[test]
    fn tokens_follow_rmw_zenoh() {
        let n = node();
        assert_eq!(
            n.node_token(),
            "@ros2_lv/0/aac3178e146ba6f1fc6e6a4085e77f21/0/0/NN/%/%exograsp/camera"
        );
        assert_eq!(
            n.entity_token(
                3,
                EntityKind::Publisher,
                "/exograsp/camera/depth/image_raw",
                &IMAGE,
                Qos::default()
            ),
            "@ros2_lv/0/aac3178e146ba6f1fc6e6a4085e77f21/0/3/MP/%/%exograsp/camera/\
             %exograsp%camera%depth%image_raw/sensor_msgs::msg::dds_::Image_/\
             RIHS01_d31d41a9a4c4bc8eae9be757b0beed306564f7526c88ea6a4588fb9582527d47/::,:,:,:,,"
        );
        let root = NodeIdentity {
            namespace: "/".into(),
            ..node()
        };
        assert!(root.node_token().ends_with("/NN/%/%/camera"));
        assert_eq!(
            Qos {
                best_effort: true,
                depth: Some(5)
            }
            .token(),
            "2::,5:,:,:,,"
        );
    }

    #[test]
    fn names_are_checked() {
        assert!(check_name("/exograsp", "namespace").is_ok());
        assert!(check_name("/", "namespace").is_ok());
        assert!(check_name("exograsp", "namespace")
            .unwrap_err()
            .to_string()
            .contains("absolute"));
        assert!(check_name("/a//b", "topic").is_err());
        assert!(check_name("/a/1b", "topic").is_err());
        assert!(check_name("/a-b", "topic")
            .unwrap_err()
            .to_string()
            .contains("`-`"));
        assert!(check_node_name("camera_1").is_ok());
        assert!(check_node_name("1camera").is_err());
    }

    #[test]
    fn attachments_round_trip_and_are_33_bytes() {
        let a = Attachment {
            sequence_number: 7,
            source_timestamp_ns: 1_700_000_000_123_456_789,
            source_gid: gid_of("x"),
        };
        let b = a.encode();
        assert_eq!(b.len(), 33);
        assert_eq!(&b[..8], &[7, 0, 0, 0, 0, 0, 0, 0]);
        assert_eq!(b[16], 16);
        assert_eq!(Attachment::decode(&b).unwrap(), a);
        assert!(Attachment::decode(&b[..32]).is_err());
        assert_ne!(gid_of("a"), gid_of("b"));
    }
}
