//! A task of the user's own (`examples/custom_task/task.rs`, a corridor two movers carry a
//! bench along) through the library's trainer: it learns, a killed run resumes exactly, the
//! run records its agents and refuses a task that changed, and the shapes a learner cannot
//! take are refused by name.

#[path = "../examples/custom_task/task.rs"]
mod task;

use slicc::env::{
    AgentSpec, EnvError, LeaderObserves, MultiAgentEnv, StateSpec, StepStatus, TaskArgs, TaskReward,
};
use slicc::learn::LearnerKind;
use slicc::train::{EnvSource, Run, RunConfig, Trainer, evaluate_task};

fn config(learner: LearnerKind, episodes: usize) -> RunConfig {
    let mut c = RunConfig {
        learner,
        seed: 3,
        episodes,
        ..RunConfig::default()
    };
    c.task.name = "corridor".into();
    c.task.leader = "front".into();
    if learner.learns_team_reward() {
        c.task.reward = TaskReward::Team;
    }
    c.learn.hidden = 64;
    c.learn.batch_size = 32;
    c.learn.replay_capacity = 20_000;
    c.learn.target_sync = 200; // a short task: sync the target every 200 updates
    c.learn.policy_average = 0.0; // act with the online weights (no running average)
    c.learn.scale_inputs = true; // positions 0..8 to about one unit
    c.explore.epsilon_decay = 0.98;
    c.eval.every = 0;
    c.output.checkpoint_every = 20;
    c.output.tensorboard = false;
    c
}

fn corridor() -> EnvSource {
    EnvSource::factory(|_: &TaskArgs, seed: u64| {
        Ok(Box::new(task::Corridor::new(seed)) as Box<dyn MultiAgentEnv>)
    })
}

fn temp_dir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("slicc-custom-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Trains `run` to its last episode.
fn train_to_end(mut run: Run) {
    while !run.is_done() {
        run.train_episode().unwrap();
    }
}

/// Reads one file of a run directory.
fn read(dir: &std::path::Path, file: &str) -> Vec<u8> {
    std::fs::read(dir.join(file)).unwrap()
}

/// `config` trained in one go, and again in two halves with a resume from the first half's
/// checkpoint between them; both give the same metrics and weights, byte for byte. Returns
/// the two run directories.
fn straight_and_resumed(
    name: &str,
    config: RunConfig,
    source: impl Fn() -> EnvSource,
) -> (std::path::PathBuf, std::path::PathBuf) {
    let straight = temp_dir(&format!("{name}-straight"));
    let halves = temp_dir(&format!("{name}-halves"));
    let episodes = config.episodes;
    train_to_end(Run::create_with(&straight, config.clone(), false, source()).unwrap());
    let half = RunConfig {
        episodes: episodes / 2,
        ..config
    };
    train_to_end(Run::create_with(&halves, half, false, source()).unwrap());
    let (run, info) = Run::resume_with(&halves, Some(episodes), source()).unwrap();
    assert!(info.checkpoint.is_some());
    train_to_end(run);
    assert_eq!(read(&straight, "metrics.csv"), read(&halves, "metrics.csv"));
    assert_eq!(
        read(&straight, "weights.safetensors"),
        read(&halves, "weights.safetensors")
    );
    (straight, halves)
}

#[test]
fn slicc_learns_the_corridor_through_the_trainer() {
    let mut t = Trainer::with_source(config(LearnerKind::Slicc, 300), corridor()).unwrap();
    while !t.is_done() {
        t.train_episode().unwrap();
    }
    let greedy = t.evaluate(100).unwrap();
    assert!(greedy.has_success);
    assert!(
        greedy.success_ratio >= 0.9,
        "greedy success {} after 300 episodes",
        greedy.success_ratio
    );
    // A successful episode returns 5 at the end plus 1 a cell of progress (3.5 to 4.5 of
    // them from the starts) less 0.1 a step.
    assert!(greedy.reward_mean > 8.0, "{greedy:?}");
}

#[test]
fn qmix_learns_the_corridor_on_the_team_reward() {
    // QMIX needs more episodes than SLiCC here: 0.66 greedy success after 300 (seed 3).
    let mut t = Trainer::with_source(config(LearnerKind::Qmix, 1000), corridor()).unwrap();
    while !t.is_done() {
        t.train_episode().unwrap();
    }
    let greedy = t.evaluate(100).unwrap();
    assert!(
        greedy.success_ratio >= 0.9,
        "QMIX: greedy success {} after 1000 episodes",
        greedy.success_ratio
    );
    // The mixer on the task's own state: where that state holds what P's view holds, at the
    // same scale, training is the same bit for bit.
    let source = || WithState::source(3);
    let mut s = Trainer::with_source(config(LearnerKind::Qmix, 1000), source()).unwrap();
    let mut t = Trainer::with_source(config(LearnerKind::Qmix, 1000), corridor()).unwrap();
    while !t.is_done() {
        let (a, b) = (s.train_episode().unwrap(), t.train_episode().unwrap());
        assert_eq!(format!("{a:?}"), format!("{b:?}")); // NaN losses before any update
    }
    let mut u =
        Trainer::with_source(config(LearnerKind::Qmix, 1000), WithState::source(4)).unwrap();
    while !u.is_done() {
        u.train_episode().unwrap();
    }
    // And on a state that holds more (the step count, scaled by its range of 30): it learns.
    // (Scaled by 8 like the cells, the same run reached 0.00.)
    let greedy = u.evaluate(100).unwrap();
    assert!(
        greedy.success_ratio >= 0.9,
        "QMIX on the task's state: greedy success {} after 1000 episodes",
        greedy.success_ratio
    );
}

#[test]
fn a_run_of_a_users_task_resumes_exactly_and_records_its_agents() {
    let (straight, halves) =
        straight_and_resumed("plain", config(LearnerKind::Slicc, 60), corridor);
    // Success is the task's; the transport task's three conditions are left empty.
    let metrics = String::from_utf8(read(&straight, "metrics.csv")).unwrap();
    let row: Vec<&str> = metrics.lines().nth(1).unwrap().split(',').collect();
    assert!(row[7] == "0" || row[7] == "1", "{row:?}");
    assert_eq!(&row[8..11], ["", "", ""]);

    // The config records the agents as the learner sees them, so the run loads without the
    // task: the policy acts on P's view (both movers) and the follower's (itself).
    let toml = String::from_utf8(read(&straight, "config.toml")).unwrap();
    assert!(
        toml.contains("name = \"front\"") && toml.contains("role = \"P\""),
        "{toml}"
    );
    let (loaded, learner) = slicc::train::run::load_trained(&straight).unwrap();
    let sizes: Vec<usize> = learner
        .networks()
        .iter()
        .map(|(_, n)| n.shape().input)
        .collect();
    assert_eq!(sizes, [3, 1]);
    // Evaluation through the factory, on its own seeds.
    let mut learner = learner;
    let report = evaluate_task(&loaded, &corridor(), learner.as_mut(), 10, 60).unwrap();
    assert_eq!(report.episodes, 10);

    // A task whose agents changed since the run started is refused on resume.
    let wider = EnvSource::factory(|_: &TaskArgs, _seed: u64| {
        Ok(Box::new(Wide::default()) as Box<dyn MultiAgentEnv>)
    });
    let e = Run::resume_with(&straight, Some(80), wider)
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("task.agents") && e.contains("changed"), "{e}");
    for d in [straight, halves] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn a_users_task_needs_its_factory_and_a_learner_that_takes_its_shape() {
    let e = Trainer::new(config(LearnerKind::Slicc, 5))
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("task.name") && e.contains("factory"), "{e}");
    let e = Trainer::with_source(config(LearnerKind::Centralized, 5), corridor());
    assert!(e.is_ok(), "centralized on the team reward: {:?}", e.err());
    let mut own = config(LearnerKind::Centralized, 5);
    own.task.reward = TaskReward::Own;
    let e = Trainer::with_source(own, corridor())
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("task.reward") && e.contains("team"), "{e}");
    // Nash-DQN is written for the pair: three agents are refused, naming the learners that
    // take them.
    let three = EnvSource::factory(|_: &TaskArgs, _seed: u64| {
        Ok(Box::new(Wide {
            agents: 3,
            ..Wide::default()
        }) as Box<dyn MultiAgentEnv>)
    });
    let mut c = config(LearnerKind::NashDqn, 5);
    c.task.leader = String::new();
    let e = Trainer::with_source(c, three).err().unwrap().to_string();
    assert!(
        e.contains("learner") && e.contains("slicc, centralized, independent, vdn or qmix"),
        "{e}"
    );
}

/// A task of `agents` agents observing 5 values each (so not the corridor's shape).
struct Wide {
    agents: usize,
    specs: Vec<AgentSpec>,
}

impl Default for Wide {
    fn default() -> Self {
        let spec = |name| AgentSpec {
            name,
            observation_size: 5,
            action_count: 3,
            observation_scale: vec![1.0; 5],
        };
        Self {
            agents: 2,
            specs: vec![spec("front"), spec("back"), spec("side")],
        }
    }
}

impl MultiAgentEnv for Wide {
    fn agents(&self) -> &[AgentSpec] {
        &self.specs[..self.agents]
    }
    fn reset(&mut self, _seed: Option<u64>) {}
    fn observe(&self, _agent: usize, out: &mut [f32]) {
        out.fill(0.0);
    }
    fn step(&mut self, _actions: &[usize], rewards: &mut [f64]) -> Result<StepStatus, EnvError> {
        rewards.fill(0.0);
        Ok(StepStatus {
            terminated: true,
            truncated: false,
        })
    }
}

/// A task that never ends its episodes, paying `reward` every step.
struct Endless {
    specs: Vec<AgentSpec>,
    reward: f64,
}

impl Endless {
    fn paying(reward: f64) -> EnvSource {
        EnvSource::factory(move |_: &TaskArgs, _seed: u64| {
            Ok(Box::new(Endless {
                specs: Wide::default().specs[..2].to_vec(),
                reward,
            }) as Box<dyn MultiAgentEnv>)
        })
    }
}

impl MultiAgentEnv for Endless {
    fn agents(&self) -> &[AgentSpec] {
        &self.specs
    }
    fn reset(&mut self, _seed: Option<u64>) {}
    fn observe(&self, _agent: usize, out: &mut [f32]) {
        out.fill(0.5);
    }
    fn step(&mut self, _actions: &[usize], rewards: &mut [f64]) -> Result<StepStatus, EnvError> {
        rewards.fill(self.reward);
        Ok(StepStatus::default())
    }
}

#[test]
fn an_episode_the_task_never_ends_is_truncated_and_a_nan_reward_is_named() {
    // Before task.max_steps, the first episode of such a task never ended.
    let mut c = config(LearnerKind::Slicc, 2);
    c.task.leader = String::new();
    c.task.max_steps = 30;
    let mut t = Trainer::with_source(c.clone(), Endless::paying(1.0)).unwrap();
    while !t.is_done() {
        let rec = t.train_episode().unwrap();
        assert_eq!((rec.length, rec.terminated), (30, false));
    }
    assert_eq!(t.total_steps(), 60);
    // A NaN reward is the task's fault, said as such (it surfaced as a diverged network,
    // with advice to lower the learning rate).
    let mut t = Trainer::with_source(c.clone(), Endless::paying(f64::NAN)).unwrap();
    let e = t.train_episode().unwrap_err().to_string();
    assert!(
        e.contains("step 1: agent 0 (P) was given the reward NaN") && !e.contains("diverged"),
        "{e}"
    );
    // task.max_steps belongs to tasks other than transport, and env.followers to transport.
    let mut transport = RunConfig::default();
    transport.task.max_steps = 30;
    let e = transport.validate().unwrap_err().to_string();
    assert!(e.contains("task.max_steps"), "{e}");
    c.env.followers = 3;
    let e = c.validate().unwrap_err().to_string();
    assert!(
        e.contains("env.followers") && e.contains("transport"),
        "{e}"
    );
    c.env.followers = 1;
    c.task.max_steps = 0;
    let e = c.validate().unwrap_err().to_string();
    assert!(
        e.contains("task.max_steps") && e.contains("[1, 10000000]"),
        "{e}"
    );
}

/// The corridor with a global state of its own: what P's view holds (the front's cells and
/// the back's, then the back's again), and with `size` 4 the step count too, a value no
/// agent observes (scaled by the episode's 30 steps; the cells by the corridor's 8).
struct WithState {
    inner: task::Corridor,
    steps: u32,
    spec: StateSpec,
}

impl WithState {
    fn source(size: usize) -> EnvSource {
        EnvSource::factory(move |_: &TaskArgs, seed: u64| {
            Ok(Box::new(WithState {
                inner: task::Corridor::new(seed),
                steps: 0,
                spec: StateSpec {
                    size,
                    scale: [8.0, 8.0, 8.0, 30.0][..size].to_vec(),
                },
            }) as Box<dyn MultiAgentEnv>)
        })
    }
}

impl MultiAgentEnv for WithState {
    fn agents(&self) -> &[AgentSpec] {
        self.inner.agents()
    }
    fn reset(&mut self, seed: Option<u64>) {
        self.inner.reset(seed);
        self.steps = 0;
    }
    fn observe(&self, agent: usize, out: &mut [f32]) {
        self.inner.observe(agent, out)
    }
    fn step(&mut self, actions: &[usize], rewards: &mut [f64]) -> Result<StepStatus, EnvError> {
        self.steps += 1;
        self.inner.step(actions, rewards)
    }
    fn outcome(&self) -> slicc::env::Outcome {
        self.inner.outcome()
    }
    fn team_return(&self, returns: &[f64]) -> f64 {
        self.inner.team_return(returns)
    }
    fn state_spec(&self) -> Option<&StateSpec> {
        Some(&self.spec)
    }
    fn state(&self, out: &mut [f32]) -> Result<(), EnvError> {
        self.inner.observe(0, &mut out[..2]);
        self.inner.observe(1, &mut out[2..3]);
        out[3..].fill(self.steps as f32);
        Ok(())
    }
}

#[test]
fn qmix_trains_on_the_tasks_own_state_and_resumes_exactly() {
    let (straight, halves) = straight_and_resumed("state", config(LearnerKind::Qmix, 40), || {
        WithState::source(4)
    });
    // The run records the state, and its checkpoints hold the stored states.
    let recorded = RunConfig::load_run(&straight.join("config.toml")).unwrap();
    assert_eq!(recorded.task.state.as_ref().map(|s| s.size), Some(4));
    let newest = slicc::train::run::checkpoints(&straight);
    let bytes = std::fs::read(&newest[0]).unwrap();
    let state = slicc::checkpoint::StateReader::from_bytes(&bytes, "checkpoint").unwrap();
    assert!(state.has("replay.state") && state.has("replay.next_state"));
    // The same run without the state trains otherwise: the mixer reads P's view there.
    let other = temp_dir("state-none");
    train_to_end(
        Run::create_with(&other, config(LearnerKind::Qmix, 40), false, corridor()).unwrap(),
    );
    assert_ne!(read(&straight, "metrics.csv"), read(&other, "metrics.csv"));
    // A task whose state changed since the run started is refused on resume.
    let e = Run::resume_with(&straight, Some(60), WithState::source(3))
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("task.state") && e.contains("changed"), "{e}");
    for d in [straight, halves, other] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn the_centralized_learner_acts_on_the_tasks_own_state() {
    // By default (leader_observes = "auto") its P observes the task's state where the task
    // has one: where the state holds what P's view holds, at the same scale, training is
    // the same bit for bit, and the run records the choice.
    let centralized = || config(LearnerKind::Centralized, 200);
    let mut s = Trainer::with_source(centralized(), WithState::source(3)).unwrap();
    let mut t = Trainer::with_source(centralized(), corridor()).unwrap();
    assert_eq!(s.config().task.leader_observes, LeaderObserves::State);
    assert_eq!(t.config().task.leader_observes, LeaderObserves::All);
    while !t.is_done() {
        let (a, b) = (s.train_episode().unwrap(), t.train_episode().unwrap());
        assert_eq!(format!("{a:?}"), format!("{b:?}"));
    }
    assert_eq!(
        format!("{:?}", s.evaluate(20).unwrap()),
        format!("{:?}", t.evaluate(20).unwrap())
    );
    // On a state that holds more (the step count), its network takes 4 values; the run
    // resumes exactly, and its evaluation reads the state too.
    let (straight, halves) = straight_and_resumed(
        "central-state",
        config(LearnerKind::Centralized, 40),
        || WithState::source(4),
    );
    let recorded = RunConfig::load_run(&straight.join("config.toml")).unwrap();
    assert_eq!(recorded.task.leader_observes, LeaderObserves::State);
    assert_eq!(recorded.task.agents[0].observation_size, 4);
    assert!(recorded.task.state.is_none()); // stored nowhere but in P's view
    let (trained, mut learner) = slicc::train::run::load_trained(&straight).unwrap();
    let source = WithState::source(4);
    let eval = evaluate_task(&trained, &source, learner.as_mut(), 5, 40).unwrap();
    assert_eq!(eval.episodes, 5);
    // "all" keeps P's view of the observations on the same task.
    let mut all = config(LearnerKind::Centralized, 40);
    all.task.leader_observes = LeaderObserves::All;
    let other = temp_dir("central-all");
    train_to_end(Run::create_with(&other, all, false, WithState::source(4)).unwrap());
    let recorded = RunConfig::load_run(&other.join("config.toml")).unwrap();
    assert_eq!(recorded.task.agents[0].observation_size, 3);
    for d in [straight, halves, other] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn every_learner_trains_the_corridor_resumes_and_evaluates() {
    // Each registered learner, a few episodes through the trainer's run folder: the smoke
    // test of the whole path (train, checkpoint, resume, greedy evaluation) on a user's task.
    for line in slicc::learn::LEARNERS {
        let name = line.kind.name();
        let dir = temp_dir(&format!("every-{name}"));
        let mut c = config(line.kind, 6);
        c.output.checkpoint_every = 3;
        train_to_end(Run::create_with(&dir, c, false, corridor()).unwrap());
        let (run, info) = Run::resume_with(&dir, Some(8), corridor()).unwrap();
        assert!(info.checkpoint.is_some(), "{name}");
        train_to_end(run);
        let rows = String::from_utf8(read(&dir, "metrics.csv")).unwrap();
        assert_eq!(rows.lines().count(), 1 + 8, "{name}");
        let (trained, mut learner) = slicc::train::run::load_trained(&dir).unwrap();
        assert_eq!(trained.learner, line.kind);
        let eval = evaluate_task(&trained, &corridor(), learner.as_mut(), 3, 8).unwrap();
        assert!(eval.has_success && eval.episodes == 3, "{name}: {eval:?}");
        let _ = std::fs::remove_dir_all(dir);
    }
}
