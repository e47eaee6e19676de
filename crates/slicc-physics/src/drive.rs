//! A differential-drive robot's controller, as its driver and motors behave: the commanded
//! `(v, ω)` is slewed at the profile's acceleration limits (the driver's velocity smoother),
//! turned into two wheel-rim speeds (kept under the top wheel speed without changing the
//! curvature), and each wheel's motor closes its speed error as a first-order loop, pushing
//! with an impulse capped by the motor torque and by traction. Sideways, the wheels grip the
//! floor: the body's lateral velocity is cancelled each physics step by an impulse capped by
//! friction (the two caps are applied separately, not as one friction circle).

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
    /// The robot body's mass (kg) and moment of inertia (kg m²) about its centre.
    mass: f64,
    inertia: f64,
    /// Fraction of a rim-speed error a motor closes in one physics step: `1 - e^(-h/τ)`.
    gain: f64,
    /// Largest impulse one wheel can push along the ground per step: min(torque / radius, μN) h.
    max_wheel_impulse: f64,
    /// Largest lateral impulse per wheel per step: μ N h.
    max_lateral_impulse: f64,
}

/// A robot body's moment of inertia about its centre: a disk `m r² / 2` for round bases, a box
/// `m (l² + w²) / 12` otherwise.
pub fn inertia(profile: &RobotProfile) -> f64 {
    let p = profile;
    if p.round {
        let r = p.length / 2.0;
        p.mass * r * r / 2.0
    } else {
        p.mass * (p.length * p.length + p.width * p.width) / 12.0
    }
}

impl DiffDrive {
    /// A drive for `profile`, carrying `payload` kg on top (its weight loads the wheels; its
    /// inertia is the object's own body), with physics step `step` (s).
    pub fn new(profile: &RobotProfile, payload: f64, step: f64) -> Self {
        let normal = (profile.mass + payload) * GRAVITY / 2.0;
        let traction = profile.friction * normal;
        Self {
            profile: profile.clone(),
            smoothed: Twist::default(),
            target: Twist::default(),
            mass: profile.mass,
            inertia: inertia(profile),
            gain: 1.0 - (-step / profile.motor_time_constant).exp(),
            max_wheel_impulse: (profile.wheel_torque / profile.wheel_radius).min(traction) * step,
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

    /// The impulses `[left, right]` (N s, along the heading) the wheel motors push with in one
    /// step to bring the rim speeds from `actual` toward `target`: each wheel's speed loop
    /// closes the fraction `1 - e^(-h/τ)` of its error (a first-order loop with time constant
    /// τ, discretised exactly, so stable at any step), acting on the body's mass for the two
    /// wheels' common speed and on its inertia for their difference, each impulse capped by
    /// torque and traction.
    pub fn wheel_impulses(&self, target: [f64; 2], actual: [f64; 2]) -> [f64; 2] {
        let b = self.profile.wheel_separation;
        let (el, er) = (target[0] - actual[0], target[1] - actual[1]);
        // Δv = gain · (e_l + e_r) / 2 needs J_l + J_r = m Δv; Δω = gain · (e_r - e_l) / b needs
        // (J_r - J_l) b / 2 = I Δω.
        let common = self.mass * self.gain * (el + er) / 4.0;
        let differential = self.inertia * self.gain * (er - el) / (b * b);
        let cap = self.max_wheel_impulse;
        [
            (common - differential).clamp(-cap, cap),
            (common + differential).clamp(-cap, cap),
        ]
    }

    /// The lateral impulse (N s, both wheels together) that cancels sideways velocity
    /// `lateral` of the body, capped by friction at each wheel: beyond the cap, the robot
    /// slides.
    pub fn lateral_impulse(&self, lateral: f64) -> f64 {
        let cap = 2.0 * self.max_lateral_impulse;
        (-self.mass * lateral).clamp(-cap, cap)
    }

    /// The body's mass (kg).
    pub fn mass(&self) -> f64 {
        self.mass
    }

    /// The body's moment of inertia (kg m²).
    pub fn inertia(&self) -> f64 {
        self.inertia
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
    fn wheel_impulses_close_each_mode_by_the_loop_gain_and_are_capped_by_traction() {
        let b = RobotProfile::burger();
        let h = 0.001;
        let d = DiffDrive::new(&b, 0.5, h);
        let gain = 1.0 - (-h / 0.02f64).exp();
        let i = 1.0 * (0.138f64.powi(2) + 0.178f64.powi(2)) / 12.0;
        // Equal small errors: a pure push, m · gain · e split over the wheels.
        let [l, r] = d.wheel_impulses([0.001, 0.001], [0.0, 0.0]);
        assert!((l - 1.0 * gain * 0.001 / 2.0).abs() < 1e-15 && (l - r).abs() < 1e-18);
        // Opposite errors: a pure turn; the impulses turn the body by gain · (e_r - e_l) / b.
        let [l, r] = d.wheel_impulses([-0.001, 0.001], [0.0, 0.0]);
        assert!((l + r).abs() < 1e-18);
        let dw = (r - l) * 0.08 / i;
        assert!((dw - gain * 0.002 / 0.16).abs() < 1e-12, "{dw}");
        // Large errors: capped by traction per wheel, 0.8 · (1.0 + 0.5) · g / 2 (the torque
        // limit, 1.4 / 0.033 = 42 N, is larger), over one step.
        let traction = 0.8 * 1.5 * GRAVITY / 2.0;
        let [l, _] = d.wheel_impulses([10.0, 10.0], [0.0, 0.0]);
        assert!((l - traction * h).abs() < 1e-12);
        // The lateral grip cancels the body's sideways momentum, up to both wheels' friction.
        assert!((d.lateral_impulse(0.001) + 1.0 * 0.001).abs() < 1e-15);
        assert!((d.lateral_impulse(-100.0) - 2.0 * traction * h).abs() < 1e-12);
    }

    #[test]
    fn round_bases_have_a_disk_inertia() {
        let k = RobotProfile::kobuki();
        assert!((inertia(&k) - 2.4 * 0.1755f64.powi(2) / 2.0).abs() < 1e-12);
        let b = RobotProfile::burger();
        assert!((inertia(&b) - (0.138f64.powi(2) + 0.178f64.powi(2)) / 12.0).abs() < 1e-12);
    }
}
