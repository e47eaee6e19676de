//! The transport task on the physics simulator: the same agents, observations, rewards and
//! success conditions as the kinematic [`slicc::env::TransportEnv`], with the robots moved by
//! [`RobotWorld`] instead of eqs. 1-4.
//!
//! One decision step (`dt`, 0.1 s): each agent's action is decoded as in the kinematic task;
//! its linear increment accumulates into the commanded speed as eq. 4 does (clamped to
//! `v_max`), its angular action is the commanded turn rate, as in eq. 3. The commands, scaled
//! by `env.physics.scaling`, go to the robots' drivers, and the world advances
//! `dt / physics.step` physics steps. The state the task scores is read off the bodies
//! (velocity divided by the scaling), and the observations add the configured noise to it as
//! measurement noise (in the kinematic task the same noise enters the dynamics).

use slicc::ConfigError;
use slicc::env::dynamics::{RobotState, wrap_angle};
use slicc::env::task::{self, EnvRngs, StepInfo, TaskScorer, sample_start};
use slicc::env::{
    AgentSpec, EnvError, Malfunction, MultiAgentEnv, Outcome, StepStatus, TransportConfig,
    TransportTask,
};

use slicc::checkpoint::{StateError, StateReader, StateWriter};

use crate::drive::Twist;
use crate::world::RobotWorld;

/// The cooperative-transport task on rigid bodies.
pub struct PhysicsEnv {
    config: TransportConfig,
    agents: Vec<AgentSpec>,
    world: RobotWorld,
    /// The speed each policy has commanded (policy units): eq. 4 without noise.
    commanded: Vec<f64>,
    /// The scored state `[P, I]` (`[P, I_1, ..]`, policy units), read off the bodies after
    /// each step.
    robots: Vec<RobotState>,
    /// What the agents observe: `robots` plus measurement noise.
    observed: Vec<RobotState>,
    scorer: TaskScorer,
    done: bool,
    rngs: EnvRngs,
    /// The config's malfunction, switched on by the trainer (as in the kinematic task).
    malfunction: Malfunction,
}

impl std::fmt::Debug for PhysicsEnv {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PhysicsEnv")
            .field("robot", &self.config.physics.robot.name)
            .field("robots", &self.robots)
            .finish_non_exhaustive()
    }
}

impl PhysicsEnv {
    /// A new environment; its randomness streams come from `seed` (the same streams as the
    /// kinematic task's, so both start their episodes from the same poses).
    pub fn new(config: TransportConfig, seed: u64) -> Result<Self, ConfigError> {
        config.validate()?;
        if config.doorway.enabled {
            return Err(ConfigError::Inconsistent {
                field: "env.doorway.enabled".into(),
                reason: "is true, but the physics simulator has no walls yet: train the \
                         doorway on the kinematic model (env.simulator = \"kinematic\")"
                    .into(),
            });
        }
        let n = config.robots();
        let world = RobotWorld::new(&config.physics, &vec![RobotState::default(); n], None);
        Ok(Self {
            malfunction: Malfunction::new(&config.malfunction, &config.actions)?,
            agents: task::agent_specs(&config),
            scorer: TaskScorer::new(&config),
            config,
            world,
            commanded: vec![0.0; n],
            robots: vec![RobotState::default(); n],
            observed: vec![RobotState::default(); n],
            done: true,
            rngs: EnvRngs::new(seed),
        })
    }

    /// Places the robots at `robots` (at rest, the object between them) and starts an episode.
    ///
    /// # Panics
    /// If `robots` does not hold one state per robot of the team.
    pub fn set_robots(&mut self, robots: &[RobotState]) {
        assert_eq!(robots.len(), self.robots.len(), "one state per robot");
        self.world = RobotWorld::new(&self.config.physics, robots, Some(self.config.sigma));
        self.commanded.fill(0.0);
        self.done = false;
        self.read_state();
        self.scorer.start(&self.robots, None);
    }

    fn read_state(&mut self) {
        let k_v = self.config.physics.scaling.linear;
        for k in 0..self.robots.len() {
            let mut s = self.world.body(k).robot_state();
            s.v /= k_v;
            self.robots[k] = s;
            let noise = self.rngs.noise(&self.config.noise);
            self.observed[k] = RobotState {
                x: s.x + noise.x,
                y: s.y + noise.y,
                theta: wrap_angle(s.theta + noise.theta),
                v: s.v + noise.v,
            };
        }
    }
}

impl MultiAgentEnv for PhysicsEnv {
    fn agents(&self) -> &[AgentSpec] {
        &self.agents
    }

    fn reset(&mut self, seed: Option<u64>) {
        if let Some(seed) = seed {
            self.rngs = EnvRngs::new(seed);
        }
        // The world is rebuilt per episode anyway; the start poses are one more small vector.
        let mut start = vec![RobotState::default(); self.robots.len()];
        sample_start(
            &self.config,
            self.scorer.formation(),
            &mut self.rngs.init,
            &mut start,
        );
        self.set_robots(&start);
    }

    fn observe(&self, agent: usize, out: &mut [f32]) {
        let senses = task::Senses {
            door: None,
            grip: self.config.grip_sense.then(|| self.scorer.formation()),
        };
        task::observe(&self.observed, senses, agent, out);
    }

    fn step(&mut self, actions: &[usize], rewards: &mut [f64]) -> Result<StepStatus, EnvError> {
        if self.done {
            return Err(EnvError::EpisodeOver);
        }
        let increments = task::decode_joint_action(&self.config, &self.malfunction, actions)?;
        let scaling = self.config.physics.scaling;
        let v_max = self.config.v_max;
        let n = self.robots.len();
        for (k, inc) in increments[..n].iter().enumerate() {
            // eq. 4's accumulation, on the command: v_cmd' = clamp(v_cmd + a^v).
            self.commanded[k] = (self.commanded[k] + inc.linear).clamp(-v_max, v_max);
            self.world.command(
                k,
                Twist {
                    linear: scaling.linear * self.commanded[k],
                    angular: scaling.angular * inc.angular,
                },
            );
        }
        for _ in 0..self.config.physics.substeps(self.config.dt) {
            self.world.step();
        }
        self.read_state();
        let status = self
            .scorer
            .score(&self.config, &self.robots, &increments[..n], rewards);
        self.done = status.done();
        Ok(status)
    }

    fn outcome(&self) -> Outcome {
        task::outcome_of(self.scorer.info())
    }

    fn team_return(&self, returns: &[f64]) -> f64 {
        self.config.reward.reported(returns)
    }

    fn begin_episode(&mut self, episode: usize) {
        let broken = self.config.malfunction.active_after(episode);
        self.malfunction.set_active(broken);
    }

    fn continues_streams(&self) -> bool {
        true
    }

    fn save_state(&self, w: &mut StateWriter) {
        self.rngs.save(w);
    }

    fn load_state(&mut self, r: &StateReader) -> Result<(), StateError> {
        self.rngs.load(r)
    }
}

impl TransportTask for PhysicsEnv {
    fn info(&self) -> &StepInfo {
        self.scorer.info()
    }

    fn config(&self) -> &TransportConfig {
        &self.config
    }

    fn robots(&self) -> &[RobotState] {
        &self.robots
    }

    fn set_malfunctioning(&mut self, on: bool) {
        self.malfunction.set_active(on);
    }

    fn malfunctioning(&self) -> bool {
        self.malfunction.is_active()
    }

    fn object_pose(&self) -> Option<[f64; 3]> {
        self.world.object_pose()
    }
}
