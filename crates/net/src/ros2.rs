//! ROS 2 over Zenoh as `rmw_zenoh_cpp` lays it out (its `docs/design.md`,
//! `liveliness_utils.cpp`, `qos.cpp` and `attachment_helpers.cpp`): so a ROS 2 system running
//! `rmw_zenoh_cpp` lists, echoes and records exograsp's topics without exograsp linking ROS. The
//! releases this layout matches (Jazzy ≥ 0.2.4, Kilted, Lyrical, Rolling ≥ 0.6.0) and those it
//! does not are listed in `docs/ros2.md`.
//!
//! - Data: key `<domain>/<topic without leading or trailing />/<DDS type name>/<type hash>`,
//!   e.g. `0/exograsp/camera/depth/image_raw/sensor_msgs::msg::dds_::Image_/RIHS01_d31d…`;
//!   the payload is the CDR message ([`crate::cdr`]).
//! - Attachment of every sample: `int64` sequence number, `int64` source timestamp (ns since the
//!   Unix epoch), the 16-byte publisher GID, in Zenoh's serialisation (little-endian integers,
//!   the array as a LEB128 length and its bytes: 33 bytes; rmw_zenoh PR #601).
//! - Discovery: liveliness tokens
//!   `@ros2_lv/<domain>/<zid>/<node id>/<entity id>/<NN|MP|MS|SS|SC>/<enclave>/<namespace>/<node>`
//!   and, for publishers and subscriptions, `/<topic>/<type>/<type hash>/<QoS>`, every name
//!   with `/` replaced by `%`; the QoS written explicitly ([`Qos::token`]).
//! - GID: XXH3-128 of the token as a receiving `rmw_zenoh_cpp` rebuilds it ([`gid_of`],
//!   [`NodeIdentity::entity_gid`]), so the publisher GID of a message and the graph's agree.
//!
//! The type hashes are `RIHS01_` + the SHA-256 of the type description, as `rosidl` generates
//! them into `share/<package>/msg/<Type>.json`; they are the same in Jazzy, Kilted and Rolling
//! (`scripts/ros2/type_hashes.py` computes them with ROS 2's generator).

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

/// Reliability, as `rmw_qos_reliability_policy_e` numbers it (`rmw/types.h`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Reliability {
    /// `RMW_QOS_POLICY_RELIABILITY_RELIABLE` = 1.
    #[default]
    Reliable,
    /// `RMW_QOS_POLICY_RELIABILITY_BEST_EFFORT` = 2.
    BestEffort,
}

impl Reliability {
    /// The enum's number in `rmw/types.h`.
    pub fn rmw_value(self) -> u32 {
        match self {
            Reliability::Reliable => 1,
            Reliability::BestEffort => 2,
        }
    }
}

/// `RMW_QOS_POLICY_DURABILITY_VOLATILE` (`rmw/types.h`): the only durability exograsp offers
/// (it keeps no publication cache, so it cannot serve TRANSIENT_LOCAL's late joiners).
pub const DURABILITY_VOLATILE: u32 = 2;

/// `RMW_QOS_POLICY_HISTORY_KEEP_LAST` (`rmw/types.h`).
pub const HISTORY_KEEP_LAST: u32 = 1;

/// The QoS that `rmw_zenoh_cpp` assumes for every field left empty in a token: its
/// `QoS::default_qos()` (`src/detail/qos.cpp`) — reliable, volatile, keep last **42**, infinite
/// deadline, lifespan and lease, automatic liveliness. The same in every release of Jazzy
/// ≥ 0.2.3, Kilted, Lyrical and Rolling ≥ 0.5.0; before those (`rmw_zenoh` PR #521) the default
/// durability was TRANSIENT_LOCAL, which is why exograsp writes every field it sets explicitly.
pub const RMW_ZENOH_DEFAULT_DEPTH: u32 = 42;

/// The QoS of an exograsp publisher, written explicitly into its liveliness token: reliability,
/// durability VOLATILE, history KEEP_LAST with its depth. Deadline, lifespan and liveliness stay
/// empty: every `rmw_zenoh` release reads them as infinite / AUTOMATIC.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Qos {
    /// Reliable (the default) or best effort.
    pub reliability: Reliability,
    /// History depth (KEEP_LAST), messages.
    pub depth: u32,
}

impl Default for Qos {
    /// Reliable, volatile, keep last 10: `rmw_qos_profile_default`, what a ROS 2 publisher gets
    /// when it names no profile.
    fn default() -> Self {
        Self {
            reliability: Reliability::Reliable,
            depth: Self::DEFAULT_DEPTH,
        }
    }
}

impl Qos {
    /// The depth of `rmw_qos_profile_default` (`RMW_QOS_POLICY_DEPTH_SYSTEM_DEFAULT` aside).
    pub const DEFAULT_DEPTH: u32 = 10;

    /// The token's QoS field, every field exograsp sets written out:
    /// `<reliability>:<durability>:<history>,<depth>:<deadline s>,<ns>:<lifespan s>,<ns>:<liveliness>,<lease s>,<ns>`,
    /// e.g. `1:2:1,10:,:,:,,` (reliable, volatile, keep last 10).
    pub fn token(&self) -> String {
        format!(
            "{}:{DURABILITY_VOLATILE}:{HISTORY_KEEP_LAST},{}:,:,:,,",
            self.reliability.rmw_value(),
            self.depth
        )
    }

    /// The same QoS as `rmw_zenoh_cpp`'s `qos_to_keyexpr` writes it: each field equal to its
    /// `default_qos()` left empty (e.g. `::,10:,:,:,,`). A receiving `rmw_zenoh` parses a token and
    /// rebuilds its key with this form before it hashes it into the entity's GID
    /// (`liveliness_utils.cpp`, `Entity::Entity`), so this is the form the GID is taken of.
    pub fn rmw_zenoh_canonical(&self) -> String {
        let reliability = match self.reliability {
            Reliability::Reliable => String::new(),
            r => r.rmw_value().to_string(),
        };
        let depth = if self.depth == RMW_ZENOH_DEFAULT_DEPTH {
            String::new()
        } else {
            self.depth.to_string()
        };
        // Durability VOLATILE and history KEEP_LAST are rmw_zenoh's defaults: empty.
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

    /// The token of a publisher or subscription of this node, with its QoS written explicitly
    /// ([`Qos::token`]).
    pub fn entity_token(&self, e: &Endpoint<'_>) -> String {
        self.entity_key(e, &e.qos.token())
    }

    /// The same token as a receiving `rmw_zenoh_cpp` rebuilds it from its parts (the QoS in
    /// its canonical form, [`Qos::rmw_zenoh_canonical`]): the string its graph hashes into the
    /// entity's GID.
    pub fn entity_token_as_rebuilt(&self, e: &Endpoint<'_>) -> String {
        self.entity_key(e, &e.qos.rmw_zenoh_canonical())
    }

    /// The entity's GID as the ROS 2 graph of `rmw_zenoh_cpp` holds it ([`gid_of`] of
    /// [`NodeIdentity::entity_token_as_rebuilt`]); the attachment of each sample carries it, so
    /// a message's publisher GID and the graph's are the same.
    pub fn entity_gid(&self, e: &Endpoint<'_>) -> [u8; 16] {
        gid_of(&self.entity_token_as_rebuilt(e))
    }

    fn entity_key(&self, e: &Endpoint<'_>, qos_field: &str) -> String {
        format!(
            "{}/{}/{}/{}/{qos_field}",
            self.prefix(e.entity_id, e.kind),
            mangle(e.topic),
            e.ty.dds_name,
            e.ty.hash,
        )
    }
}

/// A publisher or subscription of a node: what its liveliness token names.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Endpoint<'a> {
    /// Its id within the session (the node's own id is the node's).
    pub entity_id: u32,
    /// Publisher or subscription.
    pub kind: EntityKind,
    /// The fully qualified topic.
    pub topic: &'a str,
    /// The message type.
    pub ty: &'a RosType,
    /// Its QoS.
    pub qos: Qos,
}

/// `rmw_zenoh_cpp`'s GID of an entity whose (rebuilt) liveliness token is `token`:
/// `simplified_XXH3_128bits(token)` — XXH3-128, seed 0, of the token's bytes — stored as the
/// low 64 bits then the high 64 bits, each little endian (`memcpy` of `low64`, then of `high64`,
/// on a little-endian host).
pub fn gid_of(token: &str) -> [u8; 16] {
    let h = twox_hash::XxHash3_128::oneshot(token.as_bytes());
    let mut gid = [0u8; 16];
    gid[..8].copy_from_slice(&(h as u64).to_le_bytes());
    gid[8..].copy_from_slice(&((h >> 64) as u64).to_le_bytes());
    gid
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

    fn publisher<'a>(entity_id: u32, topic: &'a str, ty: &'a RosType) -> Endpoint<'a> {
        Endpoint {
            entity_id,
            kind: EntityKind::Publisher,
            topic,
            ty,
            qos: Qos::default(),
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
        let topic = "/exograsp/camera/depth/image_raw";
        let prefix = "@ros2_lv/0/aac3178e146ba6f1fc6e6a4085e77f21/0/3/MP/%/%exograsp/camera/\
             %exograsp%camera%depth%image_raw/sensor_msgs::msg::dds_::Image_/\
             RIHS01_d31d41a9a4c4bc8eae9be757b0beed306564f7526c88ea6a4588fb9582527d47/";
        let e = publisher(3, topic, &IMAGE);
        assert_eq!(n.entity_token(&e), format!("{prefix}1:2:1,10:,:,:,,"));
        assert_eq!(
            n.entity_token_as_rebuilt(&e),
            format!("{prefix}::,10:,:,:,,")
        );
        let root = NodeIdentity {
            namespace: "/".into(),
            ..node()
        };
        assert!(root.node_token().ends_with("/NN/%/%/camera"));
    }

    #[test]
    fn qos_is_explicit_and_its_canonical_form_leaves_rmw_zenoh_defaults_empty() {
        let q = |reliability, depth| Qos { reliability, depth };
        assert_eq!(Qos::default(), q(Reliability::Reliable, 10));
        assert_eq!(q(Reliability::BestEffort, 5).token(), "2:2:1,5:,:,:,,");
        assert_eq!(q(Reliability::Reliable, 42).token(), "1:2:1,42:,:,:,,");
        // rmw_zenoh's qos_to_keyexpr: a field equal to default_qos() (reliable, volatile, keep
        // last 42, …) is written empty.
        assert_eq!(
            q(Reliability::Reliable, 10).rmw_zenoh_canonical(),
            "::,10:,:,:,,"
        );
        assert_eq!(
            q(Reliability::Reliable, 42).rmw_zenoh_canonical(),
            "::,:,:,:,,"
        );
        assert_eq!(
            q(Reliability::BestEffort, 5).rmw_zenoh_canonical(),
            "2::,5:,:,:,,"
        );
        // Six `:`-separated groups, as keyexpr_to_qos requires.
        for t in [Qos::default().token(), Qos::default().rmw_zenoh_canonical()] {
            assert_eq!(t.split(':').count(), 6, "{t}");
        }
    }

    /// GIDs computed by `simplified_XXH3_128bits` of `rmw_zenoh_cpp`
    /// (`src/detail/simplified_xxhash3.cpp`, release 0.12.0) on these strings, stored as
    /// rmw_zenoh stores them (low 64 bits, then high 64, little endian): one string in each of
    /// XXH3's length classes (0–16, 17–128, 129–240, > 240 bytes).
    #[test]
    fn gids_match_rmw_zenohs_xxh3() {
        let z = "aac3178e146ba6f1fc6e6a4085e77f21";
        let image = IMAGE.hash;
        let info = CAMERA_INFO.hash;
        let vectors = [
            (String::new(), "7f498d4624c30160d8984701d306aa99"),
            ("@ros2_lv/7".into(), "5ef4d71b8816b56810ccb90ba22d6813"),
            (
                format!("@ros2_lv/0/{z}/0/0/NN/%/%exograsp/exograsp_camera"),
                "b6ccee0898a40215034bbaeeb42122dd",
            ),
            (
                format!(
                    "@ros2_lv/0/{z}/0/1/MP/%/%exograsp/exograsp_camera/\
                     %exograsp%camera%depth%image_raw/sensor_msgs::msg::dds_::Image_/{image}/\
                     ::,10:,:,:,,"
                ),
                "0da9407f07697b53d16e3868a0c0b818",
            ),
            (
                format!(
                    "@ros2_lv/7/{z}/0/2/MP/%/%lab%left_arm%exograsp/exograsp_camera/\
                     %lab%left_arm%exograsp%camera%depth%camera_info/\
                     sensor_msgs::msg::dds_::CameraInfo_/{info}/2::,5:,:,:,,"
                ),
                "438df548c9dce6bc34215c28038fc173",
            ),
        ];
        for (token, hex) in &vectors {
            let gid: String = gid_of(token).iter().map(|b| format!("{b:02x}")).collect();
            assert_eq!(&gid, hex, "{} bytes: {token}", token.len());
        }
        assert_eq!(vectors[4].0.len(), 260);
        // The publisher's GID is that of the token as a receiving rmw_zenoh rebuilds it.
        let n = NodeIdentity {
            name: "exograsp_camera".into(),
            ..node()
        };
        let topic = "/exograsp/camera/depth/image_raw";
        let e = publisher(1, topic, &IMAGE);
        assert_eq!(n.entity_gid(&e), gid_of(&vectors[3].0));
        assert_ne!(n.entity_gid(&e), gid_of(&n.entity_token(&e)));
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
