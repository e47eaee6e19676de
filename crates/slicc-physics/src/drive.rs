//! A differential-drive robot's controller, as its driver and motors behave: the commanded
//! `(v, ω)` is slewed at the profile's acceleration limits (the driver's velocity smoother),
//! turned into two wheel-rim speeds (kept under the top wheel speed without changing the
//! curvature), and each wheel's motor closes its speed error with a force capped by the motor
//! torque and by traction. Sideways, each wheel grips the floor: the lateral velocity at its
//! contact is cancelled by an impulse capped by friction (no slip until the cap).

use slicc::env::RobotProfile;

/// Standard gravity (m/s^2): the wheels' normal load.
pub const GRAVITY: f64 = 9.80665;

/// The command a robot's driver tracks after slewing.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Twist {
    /// Linear velocity (m/s).
    pub linear: f64,
    /// Angular velocity (rad/s).
    pub angular: f64,
}

/// One robot's drive train.
#[derive(Debug, Clone)]
pub struct DiffDrive {
    profile: RobotProfile,
    /// The slewed command the wheels follow.
    smoothed: Twist,
    /// The command the driver was last given (clamped to the profile's top speeds).
    target: Twist,
    /// Mass each wheel accelerates (half the robot plus its share of the object).
    wheel_mass: f64,
    /// Largest force one wheel can exert along the ground: min(torque / radius, μ N).
    max_wheel_force: f64,
    /// Largest lateral impulse per wheel per physics step: μ N h.
    max_lateral_impulse: f64,
}

impl DiffDrive {
    /// A drive for `profile`, carrying `payload` kg on top (its weight loads the wheels), with
    /// physics step `step` (s).
    pub fn new(profile: &RobotProfile, payload: f64, step: f64) -> Self {
        let normal = (profile.mass + payload) * GRAVITY / 2.0;
        let traction = profile.friction * normal;
        Self {
            profile: profile.clone(),
            smoothed: Twist::default(),
            target: Twist::default(),
            wheel_mass: (profile.mass + payload) / 2.0,
            max_wheel_force: (profile.wheel_torque / profile.wheel_radius).min(traction),
            max_lateral_impulse: traction * step,
        }
    }

    /// The profile.
    pub fn profile(&self) -> &RobotProfile {
        &self.profile
    }

    /// Gives the driver a new command; beyond the top speeds it is clamped, as drivers do.
    pub fn command(&mut self, twist: Twist) {
        let p = &self.profile;
        self.target = Twist {
            linear: twist.linear.clamp(-p.max_linear, p.max_linear),
            angular: twist.angular.clamp(-p.max_angular, p.max_angular),
        };
    }

    /// The command after the last slew.
    pub fn smoothed(&self) -> Twist {
        self.smoothed
    }

    /// Advances the velocity smoother by `h` seconds: each component moves toward the target
    /// by at most `max_accel · h`.
    pub fn slew(&mut self, h: f64) {
        let p = &self.profile;
        self.smoothed.linear = approach(
            self.smoothed.linear,
            self.target.linear,
            p.max_linear_accel * h,
        );
        self.smoothed.angular = approach(
            self.smoothed.angular,
            self.target.angular,
            p.max_angular_accel * h,
        );
    }

    /// Rim speeds `[left, right]` (m/s) for the smoothed command (unicycle to differential
    /// drive: `v ∓ ω b / 2`), scaled down together if one exceeds the top wheel speed.
    pub fn wheel_targets(&self) -> [f64; 2] {
        let half = self.profile.wheel_separation / 2.0;
        let Twist { linear, angular } = self.smoothed;
        let wheels = [linear - angular * half, linear + angular * half];
        let top = self.profile.max_wheel_speed();
        let fastest = wheels[0].abs().max(wheels[1].abs());
        if fastest > top {
            wheels.map(|w| w * top / fastest)
        } else {
            wheels
        }
    }

    /// The force (N, along the heading) a wheel's motor exerts to bring its rim speed from
    /// `actual` to `target`: a velocity loop with the profile's time constant, capped by
    /// torque and traction.
    pub fn wheel_force(&self, target: f64, actual: f64) -> f64 {
        let f = self.wheel_mass * (target - actual) / self.profile.motor_time_constant;
        f.clamp(-self.max_wheel_force, self.max_wheel_force)
    }

    /// The lateral impulse (N s) a wheel applies to cancel sideways velocity `lateral` at its
    /// contact, capped by friction: beyond the cap, the wheel slides.
    pub fn lateral_impulse(&self, lateral: f64) -> f64 {
        (-self.wheel_mass * lateral).clamp(-self.max_lateral_impulse, self.max_lateral_impulse)
    }
}

fn approach(from: f64, to: f64, max_change: f64) -> f64 {
    from + (to - from).clamp(-max_change, max_change)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commands_are_clamped_then_slewed_at_the_acceleration_limits() {
        let k = RobotProfile::kobuki();
        let mut d = DiffDrive::new(&k, 0.0, 0.001);
        d.command(Twist {
            linear: 5.0,
            angular: -9.0,
        });
        for _ in 0..100 {
            d.slew(0.001);
        }
        // 0.1 s at 0.5 m/s² and 3.5 rad/s².
        assert!((d.smoothed().linear - 0.05).abs() < 1e-12);
        assert!((d.smoothed().angular + 0.35).abs() < 1e-12);
        for _ in 0..10_000 {
            d.slew(0.001);
        }
        assert_eq!(d.smoothed().linear, 0.70);
        assert_eq!(d.smoothed().angular, -std::f64::consts::PI);
    }

    #[test]
    fn wheel_targets_are_the_unicycle_map_and_keep_curvature_when_saturated() {
        let b = RobotProfile::burger();
        let mut d = DiffDrive::new(&b, 0.0, 0.001);
        d.smoothed = Twist {
            linear: 0.1,
            angular: 0.5,
        };
        let [l, r] = d.wheel_targets();
        assert!((l - (0.1 - 0.5 * 0.08)).abs() < 1e-12 && (r - (0.1 + 0.5 * 0.08)).abs() < 1e-12);
        d.smoothed = Twist {
            linear: 0.22,
            angular: 1.0,
        };
        let [l, r] = d.wheel_targets();
        assert!((r - 0.22).abs() < 1e-12, "{r}");
        // Same ratio as before saturation: (0.22 - 0.08) / (0.22 + 0.08).
        assert!((l / r - 0.14 / 0.30).abs() < 1e-12);
    }

    #[test]
    fn motor_force_and_lateral_grip_are_capped_by_traction() {
        let b = RobotProfile::burger();
        let d = DiffDrive::new(&b, 0.5, 0.001);
        // Traction per wheel: 0.8 · (1.0 + 0.5) · g / 2; torque / radius = 42 N is larger.
        let traction = 0.8 * 1.5 * GRAVITY / 2.0;
        assert!((d.wheel_force(10.0, 0.0) - traction).abs() < 1e-9);
        // Small errors: mass · error / time constant.
        assert!((d.wheel_force(0.001, 0.0) - 0.75 * 0.001 / 0.02).abs() < 1e-12);
        assert!((d.lateral_impulse(0.001) + 0.75 * 0.001).abs() < 1e-12);
        assert!((d.lateral_impulse(-100.0) - traction * 0.001).abs() < 1e-12);
    }
}
