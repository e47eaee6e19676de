//! The reward terms of paper section V-A and the two reward prototypes (RP_alpha, RP_beta), plus
//! the centralized baseline's `r^g`. `r_int` is the formation's (`env/formation.rs`).

use serde::{Deserialize, Serialize};

use super::config::{PreferenceConfig, TargetConfig};
use super::dynamics::{RobotState, wrap_angle};
use super::formation::MAX_ROBOTS;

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

/// The reward constituents of one step, per robot `[P, I_1, ..]` where a term is a robot's
/// own (the slots past `robots` are 0).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RewardTerms {
    /// Robots in the team, `k + 1`.
    pub robots: usize,
    /// `r_int`, formation keeping (with more followers, over every pair: `env/formation.rs`).
    pub interaction: f64,
    /// `r_goal^k` of each robot.
    pub goal: [f64; MAX_ROBOTS],
    /// `r_ap^k` of each robot.
    pub preference: [f64; MAX_ROBOTS],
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
    /// The paper's two terms of a pair `[P, I]`: interaction, the goals and the preferences.
    pub fn pair(interaction: f64, goal: [f64; 2], preference: [f64; 2]) -> Self {
        let mut t = Self {
            robots: 2,
            interaction,
            ..Self::default()
        };
        t.goal[..2].copy_from_slice(&goal);
        t.preference[..2].copy_from_slice(&preference);
        t
    }

    /// The centralized baseline's `r^g = r_int + r_goal^P + r_goal^I + r_ap^P + r_ap^I`, with
    /// more followers every robot's goal and preference terms.
    pub fn global(&self) -> f64 {
        let n = self.robots;
        let mut g = self.interaction;
        for goal in &self.goal[..n] {
            g += goal;
        }
        for preference in &self.preference[..n] {
            g += preference;
        }
        g
    }
}

impl RewardPrototype {
    /// Each agent's reward `[r^P, r^I_1, ..]` under this prototype (slots past the team 0):
    /// P's as in the paper, each follower's as I's.
    pub fn agent_rewards(self, t: &RewardTerms) -> [f64; MAX_ROBOTS] {
        let mut r = [0.0; MAX_ROBOTS];
        match self {
            // RP_alpha: r^P = r_goal^P + r_int + r_ap^P, r^I = r_goal^I + r_ap^I
            Self::RpAlpha => r[0] = t.goal[0] + t.interaction + t.preference[0],
            // RP_beta: r^P = r_int + r_ap^P, r^I = r_goal^I + r_ap^I
            Self::RpBeta => r[0] = t.interaction + t.preference[0],
            Self::Global => {
                let g = t.global();
                r[..t.robots].fill(g);
                return r;
            }
        }
        let followers = 1..t.robots;
        for ((r, goal), preference) in r[followers.clone()]
            .iter_mut()
            .zip(&t.goal[followers.clone()])
            .zip(&t.preference[followers])
        {
            *r = goal + preference;
        }
        r
    }

    /// The reward the paper plots for one step: the sum of every agent's reward for the
    /// agent prototypes ("the sum of the rewards of both agents"), `r^g` for the centralized
    /// one.
    pub fn reported(self, rewards: &[f64]) -> f64 {
        match self {
            Self::Global => rewards[0],
            _ => rewards.iter().sum(),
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
        let t = RewardTerms::pair(-0.1, [-0.2, -0.3], [0.05, -0.02]);
        let a = RewardPrototype::RpAlpha.agent_rewards(&t);
        assert!((a[0] - (-0.25)).abs() < 1e-12 && (a[1] - (-0.32)).abs() < 1e-12);
        let b = RewardPrototype::RpBeta.agent_rewards(&t);
        assert!((b[0] - (-0.05)).abs() < 1e-12 && (b[1] - (-0.32)).abs() < 1e-12);
        let g = RewardPrototype::Global.agent_rewards(&t);
        assert!((g[0] - (-0.57)).abs() < 1e-12 && g[0] == g[1] && g[2] == 0.0);
        assert!((RewardPrototype::RpAlpha.reported(&a[..2]) + 0.57).abs() < 1e-12);
        assert!((RewardPrototype::Global.reported(&g[..2]) + 0.57).abs() < 1e-12);
        assert_eq!(a[2..], [0.0; 2]);
    }
}
