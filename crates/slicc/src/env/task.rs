//! The task's bookkeeping shared by every simulator of the transport task: from the robots'
//! states after a step and the actions taken, the reward terms (section V-A), the agents'
//! rewards under the prototype, termination (the object dropped), truncation (the time limit)
//! and, on the last step, the three success conditions. The kinematic model and the physics
//! simulator differ only in how they move the robots; they score a step the same way. Here
//! too: the agents' indices and specs, action decoding, observations, start poses, the two
//! randomness streams, and the step diagnostics (`StepInfo`, `EpisodeOutcome`).

use super::actions::Increment;
use super::api::{AgentSpec, EnvError, StepStatus};
use super::config::NoiseConfig;
use super::config::TransportConfig;
use super::dynamics::Noise;
use super::dynamics::{RobotState, distance, wrap_angle};
use super::malfunction::Malfunction;
use super::reward::{self, RewardTerms};
use crate::checkpoint::{StateError, StateReader, StateWriter};
use crate::rng::{self, Rng64, Stream};

/// Index of the prosocial agent in joint actions, rewards and observations.
pub const PROSOCIAL: usize = 0;
/// Index of the introspective agent.
pub const INTROSPECTIVE: usize = 1;

/// How an episode ended, against the paper's three success conditions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EpisodeOutcome {
    /// (1) the distance error stayed within `success_distance` at every step.
    pub kept_formation: bool,
    /// (2) at the last step both robots were within tolerance of `(v*, θ*)`.
    pub reached_target: bool,
    /// (3) the episode lasted at least `success_min_steps`.
    pub long_enough: bool,
    /// The object was dropped (a terminal state), as opposed to the time limit.
    pub terminated: bool,
    /// Steps taken.
    pub length: usize,
}

impl EpisodeOutcome {
    /// All three conditions hold.
    pub fn success(&self) -> bool {
        self.kept_formation && self.reached_target && self.long_enough
    }
}

/// Diagnostics of the last step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepInfo {
    /// Steps taken in this episode.
    pub t: usize,
    /// The reward constituents.
    pub terms: RewardTerms,
    /// `(r^P, r^I)` under the configured prototype.
    pub rewards: [f64; 2],
    /// `| ||p^P - p^I|| - σ |`.
    pub distance_error: f64,
    /// Set on the step that ends the episode.
    pub outcome: Option<EpisodeOutcome>,
}

/// Per-episode state of the scoring: the last linear increments (for `r_ap`), whether the
/// formation has held so far (success condition 1), and the last step's diagnostics.
#[derive(Debug, Clone, Default)]
pub struct TaskScorer {
    previous_linear: [f64; 2],
    formation_kept: bool,
    info: StepInfo,
}

impl TaskScorer {
    /// Starts an episode from the robots' initial states.
    pub fn start(&mut self, config: &TransportConfig, robots: &[RobotState; 2]) {
        self.previous_linear = [0.0; 2];
        self.formation_kept = true;
        self.info = StepInfo {
            distance_error: distance_error(config, robots),
            ..StepInfo::default()
        };
    }

    /// Scores the step that took the robots to `robots` with the (policy-space) increments
    /// `increments`, writing `(r^P, r^I)` into `rewards`.
    pub fn score(
        &mut self,
        config: &TransportConfig,
        robots: &[RobotState; 2],
        increments: [Increment; 2],
        rewards: &mut [f64],
    ) -> StepStatus {
        let c = config;
        let [p, i] = robots;
        let terms = RewardTerms {
            interaction: reward::interaction(p, i, c.sigma),
            goal_p: reward::goal(p, &c.target),
            goal_i: reward::goal(i, &c.target),
            preference_p: reward::preference(
                increments[0].linear,
                self.previous_linear[0],
                &c.preference,
            ),
            preference_i: reward::preference(
                increments[1].linear,
                self.previous_linear[1],
                &c.preference,
            ),
        };
        self.previous_linear = [increments[0].linear, increments[1].linear];
        let agent_rewards = c.reward.agent_rewards(&terms);
        rewards[..2].copy_from_slice(&agent_rewards);

        let t = self.info.t + 1;
        let distance_error = distance_error(c, robots);
        let ep = c.episode;
        self.formation_kept &= distance_error <= ep.success_distance;
        let status = StepStatus {
            terminated: distance_error > ep.break_distance,
            truncated: distance_error <= ep.break_distance && t >= ep.max_steps,
        };
        let outcome = status.done().then(|| EpisodeOutcome {
            kept_formation: self.formation_kept,
            reached_target: reached_target(c, p) && reached_target(c, i),
            long_enough: t >= ep.success_min_steps,
            terminated: status.terminated,
            length: t,
        });
        self.info = StepInfo {
            t,
            terms,
            rewards: agent_rewards,
            distance_error,
            outcome,
        };
        status
    }

    /// Diagnostics of the last step (or of the start).
    pub fn info(&self) -> &StepInfo {
        &self.info
    }
}

/// `| ||p^P - p^I|| - σ |`.
pub fn distance_error(config: &TransportConfig, robots: &[RobotState; 2]) -> f64 {
    (distance(&robots[0], &robots[1]) - config.sigma).abs()
}

/// Success condition (2) for one robot: within tolerance of `(v*, θ*)`.
pub fn reached_target(config: &TransportConfig, s: &RobotState) -> bool {
    let ep = &config.episode;
    let t = &config.target;
    (s.v - t.v).abs() <= ep.success_speed
        && wrap_angle(s.theta - t.theta).abs() <= ep.success_heading
}

/// The start of an episode (docs/task.md): side by side, heading 0, at rest, P at `(0, +σ/2)` and I
/// at `(0, -σ/2)`, each coordinate and heading jittered uniformly, drawn from `rng`.
pub fn sample_start(config: &TransportConfig, rng: &mut Rng64) -> [RobotState; 2] {
    let half = config.sigma / 2.0;
    let pj = config.start.position_jitter;
    let hj = config.start.heading_jitter;
    let mut robots = [RobotState::default(); 2];
    for (k, side) in [(PROSOCIAL, 1.0), (INTROSPECTIVE, -1.0)] {
        robots[k] = RobotState {
            x: rng::uniform(rng, -pj, pj),
            y: side * half + rng::uniform(rng, -pj, pj),
            theta: rng::uniform(rng, -hj, hj),
            v: 0.0,
        };
    }
    robots
}

/// The two agents of the task: P observes both robots (8 values), I itself (4).
pub fn agent_specs(config: &TransportConfig) -> [AgentSpec; 2] {
    let n = config.actions.count();
    // A robot's state (x, y, θ, v): metres, radians within (-π, π], |v| <= v_max.
    let robot = [1.0, 1.0, std::f32::consts::PI, config.v_max as f32];
    [
        AgentSpec {
            name: "P",
            observation_size: 8,
            action_count: n,
            observation_scale: [robot, robot].concat(),
        },
        AgentSpec {
            name: "I",
            observation_size: 4,
            action_count: n,
            observation_scale: robot.to_vec(),
        },
    ]
}

/// Checks a joint action and decodes each agent's action into its increment `(a^v, a^w)`, the
/// one a broken robot performs instead where `malfunction` is on.
pub fn decode_joint_action(
    config: &TransportConfig,
    malfunction: &Malfunction,
    actions: &[usize],
) -> Result<[Increment; 2], EnvError> {
    if actions.len() != 2 {
        return Err(EnvError::WrongArity {
            expected: 2,
            got: actions.len(),
        });
    }
    let set = config.actions;
    let mut increments = [Increment::default(); 2];
    for (k, &a) in actions.iter().enumerate() {
        // A broken robot performs another action than the one chosen (section IV-B).
        increments[k] = set
            .decode(malfunction.performed(k, a))
            .ok_or(EnvError::InvalidAction {
                agent: k,
                action: a,
                count: set.count(),
            })?;
    }
    Ok(increments)
}

/// Writes agent `agent`'s observation of the robots `[P, I]` into `out`: `o^P = (s^P, s^I)`,
/// `o^I = s^I`.
pub fn observe(robots: &[RobotState; 2], agent: usize, out: &mut [f32]) {
    let own = |k: usize, out: &mut [f32]| {
        for (o, v) in out.iter_mut().zip(robots[k].to_array()) {
            *o = v as f32;
        }
    };
    match agent {
        PROSOCIAL => {
            own(PROSOCIAL, &mut out[..4]);
            own(INTROSPECTIVE, &mut out[4..8]);
        }
        _ => own(INTROSPECTIVE, &mut out[..4]),
    }
}

/// The task's two randomness streams, the same for every simulator: start poses and noise.
#[derive(Debug, Clone)]
pub struct EnvRngs {
    /// Initial states (`Stream::EnvInit`).
    pub init: Rng64,
    /// Noise (`Stream::EnvNoise`).
    pub noise: Rng64,
}

impl EnvRngs {
    /// Both streams of `seed`.
    pub fn new(seed: u64) -> Self {
        Self {
            init: rng::stream(seed, Stream::EnvInit),
            noise: rng::stream(seed, Stream::EnvNoise),
        }
    }

    /// One draw of the four noise terms `(ε_x, ε_y, ε_θ, ε_v)`, in that order.
    pub fn noise(&mut self, n: &NoiseConfig) -> Noise {
        let r = &mut self.noise;
        Noise {
            x: rng::gaussian(r, n.x),
            y: rng::gaussian(r, n.y),
            theta: rng::gaussian(r, n.theta),
            v: rng::gaussian(r, n.v),
        }
    }

    /// Saves both generators' states.
    pub fn save(&self, w: &mut StateWriter) {
        w.value("rng.env_init", &self.init);
        w.value("rng.env_noise", &self.noise);
    }

    /// Restores what [`EnvRngs::save`] saved.
    pub fn load(&mut self, r: &StateReader) -> Result<(), StateError> {
        self.init = r.value("rng.env_init")?;
        self.noise = r.value("rng.env_noise")?;
        Ok(())
    }
}
