//! Zenoh sessions: endpoints, scouting, shared memory, the ROS 2 domain and namespace, and the
//! `?key=value` options of `--source zenoh…` and `--actuator zenoh…`.
//!
//! Sessions are peers. With scouting off (the default) a peer only talks to the endpoints it
//! is given: one side `listen`s (e.g. `tcp/127.0.0.1:7447`), the other `connect`s to it; a peer
//! whose endpoint is not there yet keeps retrying in the background, and the node waiting for
//! it says after its timeout which endpoint did not answer.

use std::time::Duration;

#[cfg(feature = "zenoh")]
use zenoh::Wait;

use crate::ros2;

/// How a process joins the Zenoh network.
#[derive(Debug, Clone, PartialEq)]
pub struct NetConfig {
    /// Endpoints to connect to (`tcp/HOST:PORT`).
    pub connect: Vec<String>,
    /// Endpoints to listen on.
    pub listen: Vec<String>,
    /// Multicast scouting and gossip (find peers on the LAN without endpoints).
    pub scouting: bool,
    /// Shared memory with peers on the same machine (Zenoh's transport puts large payloads in
    /// shared memory when both ends have it on).
    pub shm: bool,
    /// ROS 2 domain id.
    pub domain: u32,
    /// ROS 2 namespace of the node's topics (`/exograsp`).
    pub namespace: String,
    /// Publish the ROS 2 topics and tokens.
    pub ros: bool,
    /// How long to wait for the peer (the camera's first frame, the glove node), s.
    pub peer_timeout_s: f64,
}

impl Default for NetConfig {
    fn default() -> Self {
        Self {
            connect: Vec::new(),
            listen: Vec::new(),
            scouting: false,
            shm: true,
            domain: 0,
            namespace: "/exograsp".into(),
            ros: true,
            peer_timeout_s: 5.0,
        }
    }
}

/// A bad network setting; the message names the flag or key.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct ConfigError(pub String);

fn parse_bool(key: &str, v: &str) -> Result<bool, ConfigError> {
    match v {
        "1" | "on" | "true" | "yes" => Ok(true),
        "0" | "off" | "false" | "no" => Ok(false),
        _ => Err(ConfigError(format!("{key}: expected on or off, got `{v}`"))),
    }
}

/// Checks an endpoint `PROTOCOL/ADDRESS` (exograsp's build has `tcp` only).
pub fn check_endpoint(flag: &str, e: &str) -> Result<(), ConfigError> {
    let ok = e
        .strip_prefix("tcp/")
        .and_then(|addr| addr.rsplit_once(':'))
        .is_some_and(|(host, port)| !host.is_empty() && port.parse::<u16>().is_ok());
    if ok {
        Ok(())
    } else {
        Err(ConfigError(format!(
            "{flag}: expected a TCP endpoint tcp/HOST:PORT (e.g. tcp/127.0.0.1:7447), got `{e}`"
        )))
    }
}

impl NetConfig {
    /// Sets one `key=value` option (`connect`, `listen`, `scouting`, `shm`, `domain`,
    /// `namespace`, `ros`, `timeout_ms`); `connect` and `listen` may repeat.
    pub fn set(&mut self, key: &str, value: &str) -> Result<(), ConfigError> {
        match key {
            "connect" => {
                check_endpoint("connect", value)?;
                self.connect.push(value.into());
            }
            "listen" => {
                check_endpoint("listen", value)?;
                self.listen.push(value.into());
            }
            "scouting" => self.scouting = parse_bool(key, value)?,
            "shm" => self.shm = parse_bool(key, value)?,
            "ros" => self.ros = parse_bool(key, value)?,
            "domain" => {
                self.domain = value
                    .parse()
                    .ok()
                    .filter(|d| *d <= ros2::MAX_DOMAIN_ID)
                    .ok_or_else(|| {
                        ConfigError(format!(
                            "domain: expected a ROS 2 domain id 0..={}, got `{value}`",
                            ros2::MAX_DOMAIN_ID
                        ))
                    })?
            }
            "namespace" => {
                ros2::check_name(value, "namespace")
                    .map_err(|e| ConfigError(format!("namespace: {e}")))?;
                self.namespace = value.into();
            }
            "timeout_ms" => {
                let ms: u64 = value.parse().ok().filter(|&m| m > 0).ok_or_else(|| {
                    ConfigError(format!(
                        "timeout_ms: expected milliseconds > 0, got `{value}`"
                    ))
                })?;
                self.peer_timeout_s = ms as f64 / 1000.0;
            }
            _ => {
                return Err(ConfigError(format!(
                    "unknown option `{key}`; expected connect, listen, scouting, shm, domain, \
                     namespace, ros or timeout_ms"
                )))
            }
        }
        Ok(())
    }

    /// Applies `key=value&…` options.
    pub fn apply_query(&mut self, query: &str) -> Result<(), ConfigError> {
        for pair in query.split('&').filter(|p| !p.is_empty()) {
            let (k, v) = pair
                .split_once('=')
                .ok_or_else(|| ConfigError(format!("`{pair}`: expected KEY=VALUE")))?;
            self.set(k, v)?;
        }
        Ok(())
    }

    /// Checks that the process can find a peer at all.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if self.connect.is_empty() && self.listen.is_empty() && !self.scouting {
            return Err(ConfigError(
                "no way to reach a peer: give connect=ENDPOINT or listen=ENDPOINT \
                 (--connect / --listen on nodes), or turn scouting on"
                    .into(),
            ));
        }
        Ok(())
    }

    /// What the session is told, for messages: `connect tcp/…, listen tcp/…`.
    pub fn describe(&self) -> String {
        let mut parts = Vec::new();
        if !self.connect.is_empty() {
            parts.push(format!("connect {}", self.connect.join(", ")));
        }
        if !self.listen.is_empty() {
            parts.push(format!("listen {}", self.listen.join(", ")));
        }
        if self.scouting {
            parts.push("scouting".into());
        }
        parts.join("; ")
    }

    /// The Zenoh configuration.
    #[cfg(feature = "zenoh")]
    pub fn zenoh_config(&self) -> Result<zenoh::Config, ConfigError> {
        self.validate()?;
        let mut c = zenoh::Config::default();
        let set = |c: &mut zenoh::Config, key: &str, value: String| {
            c.insert_json5(key, &value)
                .map_err(|e| ConfigError(format!("zenoh configuration `{key}` = {value}: {e}")))
        };
        set(&mut c, "mode", quote("peer"))?;
        set(&mut c, "connect/endpoints", list(&self.connect))?;
        set(&mut c, "listen/endpoints", list(&self.listen))?;
        set(
            &mut c,
            "scouting/multicast/enabled",
            self.scouting.to_string(),
        )?;
        set(&mut c, "scouting/gossip/enabled", self.scouting.to_string())?;
        // A peer that is not there yet (or restarts) is retried in the background; the node
        // waiting for it reports the endpoint after its own timeout. (Zenoh's `timeout_ms = 0`
        // would mean one attempt and no retry: a host started before its camera node would
        // never connect. `-1`, no timeout, with `exit_on_failure = false` starts the retrying
        // connector in the background and `open` returns.)
        set(&mut c, "connect/timeout_ms", "-1".into())?;
        set(&mut c, "connect/exit_on_failure", "false".into())?;
        set(
            &mut c,
            "connect/retry",
            "{ period_init_ms: 100, period_max_ms: 500, period_increase_factor: 2 }".into(),
        )?;
        set(
            &mut c,
            "transport/shared_memory/enabled",
            self.shm.to_string(),
        )?;
        Ok(c)
    }

    /// Opens the session; an endpoint that cannot be listened on is an error naming it.
    #[cfg(feature = "zenoh")]
    pub fn open(&self) -> anyhow::Result<zenoh::Session> {
        let config = self.zenoh_config()?;
        zenoh::open(config)
            .wait()
            .map_err(|e| anyhow::anyhow!("opening the Zenoh session ({}): {e}", self.describe()))
    }

    /// The peer timeout.
    pub fn peer_timeout(&self) -> Duration {
        Duration::from_secs_f64(self.peer_timeout_s)
    }
}

/// A JSON string.
#[cfg(feature = "zenoh")]
fn quote(s: &str) -> String {
    let mut o = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => o.push_str("\\\""),
            '\\' => o.push_str("\\\\"),
            c => o.push(c),
        }
    }
    o.push('"');
    o
}

/// A JSON list of strings.
#[cfg(feature = "zenoh")]
fn list(items: &[String]) -> String {
    let items: Vec<String> = items.iter().map(|s| quote(s)).collect();
    format!("[{}]", items.join(","))
}

/// Splits `zenoh[:KEYEXPR][?OPTIONS]` into the key (or `default_key`) and the options.
pub fn parse_spec(
    flag: &str,
    spec: &str,
    default_key: &str,
) -> Result<(String, NetConfig), ConfigError> {
    let rest = spec
        .strip_prefix("zenoh")
        .filter(|r| r.is_empty() || r.starts_with(':') || r.starts_with('?'))
        .ok_or_else(|| {
            ConfigError(format!(
                "{flag}: expected zenoh[:KEYEXPR][?OPTIONS], got `{spec}`"
            ))
        })?;
    let (key, query) = rest.split_once('?').unwrap_or((rest, ""));
    let key = key.strip_prefix(':').unwrap_or(key);
    let key = if key.is_empty() { default_key } else { key };
    check_key(key).map_err(|e| ConfigError(format!("{flag} {spec}: {e}")))?;
    let mut config = NetConfig::default();
    config
        .apply_query(query)
        .map_err(|e| ConfigError(format!("{flag} {spec}: {e}")))?;
    config
        .validate()
        .map_err(|e| ConfigError(format!("{flag} {spec}: {e}")))?;
    Ok((key.to_string(), config))
}

/// Checks a key expression used as a topic: `/`-separated non-empty chunks, no wildcards.
pub fn check_key(key: &str) -> Result<(), ConfigError> {
    let bad = |m: &str| ConfigError(format!("key expression `{key}`: {m}"));
    if key.is_empty() || key.starts_with('/') || key.ends_with('/') || key.contains("//") {
        return Err(bad(
            "expected `/`-separated parts, no leading, trailing or empty part",
        ));
    }
    if key.contains(['*', '$', '?', '#', '@', ' ']) {
        return Err(bad(
            "a topic has no wildcards (`*`, `$*`), no `?`, `#`, `@` and no spaces",
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn specs_give_the_key_and_the_options() {
        let (k, c) = parse_spec(
            "--source",
            "zenoh?connect=tcp/127.0.0.1:7447",
            "exograsp/camera/depth",
        )
        .unwrap();
        assert_eq!(k, "exograsp/camera/depth");
        assert_eq!(c.connect, vec!["tcp/127.0.0.1:7447".to_string()]);
        let (k, c) = parse_spec(
            "--source",
            "zenoh:lab/cam1?listen=tcp/0.0.0.0:7500&shm=off&domain=7&namespace=/lab&timeout_ms=250",
            "x",
        )
        .unwrap();
        assert_eq!(k, "lab/cam1");
        assert_eq!(
            (c.shm, c.domain, c.namespace.as_str(), c.peer_timeout_s),
            (false, 7, "/lab", 0.25)
        );
    }

    #[test]
    fn bad_specs_name_the_problem() {
        let e = |s: &str| parse_spec("--source", s, "a/b").unwrap_err().to_string();
        assert!(e("zenoh").contains("no way to reach a peer"));
        assert!(e("zenohx").contains("expected zenoh[:KEYEXPR]"));
        assert!(e("zenoh:a/*?scouting=on").contains("wildcards"));
        assert!(e("zenoh?connect=127.0.0.1:7447").contains("tcp/HOST:PORT"));
        assert!(e("zenoh?connect=tcp/h:99999").contains("tcp/HOST:PORT"));
        assert!(e("zenoh?scouting=maybe").contains("on or off"));
        assert!(e("zenoh?domain=300&scouting=on").contains("0..=232"));
        assert!(e("zenoh?namespace=lab&scouting=on").contains("absolute"));
        assert!(e("zenoh?colour=red").contains("unknown option `colour`"));
        assert!(e("zenoh:a//b?scouting=on").contains("empty part"));
    }

    #[test]
    #[cfg(feature = "zenoh")]
    fn the_zenoh_configuration_is_accepted() {
        let mut c = NetConfig::default();
        c.set("connect", "tcp/127.0.0.1:7447").unwrap();
        c.set("shm", "off").unwrap();
        c.zenoh_config().unwrap();
    }
}
