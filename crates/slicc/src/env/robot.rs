//! Robot profiles for the physics simulator (`slicc-physics`): the numbers that make a
//! TurtleBot3 Burger differ from a Kobuki base. Plain data, so a run config can carry them and
//! the core crate can validate them without the simulator.

use serde::de::{self, Deserializer, MapAccess, Visitor};
use serde::{Deserialize, Serialize};

use crate::error::{ConfigError, check};

/// A differential-drive robot: limits, geometry, mass and drive train.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RobotProfile {
    /// A name for tables and logs.
    pub name: String,
    /// Top linear speed the driver accepts (m/s); commands beyond are clamped.
    pub max_linear: f64,
    /// Top angular speed the driver accepts (rad/s); commands beyond are clamped.
    pub max_angular: f64,
    /// The driver's linear acceleration limit (m/s^2): commands are slewed at this rate.
    pub max_linear_accel: f64,
    /// The driver's angular acceleration limit (rad/s^2).
    pub max_angular_accel: f64,
    /// Wheel radius (m).
    pub wheel_radius: f64,
    /// Distance between the wheels' contact points (m).
    pub wheel_separation: f64,
    /// Mass of the base (kg).
    pub mass: f64,
    /// Footprint length along the heading (m): the body's inertia and the drawing.
    pub length: f64,
    /// Footprint width (m).
    pub width: f64,
    /// A round base (a disk of diameter `length`) rather than a box: its inertia and drawing.
    pub round: bool,
    /// Largest torque one wheel motor can apply (N m).
    pub wheel_torque: f64,
    /// Time constant of each wheel's velocity loop (s): how fast a motor closes a speed error
    /// when its torque is not saturated.
    pub motor_time_constant: f64,
    /// Wheel-floor friction coefficient: caps both the driving force and the lateral
    /// (no-slip) impulse at each wheel.
    pub friction: f64,
}

impl Default for RobotProfile {
    fn default() -> Self {
        Self::burger()
    }
}

impl RobotProfile {
    /// TurtleBot3 Burger, the paper's simulated robot. Sources: ROBOTIS e-Manual, TurtleBot3
    /// specifications (max 0.22 m/s, 2.84 rad/s, wheel radius 0.033 m, separation 0.160 m,
    /// 138 x 178 mm footprint, ~1 kg); Dynamixel XL430-W250 stall torque 1.4 N m at 11.1 V.
    /// The Burger's firmware has no acceleration limit; 2.5 m/s^2 and 3.2 rad/s^2 are the
    /// velocity-smoother limits of the TurtleBot3 navigation configuration, not a hardware
    /// figure.
    pub fn burger() -> Self {
        Self {
            name: "burger".into(),
            max_linear: 0.22,
            max_angular: 2.84,
            max_linear_accel: 2.5,
            max_angular_accel: 3.2,
            wheel_radius: 0.033,
            wheel_separation: 0.160,
            mass: 1.0,
            length: 0.138,
            width: 0.178,
            round: false,
            wheel_torque: 1.4,
            motor_time_constant: 0.02,
            friction: 0.8,
        }
    }

    /// Kobuki base (the LoCoBot's), at the base's own limits. Sources: Kobuki user guide
    /// (max 0.70 m/s, 180 deg/s = π rad/s, wheel diameter 70 mm, 230 mm wheel base,
    /// ~2.35 kg base, 351 mm diameter) and the Kobuki ROS driver's velocity smoother
    /// (acceleration limits 0.5 m/s^2 and 3.5 rad/s^2). The wheel torque is not published:
    /// 1.0 N m per wheel is assumed (it is not the binding limit: traction and the
    /// acceleration limit are).
    pub fn kobuki() -> Self {
        Self {
            name: "kobuki".into(),
            max_linear: 0.70,
            max_angular: std::f64::consts::PI,
            max_linear_accel: 0.5,
            max_angular_accel: 3.5,
            wheel_radius: 0.035,
            wheel_separation: 0.230,
            mass: 2.4,
            length: 0.351,
            width: 0.351,
            round: true,
            wheel_torque: 1.0,
            motor_time_constant: 0.02,
            friction: 0.8,
        }
    }

    /// LoCoBot: the Kobuki base as PyRobot drives it, whose base controller caps commands at
    /// 0.2 m/s and 0.5 rad/s (PyRobot's LoCoBot base configuration, `MAX_ABS_FWD_SPEED`,
    /// `MAX_ABS_TURN_SPEED`). The arm, camera and tower add mass: ~5 kg in all is assumed
    /// (LoCoBot total listed near 5 kg).
    pub fn locobot() -> Self {
        Self {
            name: "locobot".into(),
            max_linear: 0.2,
            max_angular: 0.5,
            mass: 5.0,
            ..Self::kobuki()
        }
    }

    /// The built-in profile called `name` (`burger`, `kobuki`, `locobot`).
    pub fn named(name: &str) -> Option<Self> {
        match name {
            "burger" => Some(Self::burger()),
            "kobuki" => Some(Self::kobuki()),
            "locobot" => Some(Self::locobot()),
            _ => None,
        }
    }

    /// Names accepted by [`RobotProfile::named`].
    pub const NAMES: [&'static str; 3] = ["burger", "kobuki", "locobot"];

    /// Top speed of one wheel's rim (m/s): the driver keeps both wheels under it.
    pub fn max_wheel_speed(&self) -> f64 {
        self.max_linear
    }

    /// Checks every field; errors name the field and its range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check::positive("max_linear", self.max_linear)?;
        check::positive("max_angular", self.max_angular)?;
        check::positive("max_linear_accel", self.max_linear_accel)?;
        check::positive("max_angular_accel", self.max_angular_accel)?;
        check::within("wheel_radius", self.wheel_radius, 1e-3, 1.0)?;
        check::within("wheel_separation", self.wheel_separation, 1e-2, 5.0)?;
        check::within("mass", self.mass, 1e-2, 1000.0)?;
        check::within("length", self.length, 1e-2, 5.0)?;
        check::within("width", self.width, 1e-2, 5.0)?;
        check::positive("wheel_torque", self.wheel_torque)?;
        check::within("motor_time_constant", self.motor_time_constant, 1e-4, 10.0)?;
        check::within("friction", self.friction, 1e-3, 10.0)?;
        Ok(())
    }
}

/// Deserialises a robot from a built-in's name, or from a table of fields; a table whose
/// `name` is a built-in starts from that built-in, so only the differences need be written.
pub fn named_or_table<'de, D: Deserializer<'de>>(d: D) -> Result<RobotProfile, D::Error> {
    struct NamedOrTable;
    impl<'de> Visitor<'de> for NamedOrTable {
        type Value = RobotProfile;
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            write!(
                f,
                "a built-in robot ({}) or a table of robot fields",
                RobotProfile::NAMES.join(", ")
            )
        }
        fn visit_str<E: de::Error>(self, name: &str) -> Result<RobotProfile, E> {
            RobotProfile::named(name).ok_or_else(|| {
                E::custom(format!(
                    "unknown robot `{name}`: the built-in robots are {}; or give a table of \
                     fields",
                    RobotProfile::NAMES.join(", ")
                ))
            })
        }
        fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<RobotProfile, A::Error> {
            let given = toml::Table::deserialize(de::value::MapAccessDeserializer::new(map))?;
            let base = given
                .get("name")
                .and_then(|n| n.as_str())
                .and_then(RobotProfile::named)
                .unwrap_or_default();
            let mut merged = toml::Table::try_from(&base).map_err(de::Error::custom)?;
            merged.extend(given);
            RobotProfile::deserialize(merged).map_err(de::Error::custom)
        }
    }
    d.deserialize_any(NamedOrTable)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn built_in_profiles_are_valid_and_carry_the_issue_numbers() {
        for name in RobotProfile::NAMES {
            let p = RobotProfile::named(name).unwrap();
            p.validate().unwrap();
            assert_eq!(p.name, name);
        }
        let b = RobotProfile::burger();
        assert_eq!((b.max_linear, b.max_angular), (0.22, 2.84));
        assert_eq!((b.wheel_radius, b.wheel_separation), (0.033, 0.160));
        let k = RobotProfile::kobuki();
        assert_eq!((k.max_linear, k.max_angular), (0.70, std::f64::consts::PI));
        assert_eq!((k.max_linear_accel, k.max_angular_accel), (0.5, 3.5));
        let l = RobotProfile::locobot();
        assert_eq!((l.max_linear, l.max_angular), (0.2, 0.5));
        assert_eq!(l.wheel_separation, k.wheel_separation);
        assert!(RobotProfile::named("roomba").is_none());
    }

    #[test]
    fn a_robot_is_a_name_or_a_table_starting_from_a_named_built_in() {
        use crate::env::PhysicsConfig;
        let c: PhysicsConfig = toml::from_str("robot = \"kobuki\"").unwrap();
        assert_eq!(c.robot, RobotProfile::kobuki());
        let c: PhysicsConfig = toml::from_str("[robot]\nname = \"locobot\"\nmass = 6.5").unwrap();
        assert_eq!(c.robot.mass, 6.5);
        assert_eq!(c.robot.max_linear, 0.2);
        let c: PhysicsConfig = toml::from_str("[robot]\nname = \"mine\"\nmass = 3").unwrap();
        assert_eq!((c.robot.name.as_str(), c.robot.mass), ("mine", 3.0));
        assert_eq!(c.robot.wheel_radius, 0.033);
        let err = toml::from_str::<PhysicsConfig>("robot = \"roomba\"").unwrap_err();
        assert!(err.to_string().contains("burger, kobuki, locobot"), "{err}");
        let err = toml::from_str::<PhysicsConfig>("[robot]\nmas = 3.0").unwrap_err();
        assert!(err.to_string().contains("mas"), "{err}");
    }

    #[test]
    fn bad_values_name_the_field() {
        let mut p = RobotProfile::burger();
        p.wheel_radius = 0.0;
        let msg = p.validate().unwrap_err().to_string();
        assert!(
            msg.contains("wheel_radius") && msg.contains("allowed"),
            "{msg}"
        );
    }
}
