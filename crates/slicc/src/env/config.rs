//! Every number of the transport task, with the defaults of docs/task.md. Deserialises from TOML
//! (unknown keys rejected) and is checked by [`TransportConfig::validate`] before use.

use serde::{Deserialize, Serialize};

use super::actions::ActionSet;
use super::doorway::DoorwayConfig;
use super::formation::{Formation, MAX_FOLLOWERS};
use super::malfunction::MalfunctionConfig;
use super::physics_config::{PhysicsConfig, Simulator};
use super::reward::RewardPrototype;
use crate::error::{ConfigError, check};

/// The closest two robots' places may be (m).
const MIN_PLACE_DISTANCE: f64 = 0.05;

/// The cooperative-transport task.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TransportConfig {
    /// What moves the robots: the kinematic model of eqs. 1-4 (default) or the physics
    /// simulator configured in `physics`.
    pub simulator: Simulator,
    /// `Δt`, the decision step (s), eqs. 1-3.
    pub dt: f64,
    /// Linear velocity clamp `|v| <= v_max` (m/s); 0.22 is the TurtleBot3 Burger's top speed.
    pub v_max: f64,
    /// `σ`, the desired distance between the robots, i.e. the object's length (m).
    pub sigma: f64,
    /// `k`, the introspective robots following P (1 to 3); 1 is the paper's two-robot task.
    pub followers: usize,
    /// Each follower's place: its offset `[x, y]` from P at the start (m, P heading along
    /// `+x`). Empty (the default): the shape of `env/formation.rs` for `followers`, a pair
    /// `σ` apart, an equilateral triangle or a square of side `σ`.
    pub formation: Vec<[f64; 2]>,
    /// Standard deviations of the additive noise `ε` of eqs. 1-4.
    pub noise: NoiseConfig,
    /// Initial-state randomisation.
    pub start: StartConfig,
    /// The action set `A^type`.
    pub actions: ActionSet,
    /// The goal `(v, θ)^target` of `r_goal`.
    pub target: TargetConfig,
    /// The agent-specific preference `r_ap`.
    pub preference: PreferenceConfig,
    /// Episode length, formation break and success thresholds.
    pub episode: EpisodeConfig,
    /// Which reward each agent receives (RP_alpha, RP_beta, or the centralized `r^g`).
    pub reward: RewardPrototype,
    /// The physics simulator (used when `simulator = "physics"`).
    pub physics: PhysicsConfig,
    /// A robot's malfunction from an episode on (none by default).
    pub malfunction: MalfunctionConfig,
    /// A wall with a gap across the way and a goal region beyond it (off by default: the
    /// paper's open ground; `env/doorway.rs`).
    pub doorway: DoorwayConfig,
    /// Whether each follower also feels the object at its own grip: the direction of the
    /// object's link to P in the follower's frame and how far it is stretched (3 values more;
    /// [`super::task::observe`]). Proprioception, not a message: I stays introspective and the
    /// communication one-way. Off by default (the paper's I observes only its own state).
    pub grip_sense: bool,
}

/// Noise standard deviations (0 disables a term).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NoiseConfig {
    /// `ε_x` (m).
    pub x: f64,
    /// `ε_y` (m).
    pub y: f64,
    /// `ε_θ` (rad).
    pub theta: f64,
    /// `ε_v` (m/s).
    pub v: f64,
}

/// Robots start side by side, heading 0, at rest, P at `(0, +σ/2)` and I at `(0, -σ/2)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StartConfig {
    /// Each position coordinate is perturbed uniformly within `±position_jitter` (m).
    pub position_jitter: f64,
    /// Each heading is perturbed uniformly within `±heading_jitter` (rad).
    pub heading_jitter: f64,
}

/// The target state of `r_goal`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TargetConfig {
    /// `v*` (m/s).
    pub v: f64,
    /// `θ*` (rad).
    pub theta: f64,
}

/// `r_ap = μ_upper` if `|a^v_t - a^v_{t-1}| <= ζ`, else `-μ_lower`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PreferenceConfig {
    /// `ζ` (m/s).
    pub zeta: f64,
    /// `μ_upper > 0`.
    pub mu_upper: f64,
    /// `μ_lower > 0`.
    pub mu_lower: f64,
}

/// Episode end and success.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EpisodeConfig {
    /// `T`, the time limit in steps (truncation).
    pub max_steps: usize,
    /// The object drops (termination) when `| ||p^P - p^I|| - σ | >` this (m).
    pub break_distance: f64,
    /// Success (1): the distance error stays `<=` this at every step (m).
    pub success_distance: f64,
    /// Success (2): at the last step `|v - v*| <=` this for both robots (m/s).
    pub success_speed: f64,
    /// Success (2): at the last step `|θ - θ*| <=` this for both robots (rad).
    pub success_heading: f64,
    /// Success (3): the episode lasted at least this many steps. Above `max_steps`, no episode
    /// can succeed (allowed, e.g. to study formation keeping alone).
    pub success_min_steps: usize,
}

impl Default for TransportConfig {
    fn default() -> Self {
        Self {
            simulator: Simulator::Kinematic,
            dt: 0.1,
            v_max: 0.22,
            sigma: 0.5,
            followers: 1,
            formation: Vec::new(),
            noise: NoiseConfig::default(),
            start: StartConfig::default(),
            actions: ActionSet::default(),
            target: TargetConfig::default(),
            preference: PreferenceConfig::default(),
            episode: EpisodeConfig::default(),
            reward: RewardPrototype::RpAlpha,
            physics: PhysicsConfig::default(),
            malfunction: MalfunctionConfig::default(),
            doorway: DoorwayConfig::default(),
            grip_sense: false,
        }
    }
}

impl Default for NoiseConfig {
    fn default() -> Self {
        Self {
            x: 0.002,
            y: 0.002,
            theta: 0.005,
            v: 0.002,
        }
    }
}

impl NoiseConfig {
    /// No noise at all: the dynamics become deterministic.
    pub fn zero() -> Self {
        Self {
            x: 0.0,
            y: 0.0,
            theta: 0.0,
            v: 0.0,
        }
    }
}

impl Default for StartConfig {
    fn default() -> Self {
        Self {
            position_jitter: 0.05,
            heading_jitter: 0.1,
        }
    }
}

impl Default for TargetConfig {
    fn default() -> Self {
        Self {
            v: 0.15,
            theta: std::f64::consts::FRAC_PI_4,
        }
    }
}

impl Default for PreferenceConfig {
    fn default() -> Self {
        Self {
            zeta: 0.03,
            mu_upper: 0.05,
            mu_lower: 0.02,
        }
    }
}

impl Default for EpisodeConfig {
    fn default() -> Self {
        Self {
            max_steps: 200,
            break_distance: 0.2,
            success_distance: 0.1,
            success_speed: 0.03,
            success_heading: 0.1,
            success_min_steps: 150,
        }
    }
}

impl TransportConfig {
    /// Robots in the team: P and its `followers`.
    pub fn robots(&self) -> usize {
        self.followers + 1
    }

    fn validate_formation(&self) -> Result<(), ConfigError> {
        check::count("followers", self.followers, 1, MAX_FOLLOWERS)?;
        if !self.formation.is_empty() && self.formation.len() != self.followers {
            return Err(ConfigError::Inconsistent {
                field: "formation".into(),
                reason: format!(
                    "has {} places for followers = {}: it must hold one [x, y] offset from \
                     P per follower, or be empty for the default shape",
                    self.formation.len(),
                    self.followers
                ),
            });
        }
        for (j, [x, y]) in self.formation.iter().enumerate() {
            check::finite(&format!("formation[{j}][0]"), *x)?;
            check::finite(&format!("formation[{j}][1]"), *y)?;
        }
        // Two grips at one point would be no object: every pair at least 5 cm apart.
        for &(a, b, s) in Formation::of(self).pairs() {
            if s < MIN_PLACE_DISTANCE {
                return Err(ConfigError::Inconsistent {
                    field: "formation".into(),
                    reason: format!(
                        "robots {a} and {b} (0 = P) are {s} m apart at their places: allowed \
                         is at least {MIN_PLACE_DISTANCE} m"
                    ),
                });
            }
        }
        Ok(())
    }

    /// Checks every field (the `physics` block only when `simulator = "physics"`); the error
    /// names the field (dotted path) and its allowed range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check::positive("dt", self.dt)?;
        check::positive("v_max", self.v_max)?;
        check::positive("sigma", self.sigma)?;
        self.validate_formation()?;
        let n = &self.noise;
        let in_noise = |e: ConfigError| e.within("noise");
        // Standard deviations per step: a metre-scale task's noise is far below 100 m (and
        // 100 m/s); a heading's below a turn. Beyond, rewards run to 300 digits.
        check::within("x", n.x, 0.0, 100.0).map_err(in_noise)?;
        check::within("y", n.y, 0.0, 100.0).map_err(in_noise)?;
        check::within("theta", n.theta, 0.0, std::f64::consts::TAU).map_err(in_noise)?;
        check::within("v", n.v, 0.0, 100.0).map_err(in_noise)?;
        let s = &self.start;
        check::within("position_jitter", s.position_jitter, 0.0, 1000.0)
            .map_err(|e| e.within("start"))?;
        check::within(
            "heading_jitter",
            s.heading_jitter,
            0.0,
            std::f64::consts::PI,
        )
        .map_err(|e| e.within("start"))?;
        self.actions.validate().map_err(|e| e.within("actions"))?;
        check::count("actions.linear_levels", self.actions.linear_levels, 0, 1000)?;
        check::count(
            "actions.angular_levels",
            self.actions.angular_levels,
            0,
            1000,
        )?;
        // After the action counts are known to be sane: it names every action.
        self.malfunction
            .validate(&self.actions)
            .map_err(|e| e.within("malfunction"))?;
        check::within("v", self.target.v, -self.v_max, self.v_max)
            .map_err(|e| e.within("target"))?;
        check::finite("theta", self.target.theta).map_err(|e| e.within("target"))?;
        let p = &self.preference;
        check::non_negative("zeta", p.zeta).map_err(|e| e.within("preference"))?;
        check::positive("mu_upper", p.mu_upper).map_err(|e| e.within("preference"))?;
        check::positive("mu_lower", p.mu_lower).map_err(|e| e.within("preference"))?;
        let e = &self.episode;
        let in_ep = |err: ConfigError| err.within("episode");
        check::count("max_steps", e.max_steps, 1, 10_000_000).map_err(in_ep)?;
        check::positive("break_distance", e.break_distance).map_err(in_ep)?;
        check::positive("success_distance", e.success_distance).map_err(in_ep)?;
        check::non_negative("success_speed", e.success_speed).map_err(in_ep)?;
        check::non_negative("success_heading", e.success_heading).map_err(in_ep)?;
        // The physics block is checked only when it is used, so a kinematic run's dt need not
        // be a whole number of physics steps.
        if self.simulator == Simulator::Physics {
            self.physics
                .validate(self.dt)
                .map_err(|e| e.within("physics"))?;
        }
        self.doorway
            .validate(self.sigma, self.followers, self.start.position_jitter)?;
        if e.success_distance > e.break_distance {
            return Err(ConfigError::Inconsistent {
                field: "episode.success_distance".into(),
                reason: format!(
                    "{} exceeds episode.break_distance = {}: a successful episode could never \
                     have dropped the object, so success_distance must be <= break_distance",
                    e.success_distance, e.break_distance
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
    fn defaults_are_valid_and_match_spec() {
        let c = TransportConfig::default();
        c.validate().unwrap();
        assert_eq!(c.episode.max_steps, 200);
        assert_eq!(c.actions.count(), 9);
    }

    #[test]
    fn out_of_range_values_name_the_field() {
        type Mutation = Box<dyn Fn(&mut TransportConfig)>;
        let cases: Vec<(Mutation, &str)> = vec![
            (Box::new(|c| c.dt = -0.1), "`dt` = -0.1"),
            (Box::new(|c| c.dt = f64::NAN), "`dt` = NaN"),
            (Box::new(|c| c.noise.x = 1e308), "`noise.x` = 1e308"),
            (Box::new(|c| c.noise.theta = 7.0), "`noise.theta` = 7"),
            (Box::new(|c| c.sigma = 0.0), "`sigma` = 0"),
            (Box::new(|c| c.followers = 4), "`followers` = 4"),
            (
                Box::new(|c| c.formation = vec![[0.0, 0.5]; 2]),
                "`formation`",
            ),
            (
                Box::new(|c| c.formation = vec![[0.0, 0.01]]),
                "at least 0.05 m",
            ),
            (
                Box::new(|c| c.formation = vec![[f64::NAN, 0.5]]),
                "`formation[0][0]`",
            ),
            (Box::new(|c| c.noise.theta = -1.0), "`noise.theta`"),
            (Box::new(|c| c.episode.max_steps = 0), "`episode.max_steps`"),
            (Box::new(|c| c.actions.dv = f64::INFINITY), "`actions.dv`"),
            (
                Box::new(|c| {
                    c.actions.linear_levels = 0;
                    c.actions.angular_levels = 0
                }),
                "actions.linear_levels + angular_levels",
            ),
            (Box::new(|c| c.target.v = 1.0), "`target.v`"),
            (
                Box::new(|c| c.episode.success_distance = 0.3),
                "episode.success_distance",
            ),
        ];
        for (mutate, needle) in cases {
            let mut c = TransportConfig::default();
            mutate(&mut c);
            let msg = c.validate().unwrap_err().to_string();
            assert!(msg.contains(needle), "{msg:?} should contain {needle:?}");
            assert!(
                msg.contains("allowed") || msg.contains("must") || msg.contains("could"),
                "{msg}"
            );
        }
    }
}
