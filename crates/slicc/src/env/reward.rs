//! The reward terms of paper section V-A and the two reward prototypes (RP_alpha, RP_beta), plus
//! the centralized baseline's `r^g`.

use serde::{Deserialize, Serialize};

use super::config::{PreferenceConfig, TargetConfig};
use super::dynamics::{RobotState, distance, wrap_angle};

/// Which reward each agent gets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RewardPrototype {
    /// `r^P = r_goal^P + r_int + r_ap^P`, `r^I = r_goal^I + r_ap^I`.
    RpAlpha,
    /// `r^P = r_int + r_ap^P`, `r^I = r_goal^I + r_ap^I`.
    RpBeta,
    /// Both agents get the centralized `r^g = r_int + r_goal^P + r_goal^I + r_ap^P + r_ap^I`.
    Global,
}

/// The reward constituents of one step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RewardTerms {
    /// `r_int`, formation keeping.
    pub interaction: f64,
    /// `r_goal^P`.
    pub goal_p: f64,
    /// `r_goal^I`.
    pub goal_i: f64,
    /// `r_ap^P`.
    pub preference_p: f64,
    /// `r_ap^I`.
    pub preference_i: f64,
}

/// `r_int = -| ||p^P - p^I|| - σ |`.
pub fn interaction(p: &RobotState, i: &RobotState, sigma: f64) -> f64 {
    -(distance(p, i) - sigma).abs()
}

/// `r_goal^k = -|| (v^k, θ^k) - (v*, θ*) ||`, the heading difference wrapped to `(-π, π]`.
pub fn goal(s: &RobotState, target: &TargetConfig) -> f64 {
    let dv = s.v - target.v;
    let dtheta = wrap_angle(s.theta - target.theta);
    -dv.hypot(dtheta)
}

/// `r_ap^k = μ_upper` if `|a^v_t - a^v_{t-1}| <= ζ`, else `-μ_lower`.
pub fn preference(linear_now: f64, linear_before: f64, p: &PreferenceConfig) -> f64 {
    // A tiny tolerance keeps the boundary case (a change of exactly ζ) on the `<=` side despite
    // decimal values such as 0.03 having no exact binary form.
    if (linear_now - linear_before).abs() <= p.zeta + 1e-12 {
        p.mu_upper
    } else {
        -p.mu_lower
    }
}

impl RewardTerms {
    /// The centralized baseline's `r^g = r_int + r_goal^P + r_goal^I + r_ap^P + r_ap^I`.
    pub fn global(&self) -> f64 {
        self.interaction + self.goal_p + self.goal_i + self.preference_p + self.preference_i
    }
}

impl RewardPrototype {
    /// `(r^P, r^I)` under this prototype.
    pub fn agent_rewards(self, t: &RewardTerms) -> [f64; 2] {
        match self {
            // RP_alpha
            Self::RpAlpha => [
                t.goal_p + t.interaction + t.preference_p,
                t.goal_i + t.preference_i,
            ],
            // RP_beta
            Self::RpBeta => [t.interaction + t.preference_p, t.goal_i + t.preference_i],
            Self::Global => {
                let g = t.global();
                [g, g]
            }
        }
    }

    /// The reward the paper plots for one step: `r^P + r^I` for the two-agent prototypes
    /// ("the sum of the rewards of both agents"), `r^g` for the centralized one.
    pub fn reported(self, rewards: [f64; 2]) -> f64 {
        match self {
            Self::Global => rewards[0],
            _ => rewards[0] + rewards[1],
        }
    }

    /// Name as written in configs.
    pub fn name(self) -> &'static str {
        match self {
            Self::RpAlpha => "rp_alpha",
            Self::RpBeta => "rp_beta",
            Self::Global => "global",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_4, PI};

    fn at(x: f64, y: f64, theta: f64, v: f64) -> RobotState {
        RobotState { x, y, theta, v }
    }

    #[test]
    fn interaction_is_minus_the_distance_error() {
        let p = at(0.0, 0.3, 0.0, 0.0);
        let i = at(0.0, -0.3, 0.0, 0.0);
        assert!((interaction(&p, &i, 0.5) + 0.1).abs() < 1e-12);
        let i = at(0.3, -0.1, 0.0, 0.0); // distance 0.5
        assert!(interaction(&p, &i, 0.5).abs() < 1e-12);
    }

    #[test]
    fn goal_wraps_the_heading_error() {
        let t = TargetConfig::default();
        // v error 0.03, θ error 0.04 → -0.05.
        let s = at(0.0, 0.0, FRAC_PI_4 + 0.04, 0.18);
        assert!((goal(&s, &t) + 0.05).abs() < 1e-12);
        // θ = -3π/4 + ... : raw difference -π, wrapped to π, |.| = π.
        let s = at(0.0, 0.0, -3.0 * FRAC_PI_4, 0.15);
        assert!((goal(&s, &t) + PI).abs() < 1e-12);
        // θ* = 3, θ = -3: raw difference -6, wrapped 2π - 6 ≈ 0.283.
        let t2 = TargetConfig { v: 0.0, theta: 3.0 };
        let s = at(0.0, 0.0, -3.0, 0.0);
        assert!((goal(&s, &t2) + (2.0 * PI - 6.0)).abs() < 1e-12);
    }

    #[test]
    fn preference_at_the_boundary() {
        let p = PreferenceConfig::default();
        assert_eq!(preference(0.02, 0.0, &p), 0.05);
        assert_eq!(preference(0.03, 0.0, &p), 0.05); // exactly ζ: `<=`
        assert_eq!(preference(0.0, -0.03, &p), 0.05);
        assert_eq!(preference(0.0301, 0.0, &p), -0.02);
        assert_eq!(preference(0.04, 0.0, &p), -0.02);
        assert_eq!(preference(0.02, -0.02, &p), -0.02);
    }

    #[test]
    fn prototypes_combine_the_terms() {
        let t = RewardTerms {
            interaction: -0.1,
            goal_p: -0.2,
            goal_i: -0.3,
            preference_p: 0.05,
            preference_i: -0.02,
        };
        let a = RewardPrototype::RpAlpha.agent_rewards(&t);
        assert!((a[0] - (-0.25)).abs() < 1e-12 && (a[1] - (-0.32)).abs() < 1e-12);
        let b = RewardPrototype::RpBeta.agent_rewards(&t);
        assert!((b[0] - (-0.05)).abs() < 1e-12 && (b[1] - (-0.32)).abs() < 1e-12);
        let g = RewardPrototype::Global.agent_rewards(&t);
        assert!((g[0] - (-0.57)).abs() < 1e-12 && g[0] == g[1]);
        assert!((RewardPrototype::RpAlpha.reported(a) + 0.57).abs() < 1e-12);
        assert!((RewardPrototype::Global.reported(g) + 0.57).abs() < 1e-12);
    }
}
