//! How rmw_zenoh names things on Zenoh: the URL wmm is given, message types with their type
//! hashes (REP 2016's RIHS01), topics' key expressions, the liveliness tokens by which the ROS 2
//! graph (`ros2 node list`, `ros2 topic list`) sees a node and its publishers and
//! subscriptions, and the attachment every sample carries.

// Reads what a user wrote (the URL): no index or slice that could be out of range.
#![cfg_attr(not(test), deny(clippy::indexing_slicing, clippy::string_slice))]

/// A ROS 2 message type: its name, its DDS name (what rmw_zenoh's key expressions carry) and
/// its type hash. The hashes are those `rosbags` computes (`Typestore.hash_rihs01`, Jazzy's
/// definitions): tools/ros2_robot.py builds its keys from rosbags' and CI runs it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MsgType {
    pub name: &'static str,
    pub dds: &'static str,
    pub hash: &'static str,
}

pub const JOINT_STATE: MsgType = MsgType {
    name: "sensor_msgs/msg/JointState",
    dds: "sensor_msgs::msg::dds_::JointState_",
    hash: "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e",
};
pub const ODOMETRY: MsgType = MsgType {
    name: "nav_msgs/msg/Odometry",
    dds: "nav_msgs::msg::dds_::Odometry_",
    hash: "RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0",
};
pub const WRENCH_STAMPED: MsgType = MsgType {
    name: "geometry_msgs/msg/WrenchStamped",
    dds: "geometry_msgs::msg::dds_::WrenchStamped_",
    hash: "RIHS01_8dc3deaf06b2ab281f9f9a742a8961c328ca7cec16e3fd6586d3a5c83fa78f77",
};
pub const TWIST: MsgType = MsgType {
    name: "geometry_msgs/msg/Twist",
    dds: "geometry_msgs::msg::dds_::Twist_",
    hash: "RIHS01_9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a",
};
pub const TWIST_STAMPED: MsgType = MsgType {
    name: "geometry_msgs/msg/TwistStamped",
    dds: "geometry_msgs::msg::dds_::TwistStamped_",
    hash: "RIHS01_5f0fcd4f81d5d06ad9b4c4c63e3ea51b82d6ae4d0558f1d475229b1121db6f64",
};
pub const FLOAT64_MULTI_ARRAY: MsgType = MsgType {
    name: "std_msgs/msg/Float64MultiArray",
    dds: "std_msgs::msg::dds_::Float64MultiArray_",
    hash: "RIHS01_1025ddc6b9552d191f89ef1a8d2f60f3d373e28b283d8891ddcc974e8c55397f",
};
pub const FLOAT64: MsgType = MsgType {
    name: "std_msgs/msg/Float64",
    dds: "std_msgs::msg::dds_::Float64_",
    hash: "RIHS01_705ba9c3d1a09df43737eb67095534de36fd426c0587779bda2bc51fe790182a",
};
pub const BOOL: MsgType = MsgType {
    name: "std_msgs/msg/Bool",
    dds: "std_msgs::msg::dds_::Bool_",
    hash: "RIHS01_feb91e995ff9ebd09c0cb3d2aed18b11077585839fb5db80193b62d74528f6c9",
};

/// Where a ROS 2 system is: `ros2://LOCATOR[?domain=D&namespace=NS&map=FILE&clock=robot|wall]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Endpoint {
    /// A Zenoh locator: `tcp/127.0.0.1:7447` (rmw_zenoh's router, or a robot's session).
    pub locator: String,
    /// `ROS_DOMAIN_ID` (0 by default).
    pub domain: u32,
    /// The robot's namespace: `""` or `/name` (its topics are under it).
    pub namespace: String,
    /// A mapping file (RON, [`super::Mapping`]), if not the defaults.
    pub map: Option<String>,
    /// Whose clock paces the cycles: the robot's (each cycle waits for the state stamped one
    /// period later: a simulator stepping on commands) or the wall's (each cycle lasts its
    /// period of wall time, the latest state then taken: a real robot).
    pub clock: Clock,
}

/// Whose clock paces a run over ROS 2 ([`Endpoint::clock`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Clock {
    Robot,
    Wall,
}

/// Parses `ros2://…` ([`Endpoint`]); the reason and a hint otherwise.
pub fn parse_url(url: &str) -> Result<Endpoint, String> {
    let hint =
        "write `ros2://tcp/HOST:PORT`, e.g. `ros2://tcp/127.0.0.1:7447?domain=0&namespace=/robot`";
    let Some(rest) = url.strip_prefix("ros2://") else {
        return Err(format!("`{url}` is not a ROS 2 address\n  help: {hint}"));
    };
    let (locator, query) = rest.split_once('?').unwrap_or((rest, ""));
    let Some((proto, address)) = locator.split_once('/') else {
        return Err(format!(
            "`{locator}` is not a Zenoh locator\n  help: {hint}"
        ));
    };
    if proto != "tcp" {
        return Err(format!(
            "`{proto}` in `{url}`: wmm reaches Zenoh over TCP only\n  help: {hint}"
        ));
    }
    if std::net::ToSocketAddrs::to_socket_addrs(address).is_err() {
        return Err(format!(
            "`{address}` in `{url}` is not HOST:PORT\n  help: {hint}"
        ));
    }
    let mut e = Endpoint {
        locator: locator.to_string(),
        domain: 0,
        namespace: String::new(),
        map: None,
        clock: Clock::Wall,
    };
    for pair in query.split('&').filter(|p| !p.is_empty()) {
        let (k, v) = pair.split_once('=').unwrap_or((pair, ""));
        match k {
            "domain" => {
                e.domain = v.parse().ok().filter(|d| *d <= 232).ok_or_else(|| {
                    format!("`domain={v}` in `{url}`: a ROS domain id is 0-232\n  help: {hint}")
                })?;
            }
            "namespace" => {
                let ns = v.trim_end_matches('/');
                if !ns.is_empty() && !valid_name(ns.trim_start_matches('/')) {
                    return Err(format!(
                        "`namespace={v}` in `{url}`: a namespace is names of letters, digits and `_` between `/`\n  help: e.g. `namespace=/robot`"
                    ));
                }
                e.namespace = if ns.is_empty() || ns.starts_with('/') {
                    ns.to_string()
                } else {
                    format!("/{ns}")
                };
            }
            "map" => e.map = Some(v.to_string()),
            "clock" => {
                e.clock = match v {
                    "robot" => Clock::Robot,
                    "wall" => Clock::Wall,
                    _ => {
                        return Err(format!(
                            "`clock={v}` in `{url}`\n  help: `clock=wall` (a real robot, the default) or `clock=robot` (a simulator stepping on commands)"
                        ));
                    }
                }
            }
            _ => {
                return Err(format!(
                    "`{k}` in `{url}` is not a setting\n  help: the settings are `domain`, `namespace`, `map`, `clock`"
                ));
            }
        }
    }
    Ok(e)
}

/// A ROS name's tokens: letters, digits, `_`, separated by single `/`, none starting with a digit.
pub fn valid_name(name: &str) -> bool {
    !name.is_empty()
        && name.split('/').all(|t| {
            !t.is_empty()
                && t.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
                && !t.starts_with(|c: char| c.is_ascii_digit())
        })
}

/// The fully qualified name of `topic` (relative, or absolute with a leading `/`) in
/// `namespace`.
pub fn qualified(namespace: &str, topic: &str) -> String {
    if topic.starts_with('/') {
        topic.to_string()
    } else {
        format!("{namespace}/{topic}")
    }
}

/// The key expression of a topic's samples: `<domain>/<name without its leading slash>/<DDS
/// type>/<type hash>`.
pub fn topic_key(domain: u32, qualified: &str, ty: &MsgType) -> String {
    format!(
        "{domain}/{}/{}/{}",
        qualified.trim_start_matches('/'),
        ty.dds,
        ty.hash
    )
}

/// A name in a liveliness token: `/` replaced by `%` (the empty namespace is `%`).
fn mangle(s: &str) -> String {
    if s.is_empty() {
        "%".into()
    } else {
        s.replace('/', "%")
    }
}

/// The QoS part of an entity's token: reliable, volatile, keep last 10 (rmw_zenoh's form:
/// defaults left empty).
pub const QOS: &str = "::,10:,:,:,,";

/// The node's liveliness token: `@ros2_lv/<domain>/<zid>/<node id>/<node id>/NN/<enclave>/<ns>/<name>`.
pub fn node_token(domain: u32, zid: &str, node_id: u32, namespace: &str, node: &str) -> String {
    format!(
        "@ros2_lv/{domain}/{zid}/{node_id}/{node_id}/NN/%/{}/{node}",
        mangle(namespace)
    )
}

/// Whether an entity publishes (`MP`) or subscribes (`MS`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    Publisher,
    Subscription,
}

/// A publisher's or subscription's liveliness token: the node's parts, then the topic, its
/// type, hash and QoS.
#[allow(clippy::too_many_arguments)]
pub fn entity_token(
    domain: u32,
    zid: &str,
    (node_id, entity_id): (u32, u32),
    role: Role,
    namespace: &str,
    node: &str,
    qualified: &str,
    ty: &MsgType,
) -> String {
    let kind = match role {
        Role::Publisher => "MP",
        Role::Subscription => "MS",
    };
    format!(
        "@ros2_lv/{domain}/{zid}/{node_id}/{entity_id}/{kind}/%/{}/{node}/{}/{}/{}/{QOS}",
        mangle(namespace),
        mangle(qualified),
        ty.dds,
        ty.hash
    )
}

/// The key expression matching the liveliness tokens of every publisher of `ty` on the topic
/// `qualified`, whatever its node (the QoS and what follows it left open).
pub fn publishers_of(domain: u32, qualified: &str, ty: &MsgType) -> String {
    format!(
        "@ros2_lv/{domain}/*/*/*/MP/*/*/*/{}/{}/{}/**",
        mangle(qualified),
        ty.dds,
        ty.hash
    )
}

/// rmw_zenoh's attachment: the publisher's sequence number, the source timestamp (ns) and
/// its 16-byte GID, serialised by zenoh-ext.
pub fn attachment(seq: i64, stamp_ns: i64, gid: [u8; 16]) -> zenoh::bytes::ZBytes {
    zenoh_ext::z_serialize(&(seq, stamp_ns, gid))
}

/// An attachment's sequence number, timestamp and GID (`None`: not rmw_zenoh's).
pub fn read_attachment(a: &zenoh::bytes::ZBytes) -> Option<(i64, i64, [u8; 16])> {
    zenoh_ext::z_deserialize(a).ok()
}

/// A GID for an entity: 16 bytes of two hashes of its token (unique per token, as
/// rmw_zenoh's hash of it is).
pub fn gid(token: &str) -> [u8; 16] {
    use std::hash::Hasher;
    let mut out = [0u8; 16];
    for (half, seed) in out.chunks_exact_mut(8).zip([0x9e37_79b9_u64, 0x7f4a_7c15]) {
        // SipHash with fixed keys: the same GID for the same token, run after run.
        let mut h = std::collections::hash_map::DefaultHasher::new();
        h.write_u64(seed);
        h.write(token.as_bytes());
        half.copy_from_slice(&h.finish().to_le_bytes());
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn urls_name_a_locator_a_domain_and_a_namespace() {
        let e = parse_url("ros2://tcp/127.0.0.1:7447?domain=3&namespace=robot&clock=robot")
            .expect("parses");
        assert_eq!(e.locator, "tcp/127.0.0.1:7447");
        assert_eq!(
            (e.domain, e.namespace.as_str(), e.clock),
            (3, "/robot", Clock::Robot)
        );
        let d = parse_url("ros2://tcp/localhost:7447").expect("parses");
        assert_eq!(
            (d.domain, d.namespace.as_str(), d.clock),
            (0, "", Clock::Wall)
        );
        for bad in [
            "tcp://127.0.0.1:7447",
            "ros2://udp/127.0.0.1:7447",
            "ros2://tcp/nowhere",
            "ros2://tcp/127.0.0.1:7447?domain=999",
            "ros2://tcp/127.0.0.1:7447?namespace=/a//b",
            "ros2://tcp/127.0.0.1:7447?clock=moon",
            "ros2://tcp/127.0.0.1:7447?colour=red",
        ] {
            let e = parse_url(bad).expect_err(bad);
            assert!(e.contains("help:"), "{bad}: {e}");
        }
    }

    #[test]
    fn keys_and_tokens_are_rmw_zenohs() {
        // As rmw_zenoh writes them (its liveliness_utils: the captured samples of its tests).
        assert_eq!(
            topic_key(0, "/joint_states", &JOINT_STATE),
            "0/joint_states/sensor_msgs::msg::dds_::JointState_/RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e"
        );
        assert_eq!(qualified("/robot", "odom"), "/robot/odom");
        assert_eq!(qualified("", "odom"), "/odom");
        assert_eq!(qualified("/robot", "/clock"), "/clock");
        assert_eq!(
            node_token(0, "abc", 0, "", "wmm"),
            "@ros2_lv/0/abc/0/0/NN/%/%/wmm"
        );
        assert_eq!(
            entity_token(
                0,
                "abc",
                (0, 11),
                Role::Publisher,
                "",
                "wmm",
                "/cmd_vel",
                &TWIST
            ),
            format!(
                "@ros2_lv/0/abc/0/11/MP/%/%/wmm/%cmd_vel/geometry_msgs::msg::dds_::Twist_/{}/::,10:,:,:,,",
                TWIST.hash
            )
        );
        let publisher = entity_token(
            0,
            "abc",
            (0, 11),
            Role::Publisher,
            "/robot",
            "driver",
            "/robot/joint_states",
            &JOINT_STATE,
        );
        let pattern = publishers_of(0, "/robot/joint_states", &JOINT_STATE);
        let ke = |k: &str| zenoh::key_expr::KeyExpr::try_from(k.to_string()).expect(k);
        assert!(
            ke(&pattern).intersects(&ke(&publisher)),
            "{pattern} {publisher}"
        );
        let other = publishers_of(0, "/robot/odom", &ODOMETRY);
        assert!(!ke(&other).intersects(&ke(&publisher)));
        assert_eq!(
            read_attachment(&attachment(7, 42, [3; 16])),
            Some((7, 42, [3; 16]))
        );
        assert_ne!(gid("a"), gid("b"));
    }
}
