//! A run's complete configuration: which learner, the task, the learning hyperparameters, the
//! exploration schedule and the output settings. Read from TOML with unknown keys rejected,
//! overridden by `--set key=value`, and validated before anything runs.

use std::path::Path;

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::env::{RewardPrototype, TaskConfig, TaskReward, TransportConfig};
use crate::error::{ConfigError, check};
use crate::learn::{LearnConfig, LearnerKind};

/// Epsilon-greedy schedule: `ε_e = max(min, start · decay^e)` for episode `e` (from 0).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ExploreConfig {
    /// `ε` of the first episode.
    pub epsilon_start: f64,
    /// Multiplied into `ε` after every episode.
    pub epsilon_decay: f64,
    /// The floor `ε` never goes below.
    pub epsilon_min: f64,
}

impl Default for ExploreConfig {
    fn default() -> Self {
        Self {
            epsilon_start: 1.0,
            epsilon_decay: 0.99,
            epsilon_min: 0.05,
        }
    }
}

impl ExploreConfig {
    /// `ε` for episode `episode` (0-based).
    pub fn epsilon(&self, episode: usize) -> f64 {
        (self.epsilon_start * self.epsilon_decay.powi(episode as i32)).max(self.epsilon_min)
    }
}

/// What a run writes, and how often.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputConfig {
    /// Write a checkpoint every this many episodes (and always at the end); 0 = only at the end.
    pub checkpoint_every: usize,
    /// Keep this many most recent checkpoints (at least 1).
    pub keep_checkpoints: usize,
    /// Write TensorBoard event files.
    pub tensorboard: bool,
}

impl Default for OutputConfig {
    fn default() -> Self {
        Self {
            checkpoint_every: 100,
            keep_checkpoints: 3,
            tensorboard: true,
        }
    }
}

/// Periodic greedy evaluation during training (as EPyMARL and BenchMARL do): every `every`
/// training episodes, or every `every_steps` environment steps, `episodes` episodes with ε = 0
/// on the evaluation stream's fixed set of initial states and noise, logged to `eval.csv` and
/// the `eval/` TensorBoard tags.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EvalConfig {
    /// Training episodes between evaluations; 0 disables periodic evaluation.
    pub every: usize,
    /// Greedy episodes per evaluation.
    pub episodes: usize,
    /// Environment steps between evaluations, counted from the start (EPyMARL's protocol:
    /// before training, then at the end of each episode that crosses a multiple of this);
    /// 0 (the default) evaluates by episodes. At most one of `every` and `every_steps` is set.
    pub every_steps: u64,
}

impl Default for EvalConfig {
    fn default() -> Self {
        Self {
            every: 50,
            episodes: 20,
            every_steps: 0,
        }
    }
}

/// Everything a run depends on. A run is a pure function of this value.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RunConfig {
    /// `slicc`, `centralized` or `independent`.
    pub learner: LearnerKind,
    /// The seed every randomness stream derives from.
    pub seed: u64,
    /// Training episodes `M` of Algorithm 1.
    pub episodes: usize,
    /// Stop once this many environment steps are taken, at the end of the episode that
    /// reaches them, if that comes before `episodes` (0: no step budget). Benchmarks count
    /// steps (EPyMARL's 2M), the paper episodes.
    pub steps: u64,
    /// Which task: the built-in transport task (the default) or one of the user's own, its
    /// leader, what the leader observes, and the user factory's arguments.
    pub task: TaskConfig,
    /// The transport task's settings (unused by a task of the user's own).
    pub env: TransportConfig,
    /// The Q-learning updates.
    pub learn: LearnConfig,
    /// The exploration schedule.
    pub explore: ExploreConfig,
    /// Periodic greedy evaluation.
    pub eval: EvalConfig,
    /// Output files.
    pub output: OutputConfig,
}

impl Default for RunConfig {
    fn default() -> Self {
        Self {
            learner: LearnerKind::Slicc,
            seed: 0,
            episodes: 3000,
            steps: 0,
            task: TaskConfig::default(),
            env: TransportConfig::default(),
            learn: LearnConfig::default(),
            explore: ExploreConfig::default(),
            eval: EvalConfig::default(),
            output: OutputConfig::default(),
        }
    }
}

/// Why a configuration could not be read.
#[derive(Debug, Error)]
pub enum ConfigFileError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The OS error.
        source: std::io::Error,
    },
    /// TOML syntax, an unknown key or a wrong type (the parser's message names line and key).
    #[error("{path}: {message}")]
    Parse {
        /// The file.
        path: String,
        /// What the parser said.
        message: String,
    },
    /// A `--set` expression that cannot be applied.
    #[error("--set {expr}: {message}")]
    Override {
        /// The expression as given.
        expr: String,
        /// What is wrong and what is allowed.
        message: String,
    },
    /// A sweep whose runs would share an output directory (a seed or a config name listed
    /// twice).
    #[error("{source_name}: {message}")]
    Sweep {
        /// The sweep file, or `sweep` for one built in code.
        source_name: String,
        /// What is listed twice and what to do.
        message: String,
    },
    /// A value outside its range.
    #[error("{source_name}: {error}")]
    Invalid {
        /// The file (and overrides) the value came from.
        source_name: String,
        /// The field and its allowed range.
        error: ConfigError,
    },
}

/// Whether `raw` is written as a number (`-12`, `1e400`, `3.5E-2`, `1_000`).
fn looks_numeric(raw: &str) -> bool {
    let t = raw.strip_prefix(['+', '-']).unwrap_or(raw);
    let (mantissa, exponent) = match t.find(['e', 'E']) {
        Some(i) => (&t[..i], Some(&t[i + 1..])),
        None => (t, None),
    };
    let digits = |s: &str| !s.is_empty() && s.chars().all(|c| c.is_ascii_digit() || c == '_');
    let mantissa_ok = match mantissa.split_once('.') {
        Some((a, b)) => digits(a) && (b.is_empty() || digits(b)),
        None => digits(mantissa),
    };
    let exponent_ok = exponent.is_none_or(|e| digits(e.strip_prefix(['+', '-']).unwrap_or(e)));
    mantissa_ok && exponent_ok
}

impl RunConfig {
    /// Parses TOML text; `path` names the source in messages. Does not validate.
    pub fn from_toml(text: &str, path: &str) -> Result<Self, ConfigFileError> {
        toml::from_str(text).map_err(|e| ConfigFileError::Parse {
            path: path.to_owned(),
            message: e.to_string().trim_end().to_owned(),
        })
    }

    /// Reads, overrides and validates a config file.
    pub fn load(path: &Path, overrides: &[String]) -> Result<Self, ConfigFileError> {
        let shown = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ConfigFileError::Io {
            path: shown.clone(),
            source,
        })?;
        Self::from_toml_with(&text, &shown, overrides)
    }

    /// Parses `text` (named `shown` in errors), applies `overrides` and validates.
    pub fn from_toml_with(
        text: &str,
        shown: &str,
        overrides: &[String],
    ) -> Result<Self, ConfigFileError> {
        let mut config = Self::from_toml(text, shown)?;
        for expr in overrides {
            config = config.with_override(expr)?;
        }
        config
            .validate()
            .map_err(|error| ConfigFileError::Invalid {
                source_name: if overrides.is_empty() {
                    shown.to_owned()
                } else {
                    format!("{shown} with --set {}", overrides.join(" --set "))
                },
                error,
            })?;
        Ok(config)
    }

    /// The config of an existing run directory's `config.toml` (which `train` writes with every
    /// field): a field the file lacks was written by a version before the field existed, and
    /// takes the value that reproduces that version ([`RunConfig::keep_earlier_behaviour`]).
    pub fn load_run(path: &Path) -> Result<Self, ConfigFileError> {
        let shown = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ConfigFileError::Io {
            path: shown.clone(),
            source,
        })?;
        let mut config = Self::from_toml_with(&text, &shown, &[])?;
        let table: toml::Table = toml::from_str(&text).unwrap_or_default();
        let learn = table.get("learn").and_then(|l| l.as_table());
        config.keep_earlier_behaviour(|field| learn.is_some_and(|l| l.contains_key(field)));
        Ok(config)
    }

    /// For a config written by an earlier version (`has_learn(field)`: whether it wrote
    /// `learn.<field>`), the value of each later field that reproduces that version rather
    /// than today's default. So far: `learn.policy_average` (0, the online weights as the
    /// policy, before it existed). Used for run directories and checkpoints alike.
    pub fn keep_earlier_behaviour(&mut self, has_learn: impl Fn(&str) -> bool) {
        if !has_learn("policy_average") {
            self.learn.policy_average = 0.0;
        }
    }

    /// The config a command runs: the file at `path` (or the defaults when there is none) with
    /// `overrides` applied, validated.
    pub fn resolve(path: Option<&Path>, overrides: &[String]) -> Result<Self, ConfigFileError> {
        if let Some(path) = path {
            return Self::load(path, overrides);
        }
        let mut config = Self::default();
        for expr in overrides {
            config = config.with_override(expr)?;
        }
        config
            .validate()
            .map_err(|error| ConfigFileError::Invalid {
                source_name: format!("the defaults with --set {}", overrides.join(" --set ")),
                error,
            })?;
        Ok(config)
    }

    /// Applies one `key.path=value` override. The value is read as a TOML value (`0.5`,
    /// `true`, `"huber"`); a bare word that is not valid TOML is taken as a string, so
    /// `learn.loss=huber` works. Unknown keys are rejected with the known ones listed, except
    /// under `task.args` (a user task's own arguments: `task.args.size=8`).
    pub fn with_override(&self, expr: &str) -> Result<Self, ConfigFileError> {
        let fail = |message: String| ConfigFileError::Override {
            expr: crate::error::shown(expr),
            message: crate::error::shown_words(&message),
        };
        let (key, raw) = expr
            .split_once('=')
            .ok_or_else(|| fail("expected key=value, e.g. learn.learning_rate=1e-3".into()))?;
        let (key, raw) = (key.trim(), raw.trim());
        if key.is_empty() {
            return Err(fail("the key is empty".into()));
        }
        let parsed = toml::from_str::<toml::Table>(&format!("v = {raw}"))
            .ok()
            .and_then(|mut t| t.remove("v"));
        if parsed.is_none() && looks_numeric(raw) {
            // A number TOML cannot hold, not a string: say so rather than "expected f64".
            return Err(fail(format!(
                "{} is out of range: numbers are 64-bit (integers within ±9223372036854775807, \
                 floats within ±1.8e308)",
                crate::error::shown(raw)
            )));
        }
        let value = parsed.unwrap_or_else(|| toml::Value::String(raw.to_owned()));
        let mut root = toml::Value::try_from(self).map_err(|e| fail(e.to_string()))?;
        let mut node = &mut root;
        let parts: Vec<&str> = key.split('.').collect();
        for (depth, part) in parts.iter().enumerate() {
            let table = node.as_table_mut().ok_or_else(|| {
                fail(format!(
                    "`{}` is a value, not a table",
                    parts[..depth].join(".")
                ))
            })?;
            // The user factory's arguments are the user's to name.
            let free = parts[..depth] == ["task", "args"] && depth + 1 == parts.len();
            if free && !table.contains_key(*part) {
                table.insert((*part).to_owned(), value.clone());
            }
            if !table.contains_key(*part) {
                let mut known: Vec<&String> = table.keys().collect();
                known.sort();
                let known: Vec<&str> = known.iter().map(|s| s.as_str()).collect();
                let parent = parts[..depth].join(".");
                return Err(fail(format!(
                    "unknown key `{key}`{}; known keys: {}",
                    if parent.is_empty() {
                        String::new()
                    } else {
                        format!(" (in `{parent}`)")
                    },
                    known.join(", ")
                )));
            }
            node = table.get_mut(*part).expect("checked above");
        }
        // A table replaced by a plain value is kept only where the field's deserialiser takes
        // one (a robot profile by a built-in's name: `env.physics.robot=kobuki`).
        if node.is_table() && !value.is_table() {
            *node = value;
            return root.try_into::<Self>().map_err(|e| {
                fail(format!(
                    "`{key}` is a table; set one of its fields, e.g. {key}.<field>=... ({})",
                    e.message().trim_end()
                ))
            });
        }
        // Integers may be given where floats are expected (`env.dt=1`).
        *node = match (&*node, value) {
            (toml::Value::Float(_), toml::Value::Integer(i)) => toml::Value::Float(i as f64),
            (_, v) => v,
        };
        root.try_into::<Self>()
            .map_err(|e| fail(e.to_string().trim_end().to_owned()))
    }

    /// Settings that are allowed but make part of the run meaningless, for a front end to
    /// warn about: a transport episode that cannot last `success_min_steps` can never
    /// succeed (allowed, to study formation keeping alone, and tests shorten episodes).
    pub fn warnings(&self) -> Vec<String> {
        let e = &self.env.episode;
        let mut out = Vec::new();
        if self.task.is_transport() && e.success_min_steps > e.max_steps {
            out.push(format!(
                "env.episode.success_min_steps = {} is above env.episode.max_steps = {}: no \
                 episode can succeed (success needs the episode to last that long)",
                e.success_min_steps, e.max_steps
            ));
        }
        out
    }

    /// Checks every field and their combination.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.env.validate().map_err(|e| e.within("env"))?;
        self.learn.validate().map_err(|e| e.within("learn"))?;
        check::at_least("episodes", self.episodes, 1)?;
        let x = &self.explore;
        check::within("epsilon_start", x.epsilon_start, 0.0, 1.0)
            .map_err(|e| e.within("explore"))?;
        check::within("epsilon_decay", x.epsilon_decay, 0.0, 1.0)
            .map_err(|e| e.within("explore"))?;
        check::within("epsilon_min", x.epsilon_min, 0.0, 1.0).map_err(|e| e.within("explore"))?;
        if self.eval.every > 0 || self.eval.every_steps > 0 {
            check::at_least("episodes", self.eval.episodes, 1).map_err(|e| e.within("eval"))?;
        }
        if self.eval.every > 0 && self.eval.every_steps > 0 {
            return Err(ConfigError::Inconsistent {
                field: "eval.every_steps".into(),
                reason: format!(
                    "is {} while eval.every is {}: evaluate by steps or by episodes, not both \
                     (set eval.every=0 to evaluate by steps)",
                    self.eval.every_steps, self.eval.every
                ),
            });
        }
        check::at_least("keep_checkpoints", self.output.keep_checkpoints, 1)
            .map_err(|e| e.within("output"))?;
        self.task.validate()?;
        let team = self.learner.learns_team_reward();
        if !self.task.is_transport() {
            return self.validate_custom_task(team);
        }
        if team && self.env.reward != RewardPrototype::Global {
            return Err(ConfigError::Inconsistent {
                field: "env.reward".into(),
                reason: format!(
                    "the {} learner learns the global reward r^g, but env.reward = \"{}\"; \
                     set env.reward = \"global\"",
                    self.learner.name(),
                    self.env.reward.name()
                ),
            });
        }
        if !team && self.env.reward == RewardPrototype::Global {
            return Err(ConfigError::Inconsistent {
                field: "env.reward".into(),
                reason: format!(
                    "env.reward = \"global\" gives both agents r^g, meant for the centralized \
                     and vdn learners; {} learns per-agent rewards: use \"rp_alpha\" or \"rp_beta\"",
                    self.learner.name()
                ),
            });
        }
        if self.env.followers > 1 && !self.learner.supports_followers() {
            return Err(ConfigError::Inconsistent {
                field: "env.followers".into(),
                reason: format!(
                    "is {}, but the {} learner is written for one leader and one follower: \
                     use {} for more followers, or set env.followers = 1",
                    self.env.followers,
                    self.learner.name(),
                    team_learners()
                ),
            });
        }
        Ok(())
    }

    /// The checks of a user's task that need no environment: the reward the learner learns
    /// (the agents' shape is checked once the task is built, `Trainer::with_factory`).
    fn validate_custom_task(&self, team: bool) -> Result<(), ConfigError> {
        if self.env.followers != 1 {
            // The record would say a team where the task has its own agents.
            return Err(ConfigError::Inconsistent {
                field: "env.followers".into(),
                reason: format!(
                    "is {}, but it applies to the transport task: task {:?} has the agents it \
                     builds (leave env.followers out)",
                    self.env.followers, self.task.name
                ),
            });
        }
        if team && self.task.reward != TaskReward::Team {
            return Err(ConfigError::Inconsistent {
                field: "task.reward".into(),
                reason: format!(
                    "the {} learner learns the team reward, but task.reward = \"own\"; set \
                     task.reward = \"team\" (every agent is paid the sum of the rewards)",
                    self.learner.name()
                ),
            });
        }
        if self.learner == crate::learn::LearnerKind::Centralized
            && self.task.leader_observes == crate::env::LeaderObserves::Own
        {
            return Err(ConfigError::Inconsistent {
                field: "task.leader_observes".into(),
                reason: "is \"own\", but the centralized learner acts on P's view as the \
                         global state: it needs the task's state (\"state\"), or every \
                         agent's observation (\"all\"); \"auto\" (the default) takes the \
                         state where the task has one"
                    .into(),
            });
        }
        if !self.task.agents.is_empty() {
            self.check_shape(&self.task.recorded_specs())?;
        }
        Ok(())
    }

    /// Whether the learner takes a task of these agents (leader first): the pair's learners
    /// refuse more than one follower.
    pub fn check_shape(&self, agents: &[crate::env::AgentSpec]) -> Result<(), ConfigError> {
        let followers = agents.len().saturating_sub(1);
        if followers > 1 && !self.learner.supports_followers() {
            return Err(ConfigError::Inconsistent {
                field: "learner".into(),
                reason: format!(
                    "is {}, which is written for one leader and one follower, and task {:?} \
                     has {followers} followers: use {}",
                    self.learner.name(),
                    self.task.name,
                    team_learners()
                ),
            });
        }
        Ok(())
    }

    /// Refuses a run of a user's task where `what` (a command) needs the built-in transport
    /// task, saying what to use instead.
    pub fn require_transport(&self, what: &str) -> Result<(), ConfigError> {
        if self.task.is_transport() {
            return Ok(());
        }
        Err(ConfigError::Inconsistent {
            field: "task.name".into(),
            reason: format!(
                "is {:?}, a task of your own: {what} runs the built-in transport task; evaluate \
                 it from the program that builds it (slicc::train::evaluate_task with its \
                 factory); `slicc inspect` and `slicc export` read \
                 such a run as they are",
                crate::error::shown(&self.task.name)
            ),
        })
    }

    /// The agents the learner is built for, leader first: the transport task's (from `[env]`)
    /// or, for a task of the user's own, those the run recorded when it started.
    pub fn agents(&self) -> Vec<crate::env::AgentSpec> {
        if self.task.is_transport() {
            crate::env::task::agent_specs(&self.env)
        } else {
            self.task.recorded_specs()
        }
    }

    /// The config as TOML (what `config.toml` in a run directory holds).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("every config field serialises to TOML")
    }
}

/// The learners that take a team of more than one follower, as a message lists them
/// (`slicc, centralized, independent, vdn or qmix`): read from the registry, so a new team learner
/// is named without editing the message.
fn team_learners() -> String {
    let names: Vec<&str> = crate::learn::LearnerKind::ALL
        .iter()
        .filter(|k| k.supports_followers())
        .map(|k| k.name())
        .collect();
    match names.split_last() {
        Some((last, [])) => (*last).to_owned(),
        Some((last, rest)) => format!("{} or {last}", rest.join(", ")),
        None => String::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_round_trip_through_toml() {
        let c = RunConfig::default();
        c.validate().unwrap();
        assert_eq!(RunConfig::from_toml(&c.to_toml(), "x").unwrap(), c);
    }

    #[test]
    fn a_number_out_of_range_is_said_so_and_a_long_value_is_cut_in_the_message() {
        let c = RunConfig::default();
        for expr in [
            "learn.learning_rate=1e400",
            "seed=18446744073709551616",
            "env.dt=-1e999",
        ] {
            let e = c.with_override(expr).unwrap_err().to_string();
            assert!(
                e.contains("out of range") && e.contains("64-bit"),
                "{expr}: {e}"
            );
        }
        // Not numbers: still taken as strings (and refused by the field's type).
        assert!(!looks_numeric("1e") && !looks_numeric("e5") && !looks_numeric("1.2.3"));
        assert!(looks_numeric("-3.5E-2") && looks_numeric("1_000") && looks_numeric("7."));
        let long = format!("learn.loss={}", "h".repeat(1_000_000));
        let e = c.with_override(&long).unwrap_err().to_string();
        assert!(e.len() < 2_000, "a {}-byte message", e.len());
        assert!(e.contains("(1000011 bytes)"), "{}", &e[..300]);
    }

    #[test]
    fn overrides_set_nested_fields_and_reject_unknown_keys() {
        let c = RunConfig::default();
        let d = c.with_override("learn.learning_rate=1e-3").unwrap();
        assert_eq!(d.learn.learning_rate, 1e-3);
        let d = c.with_override("learn.loss=huber").unwrap();
        assert_eq!(d.learn.loss, crate::nn::LossKind::Huber);
        let d = c.with_override("env.dt=1").unwrap();
        assert_eq!(d.env.dt, 1.0);
        let d = c.with_override("env.episode.max_steps = 50").unwrap();
        assert_eq!(d.env.episode.max_steps, 50);
        let e = c.with_override("learn.lr=1").unwrap_err().to_string();
        assert!(
            e.contains("unknown key `learn.lr`") && e.contains("learning_rate"),
            "{e}"
        );
        let e = c
            .with_override("learn.hidden=many")
            .unwrap_err()
            .to_string();
        assert!(e.contains("--set learn.hidden=many"), "{e}");
        let e = c.with_override("learn").unwrap_err().to_string();
        assert!(e.contains("key=value"), "{e}");
        let e = c.with_override("env=3").unwrap_err().to_string();
        assert!(e.contains("is a table"), "{e}");
        let e = c.with_override("learner=nosuch").unwrap_err().to_string();
        assert!(e.contains("nosuch") && e.contains("qmix"), "{e}");
    }

    #[test]
    fn parse_errors_name_the_file_and_key() {
        let e = RunConfig::from_toml("[learn]\nlearning_rat = 0.1\n", "my.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("my.toml") && e.contains("learning_rat"), "{e}");
        let e = RunConfig::from_toml("episodes = \"many\"\n", "my.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("my.toml") && e.contains("episodes"), "{e}");
    }

    #[test]
    fn learner_and_reward_must_agree() {
        let c = RunConfig {
            learner: LearnerKind::Centralized,
            ..RunConfig::default()
        };
        assert!(c.validate().unwrap_err().to_string().contains("global"));
    }

    #[test]
    fn epsilon_schedule_decays_to_its_floor() {
        let x = ExploreConfig::default();
        assert_eq!(x.epsilon(0), 1.0);
        assert!((x.epsilon(1) - 0.99).abs() < 1e-12);
        assert_eq!(x.epsilon(1000), 0.05);
    }
}
