//! The physics simulator's part of the task config (`[env.physics]`): which robot is
//! simulated, the physics step, the carried object and its grip, and the scaling between the
//! policy's spaces and the robot's. Plain data: the simulator itself lives in `slicc-physics`.

use serde::{Deserialize, Serialize};

use super::robot::RobotProfile;
use crate::error::{ConfigError, check};

/// Which simulator moves the robots.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Simulator {
    /// The unicycle of eqs. 1-4: the paper's model, the default.
    #[default]
    Kinematic,
    /// Rigid bodies, wheel motors and a jointed object (`slicc-physics`, on rapier2d).
    Physics,
}

impl Simulator {
    /// The name used in configs and tables.
    pub fn name(self) -> &'static str {
        match self {
            Self::Kinematic => "kinematic",
            Self::Physics => "physics",
        }
    }
}

/// The physics simulator's settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PhysicsConfig {
    /// The simulated robots (both the same model): a built-in's name (`"kobuki"`) or a table
    /// of fields; a table naming a built-in starts from it (`name = "kobuki"`, `mass = 3.0`).
    #[serde(deserialize_with = "super::robot::named_or_table")]
    pub robot: RobotProfile,
    /// The physics step (s); the decision step `dt` must be a whole number of them.
    pub step: f64,
    /// Mass of the carried object (kg).
    pub object_mass: f64,
    /// Compliance of the grip holding each end of the object: the natural frequency (Hz) of
    /// the revolute joints' soft constraint. Lower lets a formation error stretch the grip
    /// further before it pulls the robots back together.
    pub grip_frequency: f64,
    /// Damping ratio of the grip's soft constraint.
    pub grip_damping: f64,
    /// How the policy's actions and observed velocities map onto this robot.
    pub scaling: Scaling,
}

impl Default for PhysicsConfig {
    fn default() -> Self {
        Self {
            robot: RobotProfile::burger(),
            step: 0.001,
            object_mass: 0.5,
            grip_frequency: 5.0,
            grip_damping: 1.0,
            scaling: Scaling::default(),
        }
    }
}

/// The map between the policy's spaces (those it was trained in) and the robot's
/// (paper V-D: "after scaling the state and action spaces to approximate the spaces used in
/// simulation"). Commands sent to the robot are the policy's times the factor; velocities the
/// policy observes are the robot's divided by it:
/// ```text
/// v_cmd(robot) = k_v · v_cmd(policy)      ω_cmd(robot) = k_w · a^w
/// v(observed)  = v(robot) / k_v
/// ```
/// Positions and headings are not scaled: the object's length is physical. Rewards and success
/// are computed in the policy's space, so `v*` and the speed tolerance scale with `k_v`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Scaling {
    /// `k_v`, the linear-velocity factor.
    pub linear: f64,
    /// `k_w`, the angular-velocity factor.
    pub angular: f64,
}

impl Default for Scaling {
    fn default() -> Self {
        Self::NONE
    }
}

impl Scaling {
    /// No scaling: the policy's commands go to the robot unchanged.
    pub const NONE: Self = Self {
        linear: 1.0,
        angular: 1.0,
    };

    /// Maps the `source` robot's velocity ranges onto the `target`'s: `k_v` is the ratio of
    /// the top linear speeds, `k_w` of the top angular speeds.
    pub fn between(source: &RobotProfile, target: &RobotProfile) -> Self {
        Self {
            linear: target.max_linear / source.max_linear,
            angular: target.max_angular / source.max_angular,
        }
    }

    /// Shrinks the policy's ranges only where `target` cannot reproduce them: `k_v` brings
    /// the policy's top commanded speed (`v_max`) within the robot's, `k_w` its largest turn
    /// action (`dw · angular_levels`); a factor never exceeds 1, so a robot able to follow the
    /// policy's commands gets them unchanged.
    pub fn fit(task: &super::TransportConfig, target: &RobotProfile) -> Self {
        let top_turn = task.actions.dw * task.actions.angular_levels as f64;
        Self {
            linear: (target.max_linear / task.v_max).min(1.0),
            angular: if top_turn > 0.0 {
                (target.max_angular / top_turn).min(1.0)
            } else {
                1.0
            },
        }
    }

    fn validate(&self) -> Result<(), ConfigError> {
        check::within("linear", self.linear, 1e-3, 1e3)?;
        check::within("angular", self.angular, 1e-3, 1e3)
    }
}

impl PhysicsConfig {
    /// Physics steps per decision step of length `dt`.
    pub fn substeps(&self, dt: f64) -> usize {
        (dt / self.step).round() as usize
    }

    /// Checks every field (and that `dt` is a whole number of physics steps).
    pub fn validate(&self, dt: f64) -> Result<(), ConfigError> {
        self.robot.validate().map_err(|e| e.within("robot"))?;
        check::within("step", self.step, 1e-5, 0.05)?;
        check::within("object_mass", self.object_mass, 1e-3, 100.0)?;
        check::within("grip_frequency", self.grip_frequency, 0.01, 1e6)?;
        check::within("grip_damping", self.grip_damping, 0.0, 100.0)?;
        self.scaling.validate().map_err(|e| e.within("scaling"))?;
        let n = dt / self.step;
        if (n - n.round()).abs() > 1e-6 * n.max(1.0) || n.round() < 1.0 || n.round() > 100_000.0 {
            return Err(ConfigError::Inconsistent {
                field: "step".into(),
                reason: format!(
                    "the decision step dt = {dt} s is not a whole number (1 to 100000) of \
                     physics steps of {} s: choose a step that divides dt, e.g. 0.001",
                    self.step
                ),
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_take_100_substeps_per_decision() {
        let c = PhysicsConfig::default();
        c.validate(0.1).unwrap();
        assert_eq!(c.substeps(0.1), 100);
    }

    #[test]
    fn a_step_that_does_not_divide_dt_is_refused_with_a_fix() {
        let c = PhysicsConfig {
            step: 0.003,
            ..PhysicsConfig::default()
        };
        let msg = c.validate(0.1).unwrap_err().to_string();
        assert!(
            msg.contains("`step`") && msg.contains("divides dt"),
            "{msg}"
        );
    }

    #[test]
    fn scaling_between_profiles_is_the_ratio_of_top_speeds() {
        let s = Scaling::between(&RobotProfile::burger(), &RobotProfile::kobuki());
        assert!((s.linear - 0.70 / 0.22).abs() < 1e-12);
        assert!((s.angular - std::f64::consts::PI / 2.84).abs() < 1e-12);
        let same = Scaling::between(&RobotProfile::burger(), &RobotProfile::burger());
        assert_eq!(same, Scaling::NONE);
        // Fitting: LoCoBot's 0.2 m/s cap is under the policy's 0.22, its 0.5 rad/s over the
        // largest turn action 2 · 0.2; the Kobuki follows everything.
        let task = super::super::TransportConfig::default();
        let fit = Scaling::fit(&task, &RobotProfile::locobot());
        assert!((fit.linear - 0.2 / 0.22).abs() < 1e-12 && fit.angular == 1.0);
        assert_eq!(Scaling::fit(&task, &RobotProfile::kobuki()), Scaling::NONE);
    }
}
