//! The cooperative object transport task (paper sections III and V): unicycles P and I carry
//! an object of length `σ`; P observes both robots, I only itself. With `env.followers = k`,
//! k introspective robots follow P in a formation (`env/formation.rs`), each observing itself.

use super::api::{AgentSpec, EnvError, MultiAgentEnv, Outcome, StepStatus};
use super::config::TransportConfig;
use super::dynamics::{Noise, RobotState};
use super::malfunction::Malfunction;
use super::task::{EnvRngs, TaskScorer};
use crate::checkpoint::{StateError, StateReader, StateWriter};
use crate::error::ConfigError;

pub use super::task::{EpisodeOutcome, INTROSPECTIVE, PROSOCIAL, StepInfo};

/// The kinematic transport environment of eqs. 1-4.
#[derive(Debug, Clone)]
pub struct TransportEnv {
    config: TransportConfig,
    agents: Vec<AgentSpec>,
    robots: Vec<RobotState>,
    scorer: TaskScorer,
    done: bool,
    rngs: EnvRngs,
    malfunction: Malfunction,
    /// The training episode the trainer said begins (for the doorway's curriculum; `None`
    /// outside training).
    episode: Option<usize>,
}

impl TransportEnv {
    /// A new environment; its randomness streams come from `seed`. Call [`MultiAgentEnv::reset`]
    /// before the first step.
    pub fn new(config: TransportConfig, seed: u64) -> Result<Self, ConfigError> {
        config.validate()?;
        Ok(Self {
            malfunction: Malfunction::new(&config.malfunction, &config.actions)?,
            agents: super::task::agent_specs(&config),
            robots: vec![RobotState::default(); config.robots()],
            scorer: TaskScorer::new(&config),
            config,
            done: true,
            rngs: EnvRngs::new(seed),
            episode: None,
        })
    }

    /// Diagnostics of the last step (or of the reset, before any step).
    pub fn info(&self) -> &StepInfo {
        self.scorer.info()
    }

    /// The task's configuration.
    pub fn config(&self) -> &TransportConfig {
        &self.config
    }

    /// Switches the configured malfunction on or off (the trainer does, by episode).
    pub fn set_malfunctioning(&mut self, on: bool) {
        self.malfunction.set_active(on);
    }

    /// Whether the configured malfunction is on.
    pub fn malfunctioning(&self) -> bool {
        self.malfunction.is_active()
    }

    /// The robots' states, `[P, I]` (`[P, I_1, .., I_k]` with more followers).
    pub fn robots(&self) -> &[RobotState] {
        &self.robots
    }

    /// Places the robots (for tests, inspection and replaying recorded states) and starts a
    /// fresh episode from there, through the doorway the last reset drew.
    ///
    /// # Panics
    /// If `robots` does not hold one state per robot of the team.
    pub fn set_robots(&mut self, robots: &[RobotState]) {
        assert_eq!(robots.len(), self.robots.len(), "one state per robot");
        self.robots.copy_from_slice(robots);
        // The last reset's door; before any reset, the configured one with its gap unmoved:
        // nothing is drawn, so the episodes after it start as they would have.
        let door = self.scorer.door().copied().or_else(|| {
            let d = &self.config.doorway;
            d.enabled
                .then(|| super::doorway::Door::with_width(d, 0.0, d.width_at(self.episode)))
        });
        self.start_episode(door);
    }

    /// Starts an episode from the robots' states, through `door`.
    fn start_episode(&mut self, door: Option<super::doorway::Door>) {
        self.done = false;
        self.scorer.start(&self.robots, door);
    }

    /// This episode's doorway (`None` in the open task).
    pub fn door(&self) -> Option<&super::doorway::Door> {
        self.scorer.door()
    }

    fn sample_noise(&mut self) -> Noise {
        self.rngs.noise(&self.config.noise)
    }
}

impl MultiAgentEnv for TransportEnv {
    fn agents(&self) -> &[AgentSpec] {
        &self.agents
    }

    fn reset(&mut self, seed: Option<u64>) {
        if let Some(seed) = seed {
            self.rngs = EnvRngs::new(seed);
        }
        let formation = self.scorer.formation();
        super::task::sample_start(
            &self.config,
            formation,
            &mut self.rngs.init,
            &mut self.robots,
        );
        // This episode's doorway, drawn after the start poses (the open task draws nothing).
        let door = super::task::sample_door(&self.config, &mut self.rngs.init, self.episode);
        self.start_episode(door);
    }

    fn observe(&self, agent: usize, out: &mut [f32]) {
        let senses = super::task::Senses {
            door: self.scorer.door(),
            grip: self.config.grip_sense.then(|| self.scorer.formation()),
        };
        super::task::observe(&self.robots, senses, agent, out);
    }

    fn step(&mut self, actions: &[usize], rewards: &mut [f64]) -> Result<StepStatus, EnvError> {
        if self.done {
            return Err(EnvError::EpisodeOver);
        }
        let increments =
            super::task::decode_joint_action(&self.config, &self.malfunction, actions)?;
        let (dt, v_max) = (self.config.dt, self.config.v_max);
        let n = self.robots.len();
        for (k, increment) in increments[..n].iter().enumerate() {
            let noise = self.sample_noise();
            self.robots[k] = self.robots[k].step(*increment, noise, dt, v_max); // eqs. 1-4
        }

        let status = self
            .scorer
            .score(&self.config, &self.robots, &increments[..n], rewards);
        self.done = status.done();
        Ok(status)
    }

    fn outcome(&self) -> Outcome {
        super::task::outcome_of(self.scorer.info())
    }

    fn team_return(&self, returns: &[f64]) -> f64 {
        self.config.reward.reported(returns)
    }

    fn begin_episode(&mut self, episode: usize) {
        self.episode = Some(episode);
        let broken = self.config.malfunction.active_after(episode);
        self.malfunction.set_active(broken);
    }

    fn continues_streams(&self) -> bool {
        true
    }

    /// Saves the generator states (between episodes, that is all the environment's state).
    fn save_state(&self, w: &mut StateWriter) {
        self.rngs.save(w);
    }

    fn load_state(&mut self, r: &StateReader) -> Result<(), StateError> {
        self.rngs.load(r)
    }
}
