//! The ROS 2 messages the nodes exchange, as serde structs whose fields follow the `.msg`
//! definitions in order (CDR has no field names): `geometry_msgs/Twist`, `TwistStamped`,
//! `nav_msgs/Odometry` and `std_msgs/Float32MultiArray`, with their parts.

use ros2_client::MessageTypeName;
pub use ros2_client::builtin_interfaces::Time;
use serde::{Deserialize, Serialize};

/// `std_msgs/Header`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// When the data was taken.
    pub stamp: Time,
    /// The frame the data is in.
    pub frame_id: String,
}

impl Default for Header {
    fn default() -> Self {
        Self {
            stamp: Time::ZERO,
            frame_id: String::new(),
        }
    }
}

/// `geometry_msgs/Vector3`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Vector3 {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}

/// `geometry_msgs/Twist`: what `cmd_vel` carries (REP-103: x forward, z up, m/s and rad/s).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Twist {
    /// Linear velocity; a differential drive uses `x`.
    pub linear: Vector3,
    /// Angular velocity; a differential drive uses `z`.
    pub angular: Vector3,
}

impl Twist {
    /// A planar command: `linear` m/s forward, `angular` rad/s counter-clockwise.
    pub fn planar(linear: f64, angular: f64) -> Self {
        Self {
            linear: Vector3 {
                x: linear,
                ..Vector3::default()
            },
            angular: Vector3 {
                z: angular,
                ..Vector3::default()
            },
        }
    }
}

/// `geometry_msgs/TwistStamped` (Jazzy's TurtleBot3 and `diff_drive_controller` take it).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TwistStamped {
    /// Stamp and frame.
    pub header: Header,
    /// The command.
    pub twist: Twist,
}

/// `geometry_msgs/Point`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Point {
    /// x (m).
    pub x: f64,
    /// y (m).
    pub y: f64,
    /// z (m).
    pub z: f64,
}

/// `geometry_msgs/Quaternion`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w.
    pub w: f64,
}

impl Default for Quaternion {
    fn default() -> Self {
        Self::from_yaw(0.0)
    }
}

impl Quaternion {
    /// The rotation by `yaw` about z.
    pub fn from_yaw(yaw: f64) -> Self {
        let (s, c) = (yaw / 2.0).sin_cos();
        Self {
            x: 0.0,
            y: 0.0,
            z: s,
            w: c,
        }
    }

    /// The rotation's yaw (about z), in `(-π, π]`.
    pub fn yaw(&self) -> f64 {
        let Self { x, y, z, w } = *self;
        (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
    }
}

/// `geometry_msgs/Pose`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// Position (m).
    pub position: Point,
    /// Orientation.
    pub orientation: Quaternion,
}

/// A row-major 6x6 covariance (`float64[36]`): six rows of six, the same 36 doubles on the
/// wire (serde's arrays stop at 32).
pub type Covariance = [[f64; 6]; 6];

/// `geometry_msgs/PoseWithCovariance`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PoseWithCovariance {
    /// The pose.
    pub pose: Pose,
    /// Its covariance.
    pub covariance: Covariance,
}

/// `geometry_msgs/TwistWithCovariance`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TwistWithCovariance {
    /// The twist, in the child (body) frame.
    pub twist: Twist,
    /// Its covariance.
    pub covariance: Covariance,
}

/// `nav_msgs/Odometry`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Odometry {
    /// Stamp and the pose's frame (`odom`).
    pub header: Header,
    /// The twist's frame (`base_footprint` or `base_link`).
    pub child_frame_id: String,
    /// Pose in `header.frame_id`.
    pub pose: PoseWithCovariance,
    /// Velocity in `child_frame_id`.
    pub twist: TwistWithCovariance,
}

/// `std_msgs/MultiArrayDimension`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MultiArrayDimension {
    /// What the dimension is.
    pub label: String,
    /// Its size.
    pub size: u32,
    /// Its stride.
    pub stride: u32,
}

/// `std_msgs/MultiArrayLayout`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MultiArrayLayout {
    /// The dimensions.
    pub dim: Vec<MultiArrayDimension>,
    /// Padding before the data.
    pub data_offset: u32,
}

/// `std_msgs/Float32MultiArray`: the partner message and the decisions, so `ros2 topic echo`
/// shows them without a custom package.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Float32MultiArray {
    /// What the values are (one dimension whose label names them).
    pub layout: MultiArrayLayout,
    /// The values.
    pub data: Vec<f32>,
}

impl Float32MultiArray {
    /// A one-dimensional array whose label names its values.
    pub fn labelled(label: &str, data: Vec<f32>) -> Self {
        Self {
            layout: MultiArrayLayout {
                dim: vec![MultiArrayDimension {
                    label: label.to_owned(),
                    size: data.len() as u32,
                    stride: data.len() as u32,
                }],
                data_offset: 0,
            },
            data,
        }
    }
}

/// `rosgraph_msgs/Clock`: the simulated time on `/clock`, for nodes with `use_sim_time`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Clock {
    /// The time now.
    pub clock: Time,
}

/// The ROS type names, as DDS sees them (`geometry_msgs::msg::dds_::Twist_`, ...).
pub mod types {
    use super::MessageTypeName;

    /// `geometry_msgs/msg/Twist`.
    pub fn twist() -> MessageTypeName {
        MessageTypeName::new("geometry_msgs", "Twist")
    }
    /// `geometry_msgs/msg/TwistStamped`.
    pub fn twist_stamped() -> MessageTypeName {
        MessageTypeName::new("geometry_msgs", "TwistStamped")
    }
    /// `nav_msgs/msg/Odometry`.
    pub fn odometry() -> MessageTypeName {
        MessageTypeName::new("nav_msgs", "Odometry")
    }
    /// `std_msgs/msg/Float32MultiArray`.
    pub fn float32_multi_array() -> MessageTypeName {
        MessageTypeName::new("std_msgs", "Float32MultiArray")
    }
    /// `rosgraph_msgs/msg/Clock`.
    pub fn clock() -> MessageTypeName {
        MessageTypeName::new("rosgraph_msgs", "Clock")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use byteorder::LittleEndian;
    use ros2_client::dds::rustdds::cdr_encoding::{from_bytes, to_vec};

    fn size<T: Serialize>(m: &T) -> usize {
        to_vec::<T, LittleEndian>(m).expect("serialisable").len()
    }

    #[test]
    fn the_wire_layout_is_the_msg_definitions() {
        // Twist: six float64, no headers. A covariance: 36 float64 with no length prefix.
        assert_eq!(size(&Twist::planar(0.1, 0.2)), 48);
        assert_eq!(size(&PoseWithCovariance::default()), 7 * 8 + 36 * 8);
        let mut odom = Odometry::default();
        odom.header.frame_id = "odom".into();
        odom.child_frame_id = "base_footprint".into();
        odom.pose.pose.position.x = 1.5;
        odom.pose.covariance[5][5] = 0.25;
        let bytes = to_vec::<Odometry, LittleEndian>(&odom).unwrap();
        let (back, _) = from_bytes::<Odometry, LittleEndian>(&bytes).unwrap();
        assert_eq!(back, odom);
        let partner = Float32MultiArray::labelled("seq,x,y,theta,v,b", vec![0.0; 6]);
        let (back, _) = from_bytes::<Float32MultiArray, LittleEndian>(
            &to_vec::<Float32MultiArray, LittleEndian>(&partner).unwrap(),
        )
        .unwrap();
        assert_eq!(back, partner);
        eprintln!(
            "CDR payload bytes: Odometry {}, TwistStamped {}, Twist {}, partner {}, decision {}",
            bytes.len(),
            size(&TwistStamped {
                header: Header {
                    stamp: Time::ZERO,
                    frame_id: "base_footprint".into()
                },
                twist: Twist::default()
            }),
            size(&Twist::default()),
            size(&partner),
            size(&Float32MultiArray::labelled(
                "seq,action,linear,angular",
                vec![0.0; 4]
            )),
        );
    }
}
