// SPDX-License-Identifier: MIT OR Apache-2.0
//! The node's settings and their validation.

use crate::xmlrpc::parse_http_uri;
use std::net::{IpAddr, ToSocketAddrs};

/// Topic names (ROS global names).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RosTopics {
    /// `uvdar_core/ImagePointsWithFloatStamped`, one per HT4D result.
    pub blinkers: String,
    /// `std_msgs/Float32`, one per HT4D result.
    pub framerate: String,
    /// `uvdar_core/ImagePointsWithFloatStamped`, one per frame (value 1.0).
    pub markers: String,
    /// `uvdar_core/ImagePointsWithFloatStamped`, one per frame (value 1.0).
    pub sun_pts: String,
    /// `sensor_msgs/Image` mono8, throttled to `image_hz` (advertised only if `image_hz > 0`).
    pub image: String,
}

impl RosTopics {
    /// The defaults of the contract (uvdar_core's blink processor and FPGA driver names).
    pub fn defaults(uav_name: &str) -> Self {
        Self {
            blinkers: format!("/{uav_name}/uvdar/blinkers_seen"),
            framerate: format!("/{uav_name}/uvdar/estimated_framerate"),
            markers: "/uvdar_fpga/detector_node/markers".into(),
            sun_pts: "/uvdar_fpga/detector_node/sun_pts".into(),
            image: "/uvdar_fpga/camera_node/frames".into(),
        }
    }
}

/// Settings of the ROS 1 node. Build with [`RosConfig::new`], adjust fields, then
/// [`RosConfig::validate`] (which [`crate::RosPublisher::spawn`] calls too).
#[derive(Debug, Clone, PartialEq)]
pub struct RosConfig {
    /// The flight computer's master, `http://host:port/`.
    pub master_uri: String,
    /// The node's global name (caller id), e.g. `/uav1/uvdar_hps`.
    pub node_name: String,
    /// The host written into this node's URIs, with ROS_IP / ROS_HOSTNAME semantics: an IP
    /// literal, or a name the flight computer resolves to this board.
    pub advertise: String,
    /// The address the XML-RPC and TCPROS servers listen on. `None`: `advertise` if it is an IP
    /// literal, else what `advertise` resolves to here. The unspecified address (0.0.0.0, ::) is
    /// refused: ROS 1 has no authentication.
    pub bind: Option<IpAddr>,
    /// XML-RPC (slave API) port; 0 picks a free one.
    pub xmlrpc_port: u16,
    /// TCPROS port; 0 picks a free one.
    pub tcpros_port: u16,
    /// Topic names.
    pub topics: RosTopics,
    /// Camera images per second on `topics.image`; 0 disables the topic.
    pub image_hz: f64,
    /// `image_width` of the point messages (the sensor's width).
    pub image_width: u32,
    /// `image_height` of the point messages (the sensor's height).
    pub image_height: u32,
}

/// A setting that is not valid.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ConfigError {
    /// The master URI is not `http://host:port[/]`.
    #[error("master_uri {0:?} is not http://host:port/")]
    MasterUri(String),
    /// The UAV name is not a ROS base name.
    #[error("uav_name {0:?} must be a letter then letters, digits or '_' (at most 64)")]
    UavName(String),
    /// A node or topic name is not a global ROS name.
    #[error("{what} {name:?} is not a global ROS name (/a/b_1: letters, digits, '_', '/')")]
    Name {
        /// Which setting.
        what: &'static str,
        /// Its value.
        name: String,
    },
    /// Two topics have the same name.
    #[error("topic {0:?} is used twice")]
    DuplicateTopic(String),
    /// The advertised host is empty or not a host name or IP literal.
    #[error("advertise {0:?} is not a host name or IP address")]
    Advertise(String),
    /// The advertised host name does not resolve here and no bind address is given.
    #[error("advertise {0:?} does not resolve on this machine; set bind")]
    Unresolved(String),
    /// The bind address is the unspecified address.
    #[error("bind {0} would listen on every interface; give the flight-computer link's address")]
    BindAll(IpAddr),
    /// `image_hz` is negative, not finite, or above 60.
    #[error("image_hz {0} must be within 0..=60")]
    ImageHz(String),
    /// The image size is zero.
    #[error("image size {0}x{1} must not be zero")]
    ImageSize(u32, u32),
}

/// True if `name` is a global ROS graph name: `/` then segments of `[A-Za-z][A-Za-z0-9_]*`.
pub fn is_global_name(name: &str) -> bool {
    let Some(rest) = name.strip_prefix('/') else {
        return false;
    };
    !rest.is_empty()
        && name.len() <= 256
        && rest.split('/').all(|seg| {
            let mut c = seg.chars();
            c.next().is_some_and(|f| f.is_ascii_alphabetic())
                && c.all(|ch| ch.is_ascii_alphanumeric() || ch == '_')
        })
}

/// True if `name` is a valid UAV name (`uav1`): one ROS name segment of at most 64 characters.
pub fn is_uav_name(name: &str) -> bool {
    name.len() <= 64 && is_global_name(&format!("/{name}")) && !name.contains('/')
}

impl RosConfig {
    /// Defaults for UAV `uav_name`: node `/<uav_name>/uvdar_hps`, the contract's topic names,
    /// advertised and bound on 127.0.0.1, ephemeral ports, no images. `width`×`height` is the
    /// sensor's size (the daemon's frame geometry).
    pub fn new(master_uri: &str, uav_name: &str, width: u32, height: u32) -> Self {
        Self {
            master_uri: master_uri.to_string(),
            node_name: format!("/{uav_name}/uvdar_hps"),
            advertise: "127.0.0.1".into(),
            bind: None,
            xmlrpc_port: 0,
            tcpros_port: 0,
            topics: RosTopics::defaults(uav_name),
            image_hz: 0.0,
            image_width: width,
            image_height: height,
        }
    }

    /// Checks every setting without touching the network (a host name is resolved only if no
    /// bind address is given). Returns the address to listen on.
    pub fn validate(&self) -> Result<IpAddr, ConfigError> {
        parse_http_uri(&self.master_uri)
            .map_err(|_| ConfigError::MasterUri(self.master_uri.clone()))?;
        if !is_global_name(&self.node_name) {
            return Err(ConfigError::Name {
                what: "node_name",
                name: self.node_name.clone(),
            });
        }
        let t = &self.topics;
        let mut seen: Vec<&str> = Vec::new();
        for (what, name) in [
            ("blinkers topic", &t.blinkers),
            ("framerate topic", &t.framerate),
            ("markers topic", &t.markers),
            ("sun_pts topic", &t.sun_pts),
            ("image topic", &t.image),
        ] {
            if !is_global_name(name) {
                return Err(ConfigError::Name {
                    what,
                    name: name.clone(),
                });
            }
            if seen.contains(&name.as_str()) {
                return Err(ConfigError::DuplicateTopic(name.clone()));
            }
            seen.push(name);
        }
        if !(self.image_hz.is_finite() && (0.0..=60.0).contains(&self.image_hz)) {
            return Err(ConfigError::ImageHz(self.image_hz.to_string()));
        }
        if self.image_width == 0 || self.image_height == 0 {
            return Err(ConfigError::ImageSize(self.image_width, self.image_height));
        }
        let a = &self.advertise;
        let host_ok = !a.is_empty()
            && a.len() <= 253
            && a.chars()
                .all(|c| c.is_ascii_alphanumeric() || matches!(c, '.' | '-' | ':'));
        if !host_ok {
            return Err(ConfigError::Advertise(a.clone()));
        }
        let bind = match (self.bind, a.parse::<IpAddr>()) {
            (Some(b), _) => b,
            (None, Ok(ip)) => ip,
            (None, Err(_)) => (a.as_str(), 0)
                .to_socket_addrs()
                .ok()
                .and_then(|mut it| it.next())
                .map(|s| s.ip())
                .ok_or_else(|| ConfigError::Unresolved(a.clone()))?,
        };
        if bind.is_unspecified() {
            return Err(ConfigError::BindAll(bind));
        }
        Ok(bind)
    }

    /// The host part of this node's URIs (`[v6]` bracketed).
    pub(crate) fn uri_host(&self) -> String {
        match self.advertise.parse::<IpAddr>() {
            Ok(IpAddr::V6(v6)) => format!("[{v6}]"),
            _ => self.advertise.clone(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ok() -> RosConfig {
        RosConfig::new("http://127.0.0.1:11311/", "uav1", 752, 480)
    }

    #[test]
    fn defaults_are_the_contract() {
        let c = ok();
        assert_eq!(
            c.validate().unwrap(),
            "127.0.0.1".parse::<IpAddr>().unwrap()
        );
        assert_eq!(c.topics.blinkers, "/uav1/uvdar/blinkers_seen");
        assert_eq!(c.topics.framerate, "/uav1/uvdar/estimated_framerate");
        assert_eq!(c.topics.markers, "/uvdar_fpga/detector_node/markers");
        assert_eq!(c.topics.sun_pts, "/uvdar_fpga/detector_node/sun_pts");
        assert_eq!(c.node_name, "/uav1/uvdar_hps");
    }

    #[test]
    fn bad_settings_are_refused() {
        let mut c = ok();
        c.master_uri = "localhost:11311".into();
        assert!(matches!(c.validate(), Err(ConfigError::MasterUri(_))));
        let mut c = ok();
        c.node_name = "uvdar".into();
        assert!(matches!(c.validate(), Err(ConfigError::Name { .. })));
        let mut c = ok();
        c.topics.markers = "/a//b".into();
        assert!(matches!(c.validate(), Err(ConfigError::Name { .. })));
        let mut c = ok();
        c.topics.sun_pts = c.topics.markers.clone();
        assert!(matches!(c.validate(), Err(ConfigError::DuplicateTopic(_))));
        let mut c = ok();
        c.bind = Some("0.0.0.0".parse().unwrap());
        assert!(matches!(c.validate(), Err(ConfigError::BindAll(_))));
        let mut c = ok();
        c.advertise = "0.0.0.0".into();
        assert!(matches!(c.validate(), Err(ConfigError::BindAll(_))));
        let mut c = ok();
        c.advertise = "a b".into();
        assert!(matches!(c.validate(), Err(ConfigError::Advertise(_))));
        let mut c = ok();
        c.advertise = "no-such-host.invalid".into();
        assert!(matches!(c.validate(), Err(ConfigError::Unresolved(_))));
        let mut c = ok();
        c.image_hz = f64::NAN;
        assert!(matches!(c.validate(), Err(ConfigError::ImageHz(_))));
        c.image_hz = 61.0;
        assert!(matches!(c.validate(), Err(ConfigError::ImageHz(_))));
        assert!(
            !is_uav_name("1uav") && !is_uav_name("a/b") && !is_uav_name("") && is_uav_name("uav_7")
        );
    }
}
