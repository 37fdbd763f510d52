//! librealsense's topic naming: `/device_<d>/sensor_<s>/<Stream>_<n>/…` for streams and
//! `/device_<d>/sensor_<s>/option/<Name>/value` for sensor options.

/// A depth stream's topic prefix, `/device_<d>/sensor_<s>/Depth_<n>`.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub struct StreamPrefix {
    /// Device index.
    pub device: u32,
    /// Sensor index.
    pub sensor: u32,
    /// Stream index.
    pub stream: u32,
}

impl StreamPrefix {
    /// `/device_<d>/sensor_<s>/Depth_<n>`.
    pub fn path(&self) -> String {
        format!(
            "/device_{}/sensor_{}/Depth_{}",
            self.device, self.sensor, self.stream
        )
    }

    /// The sensor's depth-units option topic.
    pub fn depth_units_topic(&self) -> String {
        format!(
            "/device_{}/sensor_{}/option/Depth_Units/value",
            self.device, self.sensor
        )
    }
}

fn index(part: &str, name: &str) -> Option<u32> {
    part.strip_prefix(name)?.strip_prefix('_')?.parse().ok()
}

/// If `topic` is `/device_<d>/sensor_<s>/Depth_<n>/<suffix>`, its prefix.
pub fn depth_topic(topic: &str, suffix: &str) -> Option<StreamPrefix> {
    stream_topic(topic, "Depth", suffix)
}

/// If `topic` is `/device_<d>/sensor_<s>/<kind>_<n>/<suffix>` (`kind` = `Depth`, `Color`, …),
/// its indices.
pub fn stream_topic(topic: &str, kind: &str, suffix: &str) -> Option<StreamPrefix> {
    let mut parts = topic.strip_prefix('/')?.splitn(4, '/');
    let device = index(parts.next()?, "device")?;
    let sensor = index(parts.next()?, "sensor")?;
    let stream = index(parts.next()?, kind)?;
    (parts.next()? == suffix).then_some(StreamPrefix {
        device,
        sensor,
        stream,
    })
}

/// The colour stream `/device_<d>/sensor_<s>/Color_<n>` of the same device as `depth`: the
/// lowest sensor and stream index among `topics` whose image topic is `<prefix>/<suffix>` with a
/// type for which `accept` holds.
pub fn find_color_stream<'t>(
    topics: impl IntoIterator<Item = (&'t str, &'t str)>,
    depth: &StreamPrefix,
    suffix: &str,
    accept: impl Fn(&str) -> bool,
) -> Option<(StreamPrefix, String)> {
    topics
        .into_iter()
        .filter(|(_, ty)| accept(ty))
        .filter_map(|(name, _)| Some((stream_topic(name, "Color", suffix)?, name.to_string())))
        .filter(|(p, _)| p.device == depth.device)
        .min()
}

impl StreamPrefix {
    /// `/device_<d>/sensor_<s>/Color_<n>`.
    pub fn color_path(&self) -> String {
        format!(
            "/device_{}/sensor_{}/Color_{}",
            self.device, self.sensor, self.stream
        )
    }
}

/// The depth stream among `topics` (name, type) with the lowest device / sensor / stream index
/// whose image topic is `<prefix>/<suffix>` with a type for which `accept` holds.
pub fn find_depth_stream<'t>(
    topics: impl IntoIterator<Item = (&'t str, &'t str)>,
    suffix: &str,
    accept: impl Fn(&str) -> bool,
) -> Option<(StreamPrefix, String)> {
    topics
        .into_iter()
        .filter(|(_, ty)| accept(ty))
        .filter_map(|(name, _)| Some((depth_topic(name, suffix)?, name.to_string())))
        .min()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recognises_librealsense_depth_topics() {
        let p = depth_topic("/device_0/sensor_1/Depth_0/image/data", "image/data").unwrap();
        assert_eq!(
            p,
            StreamPrefix {
                device: 0,
                sensor: 1,
                stream: 0
            }
        );
        assert_eq!(p.path(), "/device_0/sensor_1/Depth_0");
        assert_eq!(
            p.depth_units_topic(),
            "/device_0/sensor_1/option/Depth_Units/value"
        );
        assert!(depth_topic("/device_0/sensor_1/Color_0/image/data", "image/data").is_none());
        assert!(depth_topic("/device_0/sensor_1/Depth_0/image/metadata", "image/data").is_none());
        assert!(depth_topic("/device_x/sensor_1/Depth_0/image/data", "image/data").is_none());
        let c = stream_topic(
            "/device_0/sensor_1/Color_0/image/data",
            "Color",
            "image/data",
        );
        assert_eq!(c.unwrap().color_path(), "/device_0/sensor_1/Color_0");
    }

    #[test]
    fn picks_the_lowest_stream() {
        let topics = [
            ("/device_0/sensor_1/Depth_0/image/data", "sensor_msgs/Image"),
            ("/device_0/sensor_0/Depth_0/image/data", "sensor_msgs/Image"),
            ("/device_0/sensor_0/Depth_1/image/data", "other"),
        ];
        let (p, name) =
            find_depth_stream(topics, "image/data", |t| t == "sensor_msgs/Image").unwrap();
        assert_eq!(p.sensor, 0);
        assert_eq!(name, "/device_0/sensor_0/Depth_0/image/data");
    }
}
