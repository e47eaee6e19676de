//! Algorithm 1's outer loop (lines 2-13) for any task: one call, one episode, with the
//! exploration schedule and episode bookkeeping. Owns the environment and the learner.

use std::sync::Arc;

use super::config::RunConfig;
use super::episode::{EpisodeError, EpisodeRunner};
use super::metrics::EpisodeRecord;
use crate::checkpoint::{StateError, StateReader, StateWriter};
use crate::env::{self, EnvFactory, MultiAgentEnv, RoleView};
use crate::error::ConfigError;
use crate::learn::{self, Learner, LearnerKind};
use crate::rng::{self, Stream};

/// Where a run's environments come from: the built-in tasks, by `task.name` (the transport
/// task, `"transport"`, its settings `[env]`, on the simulators handed in; EPyMARL's matrix
/// games, `"matrix"`), or a factory of the user's own task. The default builds the built-in
/// tasks with the kinematic model only; `EnvSource::Builtin(slicc_physics::simulators())`
/// adds the physics simulator.
#[derive(Clone)]
pub enum EnvSource {
    /// The built-in task `task.name` names: the transport task (on the kinematic model or,
    /// where these simulators have it, the physics simulator) or [`env::matrix_task`].
    Builtin(env::Simulators),
    /// A user's task, seen through [`RoleView`] (leader first) by `[task]`'s settings.
    Factory(Arc<dyn EnvFactory>),
}

impl std::fmt::Debug for EnvSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Builtin(_) => "EnvSource::Builtin(..)",
            Self::Factory(_) => "EnvSource::Factory(..)",
        })
    }
}

impl Default for EnvSource {
    fn default() -> Self {
        Self::Builtin(env::Simulators::KINEMATIC)
    }
}

impl EnvSource {
    /// The simulators the transport task is built on (the kinematic model only for a
    /// user's factory, which builds no transport task).
    pub fn simulators(&self) -> env::Simulators {
        match self {
            Self::Builtin(simulators) => *simulators,
            Self::Factory(_) => env::Simulators::KINEMATIC,
        }
    }

    /// A source from a user's factory.
    pub fn factory(factory: impl EnvFactory + 'static) -> Self {
        Self::Factory(Arc::new(factory))
    }

    /// An environment of `config`'s task, its randomness from `seed`. A task other than the
    /// transport task is seen with the leader first; its agents are not yet checked against
    /// the run's record.
    pub fn build(
        &self,
        config: &RunConfig,
        seed: u64,
    ) -> Result<Box<dyn MultiAgentEnv>, ConfigError> {
        match self {
            Self::Builtin(simulators) if config.task.is_transport() => {
                Ok(simulators.build(&config.env, seed)?)
            }
            Self::Factory(_) if config.task.is_transport() => Err(ConfigError::Inconsistent {
                field: "task.name".into(),
                reason: "is \"transport\", the built-in task, but a factory was given: set \
                         task.name to your task's name"
                    .into(),
            }),
            _ => Ok(Box::new(RoleView::new(
                self.task(&config.task, seed)?,
                &config.task,
            )?)),
        }
    }

    /// The task (not the transport task) as it acts, before [`RoleView`] orders its agents.
    fn task(
        &self,
        task: &env::TaskConfig,
        seed: u64,
    ) -> Result<Box<dyn MultiAgentEnv>, ConfigError> {
        match self {
            Self::Factory(f) => f.build(&task.args, seed),
            Self::Builtin(_) if task.name == env::matrix_task::NAME => Ok(Box::new(
                env::matrix_task::MatrixTask::from_args(&task.args)?,
            )),
            Self::Builtin(_) => Err(ConfigError::Inconsistent {
                field: "task.name".into(),
                reason: format!(
                    "is {:?}, a task of your own: the program that trains, resumes or evaluates \
                     it hands the trainer its factory (Trainer::with_source, Run::create_with, \
                     Run::resume_with: docs/custom-tasks.md; from Python, slicc.train(env=...), and \
                     a sweep or benchmark grid of Python environments with python -m \
                     slicc.benchmark run or python -m slicc.ray_sweep); the built-in tasks \
                     are \"transport\" and \"matrix\"",
                    crate::error::shown(&task.name)
                ),
            }),
        }
    }

    /// `config` with its task's agents recorded (`task.agents`), from a freshly built
    /// environment, or checked against that record where the config has one: a run's files
    /// then describe its networks without the program that built its task. An
    /// `task.leader_observes = "auto"` is resolved here ([`env::LeaderObserves::resolve`]).
    pub fn record_agents(&self, config: &mut RunConfig) -> Result<(), ConfigError> {
        if config.task.is_transport() {
            return Ok(());
        }
        let task = self.task(&config.task, 0)?;
        // `leader_observes = "auto"` made definite, and recorded: the centralized learner's P
        // observes the task's state where it has one.
        config.task.leader_observes = config
            .task
            .leader_observes
            .resolve(config.learner, task.state_spec().is_some());
        let view = RoleView::new(task, &config.task)?;
        let found = view.recorded().to_vec();
        if config.task.agents.is_empty() {
            config.task.agents = found;
            // The state is part of the record only for a learner that trains on it.
            if config.learner.trains_on_state() {
                config.task.state = view.state_spec().cloned();
            }
        } else if let Some(recorded) = &config.task.state
            && view.state_spec().map(|s| s.size) != Some(recorded.size)
        {
            // A run that recorded no state (one from before states were recorded) keeps
            // none: its mixer was built on P's view.
            return Err(ConfigError::Inconsistent {
                field: "task.state".into(),
                reason: format!(
                    "the run recorded a global state of {} values, but task {:?} now has {}: \
                     the task changed since the run started",
                    recorded.size,
                    config.task.name,
                    view.state_spec()
                        .map_or("none".to_owned(), |s| format!("{} values", s.size))
                ),
            });
        } else if config.task.agents != found {
            let (recorded, now) = (describe(&config.task.agents), describe(&found));
            // Where only the observation scales differ, the sizes read the same: say so.
            let reason = if recorded == now {
                format!(
                    "task {:?} now gives its agents other observation scales than the run \
                     recorded ({recorded}): the task's observation spaces changed since the run \
                     started",
                    config.task.name
                )
            } else {
                format!(
                    "the run recorded {recorded}, but task {:?} now has {now}: the task changed \
                     since the run started",
                    config.task.name
                )
            };
            return Err(ConfigError::Inconsistent {
                field: "task.agents".into(),
                reason,
            });
        }
        config.check_shape(&config.task.recorded_specs())
    }
}

/// `P (leader) 8 values, 5 actions; I 4 values, 5 actions`.
fn describe(agents: &[env::RecordedAgent]) -> String {
    agents
        .iter()
        .map(|a| {
            format!(
                "{} as {} ({} values, {} actions)",
                a.name, a.role, a.observation_size, a.action_count
            )
        })
        .collect::<Vec<_>>()
        .join("; ")
}

/// Refuses a replay buffer larger than the memory this machine has available, before
/// allocating it (an allocation that fails aborts the process). Where the available memory
/// cannot be read (not Linux), nothing is checked.
pub(crate) fn check_memory(
    config: &RunConfig,
    agents: &[crate::env::AgentSpec],
) -> Result<(), ConfigError> {
    match available_memory_bytes() {
        Some(available) => check_memory_within(config, agents, available),
        None => Ok(()),
    }
}

/// Bytes the learner's networks take: every network's parameters (found by building the
/// learner with one hidden unit, which costs nothing, and counting at `learn.hidden`) in six
/// f32 copies: online, target, policy average, gradient and Adam's two moments; and for a
/// learner that trains on the task's state, QMIX's mixer on that state, counted from its
/// shape (building it would allocate it).
fn network_bytes(config: &RunConfig, agents: &[crate::env::AgentSpec]) -> f64 {
    let mut tiny = config.learn.clone();
    tiny.hidden = 1;
    tiny.replay_capacity = tiny.replay_capacity.min(tiny.batch_size.max(1));
    let learner = learn::build(config.learner, &tiny, agents, 0);
    let mixer = match &config.task.state {
        Some(s) if config.learner.trains_on_state() => crate::nn::MixerShape {
            agents: agents.len(),
            state: s.size,
            embed: learn::qmix::MIXING_EMBED,
        }
        .parameter_count() as f64,
        _ => 0.0,
    };
    let params: f64 = learner
        .networks()
        .iter()
        .map(|(_, net)| {
            let shape = net.shape();
            crate::nn::MlpShape {
                hidden: config.learn.hidden,
                ..shape
            }
            .parameter_count() as f64
        })
        .sum();
    (params + mixer) * 4.0 * 6.0
}

/// [`check_memory`] against `available` bytes.
fn check_memory_within(
    config: &RunConfig,
    agents: &[crate::env::AgentSpec],
    available: f64,
) -> Result<(), ConfigError> {
    let mut obs: Vec<usize> = agents.iter().map(|a| a.observation_size).collect();
    // A task's global state, stored with each transition by a learner that trains on it.
    if config.learner.trains_on_state() {
        obs.extend(config.task.state.as_ref().map(|s| s.size));
    }
    // The replay buffer, and one 16-byte bootstrap-cache slot per transition and network (at
    // most one network per agent).
    let per_slot = learn::ReplayBuffer::bytes_per_transition(&obs) + agents.len() * 16;
    let replay = config.learn.replay_capacity as f64 * per_slot as f64;
    let networks = network_bytes(config, agents);
    let gb = |b: f64| b / 1e9;
    if networks > available {
        return Err(ConfigError::out_of_range(
            "learn.hidden",
            config.learn.hidden,
            &format!(
                "smaller on this machine: the networks would need {:.1} GB (their weights, \
                 target, policy average, gradient and Adam moments) and {:.1} GB are available",
                gb(networks),
                gb(available)
            ),
        ));
    }
    if replay + networks > available {
        return Err(ConfigError::out_of_range(
            "learn.replay_capacity",
            config.learn.replay_capacity,
            &format!(
                "at most {} on this machine: the replay buffer would need {:.1} GB beside the \
                 networks' {:.1} GB, and {:.1} GB are available",
                ((available - networks) / per_slot as f64) as u64,
                gb(replay),
                gb(networks),
                gb(available)
            ),
        ));
    }
    Ok(())
}

/// What this process may still allocate: the least of the machine's `MemAvailable`, the
/// address-space limit (`ulimit -v`) less what the process already maps, and the cgroup's
/// `memory.max` less its `memory.current`.
fn available_memory_bytes() -> Option<f64> {
    let mut found: Vec<f64> = Vec::new();
    let read = |p: &str| std::fs::read_to_string(p).ok();
    if let Some(info) = read("/proc/meminfo")
        && let Some(line) = info.lines().find(|l| l.starts_with("MemAvailable:"))
        && let Some(kb) = line
            .split_whitespace()
            .nth(1)
            .and_then(|v| v.parse::<f64>().ok())
    {
        found.push(kb * 1024.0);
    }
    if let Some(limits) = read("/proc/self/limits")
        && let Some(line) = limits.lines().find(|l| l.starts_with("Max address space"))
        && let Some(limit) = line
            .split_whitespace()
            .nth(3)
            .and_then(|v| v.parse::<f64>().ok())
    {
        let mapped = read("/proc/self/status")
            .and_then(|s| {
                let line = s.lines().find(|l| l.starts_with("VmSize:"))?.to_owned();
                line.split_whitespace().nth(1)?.parse::<f64>().ok()
            })
            .map_or(0.0, |kb| kb * 1024.0);
        found.push((limit - mapped).max(0.0));
    }
    if let (Some(max), Some(current)) = (
        read("/sys/fs/cgroup/memory.max").and_then(|v| v.trim().parse::<f64>().ok()),
        read("/sys/fs/cgroup/memory.current").and_then(|v| v.trim().parse::<f64>().ok()),
    ) {
        found.push((max - current).max(0.0));
    }
    found.into_iter().reduce(f64::min)
}

/// A training run in memory: a pure function of its [`RunConfig`].
pub struct Trainer {
    config: RunConfig,
    source: EnvSource,
    env: Box<dyn MultiAgentEnv>,
    /// Each episode's reset seed derives from this where the task does not continue its
    /// streams across episodes ([`MultiAgentEnv::continues_streams`]).
    episode_seed_base: u64,
    learner: Box<dyn Learner>,
    runner: EpisodeRunner,
    episode: usize,
    total_steps: u64,
    /// `SLICC_KILL_AT_STEP` (crash tests only; see [`crate::fault`]).
    kill_at_step: Option<u64>,
}

impl Trainer {
    /// A fresh run of a built-in task on the kinematic model (validates the config); for the
    /// physics simulator or a task of your own, [`Trainer::with_source`].
    pub fn new(config: RunConfig) -> Result<Self, ConfigError> {
        Self::with_source(config, EnvSource::default())
    }

    /// A fresh run of the task `source` builds (validates the config; records a user's
    /// task's agents in it, or checks them against its record).
    pub fn with_source(mut config: RunConfig, source: EnvSource) -> Result<Self, ConfigError> {
        config.validate()?;
        source.record_agents(&mut config)?;
        let env = source.build(&config, config.seed)?;
        check_memory(&config, env.agents())?;
        // The state the run recorded (none for a run recorded before states were).
        let learner = learn::build_with_state(
            config.learner,
            &config.learn,
            env.agents(),
            config.task.state.as_ref(),
            config.seed,
        );
        let runner = EpisodeRunner::new(env.as_ref());
        let episode_seed_base = rand::Rng::next_u64(&mut rng::stream(config.seed, Stream::EnvInit));
        Ok(Self {
            config,
            source,
            env,
            episode_seed_base,
            learner,
            runner,
            episode: 0,
            total_steps: 0,
            kill_at_step: crate::fault::kill_at_step(),
        })
    }

    /// The configuration (with a user's task's agents recorded).
    pub fn config(&self) -> &RunConfig {
        &self.config
    }

    /// Where the environments come from.
    pub fn source(&self) -> &EnvSource {
        &self.source
    }

    /// Episodes completed.
    pub fn episode(&self) -> usize {
        self.episode
    }

    /// Environment steps so far.
    pub fn total_steps(&self) -> u64 {
        self.total_steps
    }

    /// All episodes done (or the step budget, `steps`, reached).
    pub fn is_done(&self) -> bool {
        let steps = self.config.steps;
        self.episode >= self.config.episodes || (steps > 0 && self.total_steps >= steps)
    }

    /// The learner.
    pub fn learner(&self) -> &dyn Learner {
        self.learner.as_ref()
    }

    /// Runs the next training episode.
    pub fn train_episode(&mut self) -> Result<EpisodeRecord, EpisodeError> {
        let epsilon = self.config.explore.epsilon(self.episode);
        self.env.begin_episode(self.episode);
        let reset_seed = (!self.env.continues_streams())
            .then(|| rng::episode_seed(self.episode_seed_base, self.episode as u64));
        self.learner
            .set_learning_rate(self.config.learn.learning_rate_at(self.episode));
        let (kill_at, steps_before, episode) = (self.kill_at_step, self.total_steps, self.episode);
        let mut t = 0;
        let s = self.runner.run_from(
            self.env.as_mut(),
            reset_seed,
            self.learner.as_mut(),
            epsilon,
            true,
            |_, _, _| {
                t += 1;
                if kill_at == Some(steps_before + t) {
                    crate::fault::die(&format!(
                        "killed at environment step {}, step {t} of episode {}",
                        steps_before + t,
                        episode + 1
                    ));
                }
            },
        )?;
        self.episode += 1;
        self.total_steps += s.length as u64;
        let outcome = self.env.outcome();
        let conditions = outcome.conditions.unwrap_or_default();
        // With k followers, `reward_i` and `td_loss_i` are over all of them: the sum of
        // their rewards, the mean of their networks' losses.
        let robots = self.env.agents().len();
        let followers = (robots - 1) as f64;
        let (td_loss_p, td_loss_i, td_loss_c) = match self.config.learner {
            // One team loss: the centralized network's, or QMIX's through its mixer.
            LearnerKind::Centralized | LearnerKind::Qmix => (f64::NAN, f64::NAN, s.mean_losses[0]),
            _ => {
                let loss_i = s.mean_losses[1..robots].iter().sum::<f64>() / followers;
                (s.mean_losses[0], loss_i, f64::NAN)
            }
        };
        Ok(EpisodeRecord {
            episode: self.episode,
            length: s.length,
            total_steps: self.total_steps,
            updates: s.updates,
            reward_p: s.rewards[0],
            reward_i: s.rewards[1..robots].iter().sum(),
            reward: self.env.team_return(&s.rewards[..robots]),
            has_success: outcome.success.is_some(),
            success: outcome.success.unwrap_or(false),
            has_conditions: outcome.conditions.is_some(),
            kept_formation: conditions[0],
            reached_target: conditions[1],
            long_enough: conditions[2],
            terminated: s.terminated,
            epsilon,
            td_loss_p,
            td_loss_i,
            td_loss_c,
        })
    }

    /// Greedy evaluation of the current learner on the run's fixed evaluation set (the
    /// evaluation stream of the run's seed). Uses no training randomness: training continues
    /// exactly as if it had not happened. The robots are as the next training episode will
    /// meet them: broken from the episode a configured malfunction starts after. The policy
    /// weights act (`learn.policy_average`), as they will from the saved weights.
    pub fn evaluate(
        &mut self,
        episodes: usize,
    ) -> Result<super::eval::EvalReport, super::eval::EvalError> {
        if self.config.task.is_transport() {
            let (report, _) = super::eval::evaluate(
                &self.source.simulators(),
                &self.config.env,
                self.learner.as_mut(),
                episodes,
                self.config.seed,
                self.episode,
            )?;
            return Ok(report);
        }
        super::eval::evaluate_task(
            &self.config,
            &self.source,
            self.learner.as_mut(),
            episodes,
            self.episode,
        )
    }

    /// Everything needed to continue exactly from here.
    pub fn save_state(&self) -> StateWriter {
        let mut w = StateWriter::new();
        w.value("run.episode", &self.episode);
        w.value("run.total_steps", &self.total_steps);
        w.value("run.config", &self.config);
        self.env.save_state(&mut w);
        self.learner.save_state(&mut w);
        w
    }

    /// Restores a state saved by [`Trainer::save_state`] from a run of the same config
    /// (the episode budget may differ).
    pub fn load_state(&mut self, r: &StateReader) -> Result<(), StateError> {
        // A checkpoint from an earlier version is read as `RunConfig::load_run` reads its
        // config.toml.
        let raw: serde_json::Value = r.value("run.config")?;
        let mut saved: RunConfig = r.value("run.config")?;
        saved.keep_earlier_behaviour(|field| raw["learn"].get(field).is_some());
        let mut mine = self.config.clone();
        mine.episodes = saved.episodes;
        if saved != mine {
            return Err(StateError::Entry {
                source_name: "checkpoint".into(),
                name: "run.config".into(),
                problem:
                    "differs from the run's config.toml: the checkpoint belongs to another run"
                        .into(),
            });
        }
        self.episode = r.value("run.episode")?;
        self.total_steps = r.value("run.total_steps")?;
        self.env.load_state(r)?;
        self.learner.load_state(r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_replay_buffer_beyond_the_available_memory_is_refused_with_what_fits() {
        let mut config = RunConfig::default();
        let agents = crate::env::task::agent_specs(&config.env);
        let obs = [agents[0].observation_size, agents[1].observation_size];
        let per_slot = (learn::ReplayBuffer::bytes_per_transition(&obs) + 32) as f64;
        let networks = network_bytes(&config, &agents);
        // SLiCC's P (8 inputs, 1024 hidden, 81 outputs) and I (4, 1024, 9), six copies each.
        let params = (8 * 1024 + 1024 + 1024 * 81 + 81) + (4 * 1024 + 1024 + 1024 * 9 + 9);
        assert_eq!(networks, (params * 24) as f64);
        // 4 GB available: 100 000 transitions fit, 100 million do not.
        let available = 4e9;
        check_memory_within(&config, &agents, available).unwrap();
        config.learn.replay_capacity = 100_000_000;
        let msg = check_memory_within(&config, &agents, available)
            .unwrap_err()
            .to_string();
        let fits = ((available - networks) / per_slot) as u64;
        assert!(msg.contains("learn.replay_capacity"), "{msg}");
        assert!(
            msg.contains(&format!("at most {fits} on this machine")),
            "{msg}"
        );
        assert!(msg.contains("4.0 GB are available"), "{msg}");
        // Exactly what fits is accepted.
        config.learn.replay_capacity = fits as usize;
        check_memory_within(&config, &agents, available).unwrap();
    }

    #[test]
    fn networks_beyond_the_available_memory_are_refused_before_any_is_built() {
        // Three followers and 65 536 hidden units: P alone has 65 536 x 6561 outputs, about
        // 10 GB in its six copies.
        let mut config = RunConfig::default();
        config.env.followers = 3;
        config.learn.hidden = 65_536;
        let agents = crate::env::task::agent_specs(&config.env);
        let msg = check_memory_within(&config, &agents, 4e9)
            .unwrap_err()
            .to_string();
        assert!(
            msg.contains("learn.hidden") && msg.contains("the networks would need"),
            "{msg}"
        );
    }
}
