// SPDX-License-Identifier: MIT OR Apache-2.0
//! ROS 1 message types, generated at build time from the repository's `.msg` files (`ros/msg/`,
//! see `build.rs`), and their TCPROS serialisation (little-endian; arrays and strings carry a
//! `uint32` length; `time` is `uint32 secs, uint32 nsecs`).

/// A ROS `time`: seconds and nanoseconds since the UNIX epoch (wall clock).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RosTime {
    /// Seconds since the epoch.
    pub secs: u32,
    /// Nanoseconds within the second (< 10⁹).
    pub nsecs: u32,
}

impl RosTime {
    /// The ROS time of a UNIX-epoch time in nanoseconds (seconds saturate at `u32::MAX`, 2106).
    pub fn from_unix_ns(ns: u64) -> Self {
        let secs = u32::try_from(ns / 1_000_000_000).unwrap_or(u32::MAX);
        // The remainder is < 10⁹ and fits.
        let nsecs = u32::try_from(ns % 1_000_000_000).unwrap_or(0);
        Self { secs, nsecs }
    }
}

/// A ROS `duration`: signed seconds and nanoseconds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RosDuration {
    /// Seconds.
    pub secs: i32,
    /// Nanoseconds.
    pub nsecs: i32,
}

/// TCPROS serialisation of a message or field.
pub trait Encode {
    /// Appends the serialised value to `out`.
    fn encode(&self, out: &mut Vec<u8>);
    /// Appends a variable-length array's elements (after its count); `u8` overrides it with one
    /// copy.
    fn encode_slice(items: &[Self], out: &mut Vec<u8>)
    where
        Self: Sized,
    {
        for i in items {
            i.encode(out);
        }
    }
}

macro_rules! encode_le {
    ($($t:ty),*) => {$(
        impl Encode for $t {
            fn encode(&self, out: &mut Vec<u8>) {
                out.extend_from_slice(&self.to_le_bytes());
            }
        }
    )*};
}
encode_le!(i8, i16, u16, i32, u32, i64, u64, f32, f64);

impl Encode for u8 {
    fn encode(&self, out: &mut Vec<u8>) {
        out.push(*self);
    }
    fn encode_slice(items: &[Self], out: &mut Vec<u8>) {
        out.extend_from_slice(items);
    }
}

/// Appends a ROS length prefix. Messages here are far below 4 GiB (the image is 360 KiB); a longer
/// one saturates, which a subscriber rejects, rather than wrapping.
fn encode_len(n: usize, out: &mut Vec<u8>) {
    u32::try_from(n).unwrap_or(u32::MAX).encode(out);
}

impl Encode for String {
    fn encode(&self, out: &mut Vec<u8>) {
        encode_len(self.len(), out);
        out.extend_from_slice(self.as_bytes());
    }
}

impl<T: Encode> Encode for Vec<T> {
    fn encode(&self, out: &mut Vec<u8>) {
        encode_len(self.len(), out);
        T::encode_slice(self, out);
    }
}

impl Encode for RosTime {
    fn encode(&self, out: &mut Vec<u8>) {
        self.secs.encode(out);
        self.nsecs.encode(out);
    }
}

impl Encode for RosDuration {
    fn encode(&self, out: &mut Vec<u8>) {
        self.secs.encode(out);
        self.nsecs.encode(out);
    }
}

/// A ROS 1 message type: what a subscriber checks in the connection header.
pub trait RosMessage: Encode {
    /// `package/Name`.
    const TYPE: &'static str;
    /// genmsg's md5sum of the definition.
    const MD5SUM: &'static str;
    /// The full definition text (`message_definition` in the connection header).
    const DEFINITION: &'static str;

    /// The message as one TCPROS frame: `uint32` length, then the serialised message.
    fn to_frame(&self) -> Vec<u8> {
        let mut out = vec![0; 4];
        self.encode(&mut out);
        let len = u32::try_from(out.len() - 4).unwrap_or(u32::MAX);
        out[..4].copy_from_slice(&len.to_le_bytes());
        out
    }
}

#[allow(missing_docs)]
mod generated {
    include!(concat!(env!("OUT_DIR"), "/msgs.rs"));
}
pub use generated::*;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn md5sums_match_the_ros_definitions() {
        // The md5sums that uvdar_core's, std_msgs' and sensor_msgs' subscribers check.
        assert_eq!(
            uvdar_core::Point2DWithFloat::MD5SUM,
            "d0746f45a08a06584bdbb3bc2f191f38"
        );
        assert_eq!(
            uvdar_core::ImagePointsWithFloatStamped::MD5SUM,
            "2f80394ba17236fe2f5a874f644ea3a5"
        );
        assert_eq!(
            std_msgs::Float32::MD5SUM,
            "73fcbf46b49191e672908e50842a83d4"
        );
        assert_eq!(std_msgs::Header::MD5SUM, "2176decaecbce78abc3b96ef049fabed");
        assert_eq!(
            sensor_msgs::Image::MD5SUM,
            "060021388200f6f0f447d0fcd9c64743"
        );
    }

    #[test]
    fn definitions_carry_nested_types() {
        let d = uvdar_core::ImagePointsWithFloatStamped::DEFINITION;
        assert!(d.starts_with("time stamp\n"));
        assert!(d.contains(&format!(
            "\n{}\nMSG: uvdar_core/Point2DWithFloat\nfloat64 x\n",
            "=".repeat(80)
        )));
        assert!(sensor_msgs::Image::DEFINITION.contains("MSG: std_msgs/Header\n"));
        assert_eq!(std_msgs::Float32::DEFINITION, "float32 data");
    }

    #[test]
    fn serialisation_is_ros_wire_format() {
        let m = uvdar_core::ImagePointsWithFloatStamped {
            stamp: RosTime { secs: 7, nsecs: 9 },
            image_height: 480,
            image_width: 752,
            points: vec![uvdar_core::Point2DWithFloat {
                x: 1.5,
                y: -2.0,
                value: 3.0,
            }],
        };
        let f = m.to_frame();
        let mut want = Vec::new();
        want.extend_from_slice(&(4u32 * 4 + 4 + 24).to_le_bytes());
        for v in [7u32, 9, 480, 752, 1] {
            want.extend_from_slice(&v.to_le_bytes());
        }
        for v in [1.5f64, -2.0, 3.0] {
            want.extend_from_slice(&v.to_le_bytes());
        }
        assert_eq!(f, want);
        let img = sensor_msgs::Image {
            encoding: "mono8".into(),
            data: vec![1, 2, 3],
            ..Default::default()
        };
        let f = img.to_frame();
        // header (seq, stamp, frame_id "") + height + width + "mono8" + is_bigendian + step + data.
        assert_eq!(f.len(), 4 + (4 + 8 + 4) + 4 + 4 + (4 + 5) + 1 + 4 + (4 + 3));
        assert_eq!(&f[f.len() - 3..], &[1, 2, 3]);
    }

    #[test]
    fn ros_time_from_unix_ns() {
        assert_eq!(
            RosTime::from_unix_ns(1_700_000_000_123_456_789),
            RosTime {
                secs: 1_700_000_000,
                nsecs: 123_456_789
            }
        );
        assert_eq!(RosTime::from_unix_ns(u64::MAX).secs, u32::MAX);
    }
}
