//! The unicycle of paper eqs. 1-4, discretised with step `Δt` and additive Gaussian noise.

use super::actions::Increment;

/// One robot's state `s^k = (x, y, θ, v)`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RobotState {
    /// Position x (m).
    pub x: f64,
    /// Position y (m).
    pub y: f64,
    /// Heading θ (rad), kept wrapped to `(-π, π]`.
    pub theta: f64,
    /// Linear velocity v (m/s), clamped to `[-v_max, v_max]`.
    pub v: f64,
}

/// One draw of the noise terms `ε` of eqs. 1-4.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Noise {
    /// `ε_x`.
    pub x: f64,
    /// `ε_y`.
    pub y: f64,
    /// `ε_θ`.
    pub theta: f64,
    /// `ε_v`.
    pub v: f64,
}

impl RobotState {
    /// Position `(x, y)`.
    pub fn position(&self) -> (f64, f64) {
        (self.x, self.y)
    }

    /// The state as `[x, y, θ, v]`, the layout of observations.
    pub fn to_array(&self) -> [f64; 4] {
        [self.x, self.y, self.theta, self.v]
    }

    /// One decision step of eqs. 1-4:
    /// ```text
    /// x' = x + v cos(θ) Δt + ε_x        (eq. 1)
    /// y' = y + v sin(θ) Δt + ε_y        (eq. 2)
    /// θ' = θ + a^w Δt + ε_θ             (eq. 3)
    /// v' = v + a^v + ε_v                (eq. 4)
    /// ```
    /// then `θ'` is wrapped to `(-π, π]` and `v'` clamped to `[-v_max, v_max]` (docs/task.md).
    pub fn step(&self, action: Increment, noise: Noise, dt: f64, v_max: f64) -> RobotState {
        let x = self.x + self.v * self.theta.cos() * dt + noise.x; // eq. 1
        let y = self.y + self.v * self.theta.sin() * dt + noise.y; // eq. 2
        let theta = self.theta + action.angular * dt + noise.theta; // eq. 3
        let v = self.v + action.linear + noise.v; // eq. 4
        RobotState {
            x,
            y,
            theta: wrap_angle(theta),
            v: v.clamp(-v_max, v_max),
        }
    }
}

/// Wraps an angle to `(-π, π]`.
pub fn wrap_angle(angle: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let wrapped = angle.rem_euclid(TAU);
    if wrapped > PI { wrapped - TAU } else { wrapped }
}

/// Euclidean distance between two robots' positions.
pub fn distance(a: &RobotState, b: &RobotState) -> f64 {
    (a.x - b.x).hypot(a.y - b.y)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    const DT: f64 = 0.1;
    const VMAX: f64 = 0.22;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    #[test]
    fn linear_increment_moves_along_heading_by_hand() {
        // s = (1, 2, π/6, 0.1), a^v = +0.02: x' = 1 + 0.1·cos(π/6)·0.1 = 1.00866025...,
        // y' = 2 + 0.1·0.5·0.1 = 2.005, θ' = π/6, v' = 0.12.
        let s = RobotState {
            x: 1.0,
            y: 2.0,
            theta: PI / 6.0,
            v: 0.1,
        };
        let a = Increment {
            linear: 0.02,
            angular: 0.0,
        };
        let n = s.step(a, Noise::default(), DT, VMAX);
        assert!(close(n.x, 1.0 + 0.01 * (3f64).sqrt() / 2.0), "{n:?}");
        assert!(close(n.y, 2.005), "{n:?}");
        assert!(close(n.theta, PI / 6.0));
        assert!(close(n.v, 0.12));
    }

    #[test]
    fn angular_action_turns_and_position_uses_old_heading() {
        // θ' = 0 + 0.4·0.1 = 0.04; x uses the old heading 0: x' = 0 + 0.2·1·0.1 = 0.02.
        let s = RobotState {
            x: 0.0,
            y: 0.0,
            theta: 0.0,
            v: 0.2,
        };
        let a = Increment {
            linear: 0.0,
            angular: 0.4,
        };
        let n = s.step(a, Noise::default(), DT, VMAX);
        assert!(close(n.x, 0.02) && close(n.y, 0.0) && close(n.theta, 0.04) && close(n.v, 0.2));
    }

    #[test]
    fn velocity_is_clamped_both_ways() {
        let up = RobotState {
            v: 0.21,
            ..Default::default()
        }
        .step(
            Increment {
                linear: 0.04,
                angular: 0.0,
            },
            Noise::default(),
            DT,
            VMAX,
        );
        assert!(close(up.v, VMAX));
        let down = RobotState {
            v: -0.21,
            ..Default::default()
        }
        .step(
            Increment {
                linear: -0.04,
                angular: 0.0,
            },
            Noise::default(),
            DT,
            VMAX,
        );
        assert!(close(down.v, -VMAX));
    }

    #[test]
    fn heading_wraps_across_pi() {
        // θ = 3.1, a^w = +0.4 → 3.14 ... plus the ε_θ = 0.1 → 3.24 - 2π = -3.0431853...
        let s = RobotState {
            theta: 3.1,
            ..Default::default()
        };
        let noise = Noise {
            theta: 0.1,
            ..Default::default()
        };
        let n = s.step(
            Increment {
                linear: 0.0,
                angular: 0.4,
            },
            noise,
            DT,
            VMAX,
        );
        assert!(close(n.theta, 3.24 - 2.0 * PI), "{}", n.theta);
        assert!(close(wrap_angle(-PI), PI));
        assert!(close(wrap_angle(PI), PI));
        assert!(close(wrap_angle(3.0 * PI / 2.0), -PI / 2.0));
    }

    #[test]
    fn noise_is_additive() {
        let noise = Noise {
            x: 0.001,
            y: -0.002,
            theta: 0.003,
            v: -0.004,
        };
        let n = RobotState::default().step(Increment::default(), noise, DT, VMAX);
        assert!(close(n.x, 0.001) && close(n.y, -0.002) && close(n.theta, 0.003));
        assert!(close(n.v, -0.004));
    }
}
