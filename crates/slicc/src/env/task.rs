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
use super::doorway::{self, Door};
use super::dynamics::Noise;
use super::dynamics::{RobotState, wrap_angle};
use super::formation::{Formation, MAX_FOLLOWERS, MAX_ROBOTS};
use super::malfunction::Malfunction;
use super::reward::{self, RewardTerms};
use crate::checkpoint::{StateError, StateReader, StateWriter};
use crate::rng::{self, Rng64, Stream};

/// Index of the prosocial agent in joint actions, rewards and observations.
pub const PROSOCIAL: usize = 0;
/// Index of the introspective agent (the first follower, with more than one).
pub const INTROSPECTIVE: usize = 1;

/// How an episode ended, against the paper's three success conditions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EpisodeOutcome {
    /// (1) the distance error (of every pair of robots) stayed within `success_distance` at
    /// every step.
    pub kept_formation: bool,
    /// (2) at the last step every robot was within tolerance of `(v*, θ*)`.
    pub reached_target: bool,
    /// (3) the episode lasted at least `success_min_steps`.
    pub long_enough: bool,
    /// The object was dropped, or (through a doorway) a robot or the object touched the
    /// wall or the object arrived: a terminal state, as opposed to the time limit.
    pub terminated: bool,
    /// The object dropped: the formation broke (`break_distance`), a terminal failure.
    pub dropped: bool,
    /// Through a doorway: a robot or the object touched the wall (always `false` in the open
    /// task).
    pub touched_wall: bool,
    /// Steps taken.
    pub length: usize,
}

impl EpisodeOutcome {
    /// All three conditions hold.
    pub fn success(&self) -> bool {
        self.kept_formation && self.reached_target && self.long_enough
    }
}

/// The generic [`Outcome`](super::api::Outcome) of the episode `info` ended (none before its
/// last step).
pub fn outcome_of(info: &StepInfo) -> super::api::Outcome {
    match info.outcome {
        Some(o) => super::api::Outcome {
            success: Some(o.success()),
            conditions: Some([o.kept_formation, o.reached_target, o.long_enough]),
        },
        None => super::api::Outcome::default(),
    }
}

/// Diagnostics of the last step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepInfo {
    /// Steps taken in this episode.
    pub t: usize,
    /// The reward constituents.
    pub terms: RewardTerms,
    /// Each agent's reward under the configured prototype, `[r^P, r^I_1, ..]` (the slots past
    /// the team's robots are 0).
    pub rewards: [f64; MAX_ROBOTS],
    /// The formation's distance error, `| ||p^P - p^I|| - σ |` (with more followers, the
    /// largest over pairs of robots: `env/formation.rs`).
    pub distance_error: f64,
    /// Set on the step that ends the episode.
    pub outcome: Option<EpisodeOutcome>,
}

/// Per-episode state of the scoring: the last linear increments (for `r_ap`), whether the
/// formation has held so far (success condition 1), the episode's doorway and each robot's
/// last potential there, and the last step's diagnostics.
#[derive(Debug, Clone)]
pub struct TaskScorer {
    formation: Formation,
    previous_linear: [f64; MAX_ROBOTS],
    formation_kept: bool,
    door: Option<Door>,
    previous_potential: [f64; MAX_ROBOTS],
    info: StepInfo,
}

impl TaskScorer {
    /// A scorer for `config`'s team (a validated config).
    pub fn new(config: &TransportConfig) -> Self {
        Self {
            formation: Formation::of(config),
            previous_linear: [0.0; MAX_ROBOTS],
            formation_kept: true,
            door: None,
            previous_potential: [0.0; MAX_ROBOTS],
            info: StepInfo::default(),
        }
    }

    /// This episode's doorway (`None` in the open task).
    pub fn door(&self) -> Option<&Door> {
        self.door.as_ref()
    }

    /// The team's formation.
    pub fn formation(&self) -> &Formation {
        &self.formation
    }

    /// Starts an episode from the robots' initial states, through `door` where the task has
    /// one.
    pub fn start(&mut self, robots: &[RobotState], door: Option<Door>) {
        self.previous_linear = [0.0; MAX_ROBOTS];
        self.formation_kept = true;
        self.door = door;
        if let Some(d) = &self.door {
            for (phi, s) in self.previous_potential.iter_mut().zip(robots) {
                *phi = d.potential(s);
            }
        }
        self.info = StepInfo {
            distance_error: self.formation.distance_error(robots),
            ..StepInfo::default()
        };
    }

    /// Scores the step that took the robots `[P, I_1, ..]` to `robots` with the
    /// (policy-space) increments `increments`, writing each agent's reward into `rewards`.
    pub fn score(
        &mut self,
        config: &TransportConfig,
        robots: &[RobotState],
        increments: &[Increment],
        rewards: &mut [f64],
    ) -> StepStatus {
        let c = config;
        let n = robots.len();
        let mut terms = RewardTerms {
            robots: n,
            interaction: self.formation.interaction(robots),
            ..RewardTerms::default()
        };
        let distance_error = self.formation.distance_error(robots);
        let dropped = distance_error > c.episode.break_distance;
        // Through a doorway: the wall, the arrival, and r_goal as progress (doorway.rs).
        let (touched, arrived) = match &self.door {
            Some(d) => (d.contact(robots, self.formation.pairs()), d.arrived(robots)),
            None => (false, false),
        };
        for k in 0..n {
            terms.goal[k] = match &self.door {
                Some(d) => {
                    let w = &c.doorway;
                    let phi = d.potential(&robots[k]);
                    let progress = phi - self.previous_potential[k];
                    self.previous_potential[k] = phi;
                    // r_goal^k = w_progress ΔΦ + b_goal [arrived] - b_wall [contact]
                    //            - b_drop [dropped]
                    let [arrived, touched, dropped] =
                        [arrived, touched, dropped].map(|b| f64::from(u8::from(b)));
                    w.progress_weight * progress + w.goal_bonus * arrived
                        - w.wall_penalty * touched
                        - w.drop_penalty * dropped
                }
                None => reward::goal(&robots[k], &c.target),
            };
            let linear = increments[k].linear;
            terms.preference[k] =
                reward::preference(linear, self.previous_linear[k], &c.preference);
            self.previous_linear[k] = linear;
        }
        let agent_rewards = c.reward.agent_rewards(&terms);
        rewards[..n].copy_from_slice(&agent_rewards[..n]);

        let t = self.info.t + 1;
        let ep = c.episode;
        self.formation_kept &= distance_error <= ep.success_distance;
        let terminated = dropped || touched || arrived;
        let status = StepStatus {
            terminated,
            truncated: !terminated && t >= ep.max_steps,
        };
        let door = self.door.is_some();
        let outcome = status.done().then(|| EpisodeOutcome {
            kept_formation: self.formation_kept,
            // Through a doorway, (2) is the object's arrival without a touch, and any length
            // will do.
            reached_target: if door {
                arrived && !touched
            } else {
                robots.iter().all(|s| reached_target(c, s))
            },
            long_enough: door || t >= ep.success_min_steps,
            terminated: status.terminated,
            dropped,
            touched_wall: touched,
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

/// Success condition (2) for one robot: within tolerance of `(v*, θ*)`.
pub fn reached_target(config: &TransportConfig, s: &RobotState) -> bool {
    let ep = &config.episode;
    let t = &config.target;
    (s.v - t.v).abs() <= ep.success_speed
        && wrap_angle(s.theta - t.theta).abs() <= ep.success_heading
}

/// The start of an episode (docs/task.md), written into `out` (one state per robot): P at
/// `(0, +σ/2)`, each follower at its place in `formation` (for the paper's pair, I at
/// `(0, -σ/2)`), all heading 0 and at rest; each coordinate and heading jittered uniformly,
/// drawn from `rng`, robot by robot.
pub fn sample_start(
    config: &TransportConfig,
    formation: &Formation,
    rng: &mut Rng64,
    out: &mut [RobotState],
) {
    let half = config.sigma / 2.0;
    let pj = config.start.position_jitter;
    let hj = config.start.heading_jitter;
    for (robot, &[dx, dy]) in out.iter_mut().zip(formation.places()) {
        *robot = RobotState {
            x: dx + rng::uniform(rng, -pj, pj),
            y: (half + dy) + rng::uniform(rng, -pj, pj),
            theta: rng::uniform(rng, -hj, hj),
            v: 0.0,
        };
    }
}

/// This episode's doorway where the task has one: the gap moved along the wall by a uniform
/// draw within `±gap_jitter` from `rng` (drawn after the start poses, so the open task's
/// starts are the doorway task's too), as wide as the curriculum has it at training episode
/// `episode` (`None`: the configured width).
pub fn sample_door(
    config: &TransportConfig,
    rng: &mut Rng64,
    episode: Option<usize>,
) -> Option<Door> {
    let d = &config.doorway;
    d.enabled.then(|| {
        let shift = if d.gap_jitter > 0.0 {
            rng::uniform(rng, -d.gap_jitter, d.gap_jitter)
        } else {
            0.0
        };
        Door::with_width(d, shift, d.width_at(episode))
    })
}

/// The agents' names: `P` and `I` for the paper's pair, `P`, `I1`, `I2`, .. with more.
pub fn agent_names(followers: usize) -> &'static [&'static str] {
    if followers == 1 {
        &["P", "I"]
    } else {
        &["P", "I1", "I2", "I3"][..=followers.min(MAX_FOLLOWERS)]
    }
}

/// The team's agents: P observes every robot (4 values each, 8 for the pair) and, through a
/// doorway, the gap's two jambs in its own frame (4 more, in metres); each follower itself
/// (4) and, with `grip_sense`, the object at its grip (3 more, [`GRIP_SENSED`]).
pub fn agent_specs(config: &TransportConfig) -> Vec<AgentSpec> {
    let n = config.actions.count();
    let robots = config.robots();
    // A robot's state (x, y, θ, v): metres, radians within (-π, π], |v| <= v_max.
    let robot = [1.0, 1.0, std::f32::consts::PI, config.v_max as f32];
    agent_names(config.followers)
        .iter()
        .enumerate()
        .map(|(k, &name)| {
            let seen = if k == PROSOCIAL { robots } else { 1 };
            let mut scale = robot.repeat(seen);
            if k == PROSOCIAL && config.doorway.enabled {
                scale.extend([1.0; doorway::OBSERVED]);
            }
            if k != PROSOCIAL && config.grip_sense {
                // The link's direction (a unit vector) and its stretch (m, a tenth of one).
                scale.extend([1.0, 1.0, 0.1]);
            }
            AgentSpec {
                name,
                observation_size: scale.len(),
                action_count: n,
                observation_scale: scale,
            }
        })
        .collect()
}

/// Checks a joint action and decodes each agent's action into its increment `(a^v, a^w)`, the
/// one a broken robot performs instead where `malfunction` is on; the first `robots` entries
/// of the result are the team's.
pub fn decode_joint_action(
    config: &TransportConfig,
    malfunction: &Malfunction,
    actions: &[usize],
) -> Result<[Increment; MAX_ROBOTS], EnvError> {
    let robots = config.robots();
    if actions.len() != robots {
        return Err(EnvError::WrongArity {
            expected: robots,
            got: actions.len(),
        });
    }
    let set = config.actions;
    let mut increments = [Increment::default(); MAX_ROBOTS];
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

/// Values a follower feels at its grip with `grip_sense`.
pub const GRIP_SENSED: usize = 3;

/// What an agent observes beyond the robots' states: the episode's doorway (P) and, with
/// `grip_sense`, the formation whose link to P each follower feels.
#[derive(Debug, Clone, Copy, Default)]
pub struct Senses<'a> {
    /// The doorway, whose jambs P sees.
    pub door: Option<&'a Door>,
    /// The formation, with `grip_sense` (`None`: the followers feel nothing).
    pub grip: Option<&'a Formation>,
}

/// Writes agent `agent`'s observation of the robots `[P, I_1, ..]` into `out`:
/// `o^P = (s^P, s^I_1, .., jambs)` (the jambs in P's frame, through a doorway),
/// `o^I_j = (s^I_j, grip_j)`, where with `grip_sense`
/// `grip_j = (cos φ_j, sin φ_j, ‖p^P - p^j‖ - σ_0j)`, `φ_j` the direction from the follower
/// to P in the follower's own frame: the object's link at its grip, and its stretch.
pub fn observe(robots: &[RobotState], senses: Senses<'_>, agent: usize, out: &mut [f32]) {
    let door = senses.door;
    let own = |k: usize, out: &mut [f32]| {
        for (o, v) in out.iter_mut().zip(robots[k].to_array()) {
            *o = v as f32;
        }
    };
    if agent == PROSOCIAL {
        let seen = 4 * robots.len();
        for (k, chunk) in out[..seen].chunks_exact_mut(4).enumerate() {
            own(k, chunk);
        }
        if let Some(d) = door {
            d.observe(&robots[PROSOCIAL], &mut out[seen..seen + doorway::OBSERVED]);
        }
    } else {
        own(agent, &mut out[..4]);
        if let Some(formation) = senses.grip {
            let (p, me) = (&robots[PROSOCIAL], &robots[agent]);
            let (dx, dy) = (p.x - me.x, p.y - me.y);
            let phi = dy.atan2(dx) - me.theta;
            let sigma = formation
                .pairs()
                .iter()
                .find(|&&(a, b, _)| a == PROSOCIAL && b == agent)
                .map_or(0.0, |&(_, _, s)| s);
            out[4] = phi.cos() as f32;
            out[5] = phi.sin() as f32;
            out[6] = (dx.hypot(dy) - sigma) as f32;
        }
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
