//! A user's task seen by the learners: the leader P first, then the followers in the task's
//! order; P observes its own observation followed by each follower's (as the paper's P sees
//! both robots), only its own, or the task's global state; every follower only its own. With `task.reward = "team"`
//! every agent is paid the team reward. Actions and rewards are mapped back and forth, so the
//! task itself keeps its own agent order.

use super::api::{AgentSpec, EnvError, MultiAgentEnv, Outcome, StateSpec, StepStatus};
use super::custom::{LeaderObserves, RecordedAgent, TaskConfig, TaskReward};
use super::formation::MAX_ROBOTS;
use crate::checkpoint::{StateError, StateReader, StateWriter};
use crate::error::ConfigError;

/// A user's task with the leader first (see the module docs).
pub struct RoleView {
    inner: Box<dyn MultiAgentEnv>,
    /// `order[k]`: the task's index of the learners' agent `k` (`order[0]`: the leader).
    order: Vec<usize>,
    /// What P observes (`Auto` read as `All`: the trainer resolves it before).
    leader_observes: LeaderObserves,
    /// The task's `state()` error met while observing P's view of it, returned by the next
    /// `step` (`observe` cannot fail; P's view is then NaN, which the runner refuses).
    state_error: std::sync::Mutex<Option<EnvError>>,
    team_reward: bool,
    specs: Vec<AgentSpec>,
    recorded: Vec<RecordedAgent>,
    actions: Vec<usize>,
    rewards: Vec<f64>,
    /// `task.max_steps`: an episode the task has not ended by then is truncated here, so a
    /// task that never ends its episodes cannot train forever.
    max_steps: usize,
    /// Steps since the last reset.
    steps: usize,
}

impl RoleView {
    /// `inner` seen with `task`'s leader, observations and reward. Refuses a task of fewer
    /// than two or more than [`MAX_ROBOTS`] agents, an agent without actions or observations,
    /// and a leader the task does not have.
    pub fn new(inner: Box<dyn MultiAgentEnv>, task: &TaskConfig) -> Result<Self, ConfigError> {
        let agents = inner.agents();
        let names: Vec<&str> = agents.iter().map(|a| a.name).collect();
        if !(2..=MAX_ROBOTS).contains(&agents.len()) {
            return Err(ConfigError::Inconsistent {
                field: format!("task {:?}", task.name),
                reason: format!(
                    "has {} agents ({}); slicc's learners take 2 to {MAX_ROBOTS}: one leader \
                     and one to {} followers",
                    agents.len(),
                    names.join(", "),
                    MAX_ROBOTS - 1
                ),
            });
        }
        for a in agents {
            if a.action_count == 0 || a.observation_size == 0 {
                return Err(ConfigError::Inconsistent {
                    field: format!("task {:?}, agent {}", task.name, a.name),
                    reason: format!(
                        "has {} actions and {} observed values: every agent needs at least one \
                         of each",
                        a.action_count, a.observation_size
                    ),
                });
            }
            if a.observation_scale.len() != a.observation_size {
                return Err(ConfigError::Inconsistent {
                    field: format!("task {:?}, agent {}", task.name, a.name),
                    reason: format!(
                        "observation_scale has {} values for {} observed values",
                        a.observation_scale.len(),
                        a.observation_size
                    ),
                });
            }
        }
        let leader = if task.leader.is_empty() {
            0
        } else {
            names
                .iter()
                .position(|n| *n == task.leader)
                .ok_or_else(|| ConfigError::Inconsistent {
                    field: "task.leader".into(),
                    reason: format!(
                        "is {:?}, which task {:?} has no agent of: its agents are {}",
                        task.leader,
                        task.name,
                        names.join(", ")
                    ),
                })?
        };
        let order: Vec<usize> = std::iter::once(leader)
            .chain((0..agents.len()).filter(|&k| k != leader))
            .collect();
        let leader_observes = task.leader_observes.definite();
        let state_scale = match (leader_observes, inner.state_spec()) {
            (LeaderObserves::State, Some(state)) if state.scale.len() == state.size => {
                Some(state.scale.clone())
            }
            (LeaderObserves::State, Some(state)) => {
                return Err(ConfigError::Inconsistent {
                    field: format!("task {:?}, its global state", task.name),
                    reason: format!("has {} scales for {} values", state.scale.len(), state.size),
                });
            }
            (LeaderObserves::State, None) => {
                return Err(ConfigError::Inconsistent {
                    field: "task.leader_observes".into(),
                    reason: format!(
                        "is \"state\", but task {:?} has no global state \
                         (MultiAgentEnv::state_spec is None; from Python, a state_space and \
                         state()): use \"all\"",
                        task.name
                    ),
                });
            }
            _ => None,
        };
        let roles = super::task::agent_names(agents.len() - 1);
        let mut specs = Vec::with_capacity(agents.len());
        let mut recorded = Vec::with_capacity(agents.len());
        for (k, &j) in order.iter().enumerate() {
            let own = &agents[j];
            let (size, scale) = match (k, leader_observes, &state_scale) {
                (0, LeaderObserves::State, Some(scale)) => (scale.len(), scale.clone()),
                (0, LeaderObserves::All, _) => {
                    let scale: Vec<f32> = order
                        .iter()
                        .flat_map(|&m| agents[m].observation_scale.iter().copied())
                        .collect();
                    (scale.len(), scale)
                }
                _ => (own.observation_size, own.observation_scale.clone()),
            };
            specs.push(AgentSpec {
                name: roles[k],
                observation_size: size,
                action_count: own.action_count,
                observation_scale: scale.clone(),
            });
            recorded.push(RecordedAgent {
                name: own.name.to_owned(),
                role: roles[k].to_owned(),
                observation_size: size,
                action_count: own.action_count,
                observation_scale: scale,
            });
        }
        let n = agents.len();
        Ok(Self {
            inner,
            order,
            leader_observes,
            state_error: std::sync::Mutex::new(None),
            team_reward: task.reward == TaskReward::Team,
            specs,
            recorded,
            actions: vec![0; n],
            rewards: vec![0.0; n],
            max_steps: task.max_steps,
            steps: 0,
        })
    }

    /// The agents as a run's config records them (`task.agents`).
    pub fn recorded(&self) -> &[RecordedAgent] {
        &self.recorded
    }
}

impl MultiAgentEnv for RoleView {
    fn agents(&self) -> &[AgentSpec] {
        &self.specs
    }

    fn reset(&mut self, seed: Option<u64>) {
        self.steps = 0;
        self.observe_error();
        self.inner.reset(seed);
    }

    fn observe(&self, agent: usize, out: &mut [f32]) {
        if agent == 0 && self.leader_observes == LeaderObserves::State {
            if let Err(e) = self.inner.state(out) {
                out.fill(f32::NAN);
                *self.state_error.lock().unwrap_or_else(|p| p.into_inner()) = Some(e);
            }
        } else if agent == 0 && self.leader_observes == LeaderObserves::All {
            let agents = self.inner.agents();
            let mut at = 0;
            for &j in &self.order {
                let size = agents[j].observation_size;
                self.inner.observe(j, &mut out[at..at + size]);
                at += size;
            }
        } else {
            self.inner.observe(self.order[agent], out);
        }
    }

    fn step(&mut self, actions: &[usize], rewards: &mut [f64]) -> Result<StepStatus, EnvError> {
        if let Some(e) = self.observe_error() {
            return Err(e);
        }
        let n = self.order.len();
        if actions.len() != n {
            return Err(EnvError::WrongArity {
                expected: n,
                got: actions.len(),
            });
        }
        for (k, &j) in self.order.iter().enumerate() {
            self.actions[j] = actions[k];
        }
        let mut status =
            self.inner
                .step(&self.actions, &mut self.rewards)
                .map_err(|e| match e {
                    // The learners' index, not the task's.
                    EnvError::InvalidAction {
                        agent,
                        action,
                        count,
                    } => EnvError::InvalidAction {
                        agent: self.order.iter().position(|&j| j == agent).unwrap_or(agent),
                        action,
                        count,
                    },
                    e => e,
                })?;
        if self.team_reward {
            // r^g: the sum of the step's rewards, paid to every agent.
            let team: f64 = self.rewards.iter().sum();
            rewards[..n].fill(team);
        } else {
            for (k, &j) in self.order.iter().enumerate() {
                rewards[k] = self.rewards[j];
            }
        }
        self.steps += 1;
        if self.steps >= self.max_steps && !status.terminated {
            status.truncated = true; // a time limit: learners still bootstrap
        }
        Ok(status)
    }

    fn state_spec(&self) -> Option<&StateSpec> {
        self.inner.state_spec()
    }

    fn state(&self, out: &mut [f32]) -> Result<(), EnvError> {
        self.inner.state(out)
    }

    fn observe_error(&self) -> Option<EnvError> {
        let mine = self
            .state_error
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .take();
        mine.or_else(|| self.inner.observe_error())
    }

    fn outcome(&self) -> Outcome {
        self.inner.outcome()
    }

    fn team_return(&self, returns: &[f64]) -> f64 {
        if self.team_reward {
            // Every agent was paid r^g: the team's return is one agent's.
            return returns[0];
        }
        let mut theirs = vec![0.0; returns.len()];
        for (k, &j) in self.order.iter().enumerate() {
            theirs[j] = returns[k];
        }
        self.inner.team_return(&theirs)
    }

    fn begin_episode(&mut self, episode: usize) {
        self.inner.begin_episode(episode);
    }

    fn continues_streams(&self) -> bool {
        self.inner.continues_streams()
    }

    fn save_state(&self, w: &mut StateWriter) {
        self.inner.save_state(w);
    }

    fn load_state(&mut self, r: &StateReader) -> Result<(), StateError> {
        self.inner.load_state(r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Three agents `a`, `b`, `c` observing `[10k + 1, 10k + 2]` (agent `k`), each paid
    /// `k + 1` times its action plus one.
    struct Three {
        agents: Vec<AgentSpec>,
        last: Vec<usize>,
    }

    impl Three {
        fn boxed() -> Box<dyn MultiAgentEnv> {
            let spec = |name, actions| AgentSpec {
                name,
                observation_size: 2,
                action_count: actions,
                observation_scale: vec![1.0, 2.0],
            };
            Box::new(Self {
                agents: vec![spec("a", 2), spec("b", 3), spec("c", 4)],
                last: vec![],
            })
        }
    }

    impl MultiAgentEnv for Three {
        fn agents(&self) -> &[AgentSpec] {
            &self.agents
        }
        fn reset(&mut self, _seed: Option<u64>) {}
        fn observe(&self, agent: usize, out: &mut [f32]) {
            out[0] = 10.0 * agent as f32 + 1.0;
            out[1] = 10.0 * agent as f32 + 2.0;
        }
        fn step(&mut self, actions: &[usize], rewards: &mut [f64]) -> Result<StepStatus, EnvError> {
            for (k, &a) in actions.iter().enumerate() {
                if a >= self.agents[k].action_count {
                    return Err(EnvError::InvalidAction {
                        agent: k,
                        action: a,
                        count: self.agents[k].action_count,
                    });
                }
                rewards[k] = ((k + 1) * a + 1) as f64;
            }
            self.last = actions.to_vec();
            Ok(StepStatus::default())
        }
    }

    fn task(leader: &str, observes: LeaderObserves, reward: TaskReward) -> TaskConfig {
        TaskConfig {
            name: "three".into(),
            leader: leader.into(),
            leader_observes: observes,
            reward,
            ..TaskConfig::default()
        }
    }

    #[test]
    fn the_leader_comes_first_and_sees_itself_then_each_follower() {
        let mut v = RoleView::new(
            Three::boxed(),
            &task("b", LeaderObserves::All, TaskReward::Own),
        )
        .unwrap();
        let names: Vec<&str> = v.agents().iter().map(|a| a.name).collect();
        assert_eq!(names, ["P", "I1", "I2"]);
        let counts: Vec<usize> = v.agents().iter().map(|a| a.action_count).collect();
        assert_eq!(counts, [3, 2, 4]);
        assert_eq!(v.agents()[0].observation_size, 6);
        assert_eq!(
            v.agents()[0].observation_scale,
            [1.0, 2.0, 1.0, 2.0, 1.0, 2.0]
        );
        let mut p = [0.0; 6];
        v.observe(0, &mut p);
        assert_eq!(p, [11.0, 12.0, 1.0, 2.0, 21.0, 22.0]); // b, then a, then c
        let mut i2 = [0.0; 2];
        v.observe(2, &mut i2);
        assert_eq!(i2, [21.0, 22.0]);
        // Learners' order (b, a, c) to the task's (a, b, c) and back.
        let mut r = [0.0; 3];
        v.step(&[2, 1, 3], &mut r).unwrap();
        assert_eq!(r, [2.0 * 2.0 + 1.0, 1.0 + 1.0, 3.0 * 3.0 + 1.0]);
        let recorded: Vec<(&str, &str)> = v
            .recorded()
            .iter()
            .map(|a| (a.name.as_str(), a.role.as_str()))
            .collect();
        assert_eq!(recorded, [("b", "P"), ("a", "I1"), ("c", "I2")]);
        // An invalid action is named by the learners' index: the leader's is 0.
        let e = v.step(&[3, 0, 0], &mut r).unwrap_err();
        assert_eq!(
            e,
            EnvError::InvalidAction {
                agent: 0,
                action: 3,
                count: 3
            }
        );
    }

    #[test]
    fn a_leader_on_its_own_and_the_team_reward() {
        let mut v = RoleView::new(
            Three::boxed(),
            &task("", LeaderObserves::Own, TaskReward::Team),
        )
        .unwrap();
        assert_eq!(v.agents()[0].observation_size, 2);
        let mut r = [0.0; 3];
        v.step(&[1, 2, 3], &mut r).unwrap();
        let team = 2.0 + 5.0 + 10.0;
        assert_eq!(r, [team; 3]);
        assert_eq!(v.team_return(&[team, team, team]), team);
    }

    /// [`Three`] with a global state `[7, 8, 9]` (scales `[1, 2, 3]`), whose `state()` fails
    /// once `fail` is set.
    struct WithState {
        three: Box<dyn MultiAgentEnv>,
        spec: StateSpec,
        fail: bool,
    }

    impl MultiAgentEnv for WithState {
        fn agents(&self) -> &[AgentSpec] {
            self.three.agents()
        }
        fn reset(&mut self, seed: Option<u64>) {
            self.three.reset(seed);
        }
        fn observe(&self, agent: usize, out: &mut [f32]) {
            self.three.observe(agent, out);
        }
        fn step(&mut self, actions: &[usize], rewards: &mut [f64]) -> Result<StepStatus, EnvError> {
            self.fail = true;
            self.three.step(actions, rewards)
        }
        fn state_spec(&self) -> Option<&StateSpec> {
            Some(&self.spec)
        }
        fn state(&self, out: &mut [f32]) -> Result<(), EnvError> {
            if self.fail {
                return Err(EnvError::Task {
                    message: "state() raised".into(),
                });
            }
            out.copy_from_slice(&[7.0, 8.0, 9.0]);
            Ok(())
        }
    }

    #[test]
    fn a_leader_observing_the_task_state_and_its_failure() {
        let inner = Box::new(WithState {
            three: Three::boxed(),
            spec: StateSpec {
                size: 3,
                scale: vec![1.0, 2.0, 3.0],
            },
            fail: false,
        });
        let mut v =
            RoleView::new(inner, &task("b", LeaderObserves::State, TaskReward::Own)).unwrap();
        assert_eq!(v.agents()[0].observation_size, 3);
        assert_eq!(v.agents()[0].observation_scale, [1.0, 2.0, 3.0]);
        assert_eq!(v.recorded()[0].observation_size, 3);
        assert_eq!(v.agents()[1].observation_size, 2); // a follower: its own
        let mut p = [0.0; 3];
        v.observe(0, &mut p);
        assert_eq!(p, [7.0, 8.0, 9.0]);
        assert!(v.observe_error().is_none());
        let mut r = [0.0; 3];
        v.step(&[0, 0, 0], &mut r).unwrap();
        // The state fails now: P's view is NaN and the error is kept, returned once.
        v.observe(0, &mut p);
        assert!(p.iter().all(|x| x.is_nan()));
        let e = v.step(&[0, 0, 0], &mut r).unwrap_err();
        assert_eq!(e.to_string(), "the task failed: state() raised");
        assert!(v.observe_error().is_none());
    }

    #[test]
    fn a_leader_cannot_observe_a_state_the_task_lacks_and_auto_resolves() {
        let e = RoleView::new(
            Three::boxed(),
            &task("", LeaderObserves::State, TaskReward::Own),
        )
        .err()
        .unwrap()
        .to_string();
        assert!(
            e.contains("task.leader_observes") && e.contains("no global state"),
            "{e}"
        );
        use crate::learn::LearnerKind;
        let auto = LeaderObserves::Auto;
        assert_eq!(
            auto.resolve(LearnerKind::Centralized, true),
            LeaderObserves::State
        );
        assert_eq!(
            auto.resolve(LearnerKind::Centralized, false),
            LeaderObserves::All
        );
        assert_eq!(auto.resolve(LearnerKind::Qmix, true), LeaderObserves::All);
        let own = LeaderObserves::Own;
        assert_eq!(own.resolve(LearnerKind::Centralized, true), own);
    }

    #[test]
    fn a_leader_the_task_lacks_is_named_with_the_agents_it_has() {
        let e = RoleView::new(
            Three::boxed(),
            &task("d", LeaderObserves::All, TaskReward::Own),
        )
        .err()
        .unwrap()
        .to_string();
        assert!(e.contains("task.leader") && e.contains("a, b, c"), "{e}");
    }
}
