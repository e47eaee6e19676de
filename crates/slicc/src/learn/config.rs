//! Learning hyperparameters shared by every learner. The defaults and why each is what it is:
//! docs/task.md and docs/learning.md (PyTorch's initialisation, `F^I` from I's target network,
//! a learning rate of 2e-3, the Huber loss and an average of the online weights as the
//! policy: together they make SLiCC learn the task).

use serde::{Deserialize, Serialize};

use crate::env::AgentSpec;
use crate::error::{ConfigError, check};
use crate::nn::{AdamConfig, Init, LossKind};

/// Which of I's networks supplies `F^I(o^I') = argmax Q^I(o^I', ·)` inside P's target (eq. 12).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum FollowerSource {
    /// I's online network: the one I acts with, so `F^I` predicts I's actual next action, as
    /// eq. 12's `Q^I_t` (the current estimate) reads. With a target network, P's bootstrap
    /// values then mix two snapshots (P's target, I's online); without one (`target_sync =
    /// 0`, the paper's literal algorithm) both are the current networks.
    Online,
    /// I's target network: the same snapshot as P's target values and I's own bootstrap
    /// values, so P's target is one consistent function. The default (docs/learning.md).
    #[default]
    Target,
}

/// How SLiCC's leader P picks its action from its table, given the followers' best responses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum LeaderChoice {
    /// Eqs. 5 and 6 as the paper writes them: the expected joint action is the argmax of P's
    /// whole table, and P's action the one whose payoff against the best responses is
    /// closest to that maximum. Needs every output of P's network (81, 729, 6561). The
    /// default.
    #[default]
    Eq6,
    /// P's best reply to the best responses, `argmax_u Q^P(o^P, u, b_1, .., b_k)`: the same
    /// action as eq. 6 (the maximum of the whole table is at or above every entry, so the
    /// entry closest to it from below is the column's largest), computed from the n_P outputs
    /// of that column only. It differs from eq. 6 only where rounding makes two gaps equal,
    /// and it does not look at the rest of the table (a NaN there goes unseen until the
    /// targets meet it).
    BestReply,
}

/// How a network's parameters follow their gradient.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Optimizer {
    /// Adam (PyTorch's `torch.optim.Adam`): every parameter moves every update, by its
    /// moments, whether or not this minibatch gave it a gradient. The default.
    #[default]
    Adam,
    /// Adam on the rows that have a gradient only, as PyTorch's `torch.optim.SparseAdam`
    /// (TensorFlow's "lazy Adam"): the moments and weights of an output row no joint action
    /// of the minibatch took stay as they are. An update then costs what the minibatch
    /// touches, not the whole output layer: with k followers P's layer has 9^(k+1) rows and
    /// an update touches at most a minibatch of them (docs/learning.md, "More than one
    /// follower").
    SparseAdam,
}

/// Hyperparameters of the deep Q-learning updates (Algorithm 1, lines 8-12).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LearnConfig {
    /// Discount `γ`.
    pub gamma: f64,
    /// Minibatch size `|D_min|`; learning starts once the buffer holds this many transitions.
    pub batch_size: usize,
    /// Replay buffer capacity (transitions).
    pub replay_capacity: usize,
    /// Hidden units `ℓ_den` of every network.
    pub hidden: usize,
    /// Weight initialisation.
    pub init: Init,
    /// Divide each observed value by its typical magnitude (`AgentSpec::observation_scale`:
    /// 1 m, π, `v_max`) inside every network, so that all inputs span about one unit. The
    /// factors are part of the network (saved as `{net}.input_scale`); observations stay raw.
    pub scale_inputs: bool,
    /// Adam's learning rate (of the first episode, with a decay).
    pub learning_rate: f64,
    /// The learning rate falls linearly from `learning_rate` to `learning_rate_final` over
    /// this many episodes, then stays there; 0 = constant (`learning_rate` throughout).
    pub learning_rate_decay_episodes: usize,
    /// Where the decay ends (used only with `learning_rate_decay_episodes > 0`).
    pub learning_rate_final: f64,
    /// SLiCC's leader action: `eq6` (the paper's eqs. 5-6 over P's whole table) or
    /// `best_reply` (the same action from P's outputs against the followers' responses only).
    pub leader_choice: LeaderChoice,
    /// `adam` (every parameter every update) or `sparse_adam` (the rows with a gradient).
    pub optimizer: Optimizer,
    /// Adam's `β1`.
    pub adam_beta1: f64,
    /// Adam's `β2`.
    pub adam_beta2: f64,
    /// Adam's `ε`.
    pub adam_eps: f64,
    /// `mse` (the paper) or `huber`.
    pub loss: LossKind,
    /// Huber's `δ` (used only with `loss = "huber"`).
    pub huber_delta: f64,
    /// Maximum global gradient L2 norm per update; 0 disables clipping.
    pub grad_clip: f64,
    /// Copy online weights to the target network every this many updates; 0 means no target
    /// network (the paper's literal Algorithm 1, bootstrapping from the online network).
    pub target_sync: usize,
    /// Which of I's networks gives `F^I` in P's target.
    pub follower_source: FollowerSource,
    /// Polyak rate `τ` of the policy weights: after every update of a network, its policy
    /// copy moves `τ` of the way to the online weights. Greedy evaluation and the saved
    /// weights use the policy copy; training acts with the online network, so the training
    /// itself is the same with any value. 0 = no average: the policy is the online network
    /// (the paper). The default 1e-4 averages over about 10 000 updates (55 episodes):
    /// docs/learning.md.
    pub policy_average: f64,
    /// Remember each replay transition's bootstrap value until the target network changes,
    /// and evaluate only the minibatch rows without one (`learn::BootstrapCache`). The same
    /// numbers either way; off saves its memory (20 bytes per replay slot and network).
    pub bootstrap_cache: bool,
}

impl Default for LearnConfig {
    fn default() -> Self {
        Self {
            gamma: 0.95,
            batch_size: 64,
            replay_capacity: 100_000,
            hidden: 1024,
            init: Init::Pytorch,
            scale_inputs: false,
            learning_rate: 2e-3,
            learning_rate_decay_episodes: 0,
            learning_rate_final: 0.0,
            leader_choice: LeaderChoice::Eq6,
            optimizer: Optimizer::Adam,
            adam_beta1: 0.9,
            adam_beta2: 0.999,
            adam_eps: 1e-8,
            loss: LossKind::Huber,
            huber_delta: 1.0,
            grad_clip: 0.0,
            target_sync: 2000,
            follower_source: FollowerSource::Target,
            policy_average: 1e-4,
            bootstrap_cache: true,
        }
    }
}

impl LearnConfig {
    /// A [`BootstrapCache`](super::BootstrapCache) for one network with `obs_dim` inputs:
    /// one slot per replay slot, or none when `bootstrap_cache` is off or there is no target
    /// network (then every update changes the network the values come from).
    pub(crate) fn bootstrap_cache_for(
        &self,
        obs_dim: usize,
    ) -> super::bootstrap_cache::BootstrapCache {
        let slots = if self.bootstrap_cache && self.target_sync > 0 {
            self.replay_capacity
        } else {
            0
        };
        super::bootstrap_cache::BootstrapCache::new(slots, self.batch_size, obs_dim)
    }

    /// The factor per input of `agent`'s network: `1 / observation_scale` with
    /// `scale_inputs`, else none.
    pub fn input_scale(&self, agent: &AgentSpec) -> Option<Vec<f32>> {
        self.scale_inputs
            .then(|| agent.observation_scale.iter().map(|m| 1.0 / m).collect())
    }

    /// The learning rate of episode `episode` (0-based): linear from `learning_rate` to
    /// `learning_rate_final` over `learning_rate_decay_episodes`, constant without a decay.
    pub fn learning_rate_at(&self, episode: usize) -> f64 {
        let n = self.learning_rate_decay_episodes;
        if n == 0 {
            return self.learning_rate;
        }
        if episode >= n {
            return self.learning_rate_final;
        }
        self.learning_rate
            + (self.learning_rate_final - self.learning_rate) * (episode as f64 / n as f64)
    }

    /// Adam's settings.
    pub fn adam(&self) -> AdamConfig {
        AdamConfig {
            learning_rate: self.learning_rate,
            beta1: self.adam_beta1,
            beta2: self.adam_beta2,
            eps: self.adam_eps,
        }
    }

    /// Checks every field; errors name the field and its range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check::within("gamma", self.gamma, 0.0, 1.0)?;
        check::count("batch_size", self.batch_size, 1, 1 << 16)?;
        check::count("hidden", self.hidden, 1, 1 << 16)?;
        check::count("replay_capacity", self.replay_capacity, 1, 100_000_000)?;
        if self.replay_capacity < self.batch_size {
            return Err(ConfigError::out_of_range(
                "replay_capacity",
                self.replay_capacity,
                &format!("an integer >= batch_size ({})", self.batch_size),
            ));
        }
        check::positive("learning_rate", self.learning_rate)?;
        if !(0.0..1.0).contains(&self.adam_beta1) {
            return Err(ConfigError::out_of_range(
                "adam_beta1",
                self.adam_beta1,
                "a number in [0, 1)",
            ));
        }
        if !(0.0..1.0).contains(&self.adam_beta2) {
            return Err(ConfigError::out_of_range(
                "adam_beta2",
                self.adam_beta2,
                "a number in [0, 1)",
            ));
        }
        check::non_negative("learning_rate_final", self.learning_rate_final)?;
        if self.learning_rate_decay_episodes > 0 && self.learning_rate_final > self.learning_rate {
            return Err(ConfigError::out_of_range(
                "learning_rate_final",
                self.learning_rate_final,
                &format!("a number in [0, learning_rate = {}]", self.learning_rate),
            ));
        }
        check::positive("adam_eps", self.adam_eps)?;
        check::positive("huber_delta", self.huber_delta)?;
        check::non_negative("grad_clip", self.grad_clip)?;
        if !(0.0..1.0).contains(&self.policy_average) {
            return Err(ConfigError::out_of_range(
                "policy_average",
                self.policy_average,
                "a number in [0, 1) (0 = no average)",
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_bad_values_are_named() {
        LearnConfig::default().validate().unwrap();
        let bad = LearnConfig {
            gamma: 1.5,
            ..LearnConfig::default()
        };
        assert!(
            bad.validate()
                .unwrap_err()
                .to_string()
                .contains("`gamma` = 1.5")
        );
        let bad = LearnConfig {
            replay_capacity: 10,
            ..LearnConfig::default()
        };
        let msg = bad.validate().unwrap_err().to_string();
        assert!(
            msg.contains("replay_capacity") && msg.contains(">= batch_size (64)"),
            "{msg}"
        );
        let decaying = LearnConfig {
            learning_rate: 1e-3,
            learning_rate_decay_episodes: 100,
            learning_rate_final: 1e-4,
            ..LearnConfig::default()
        };
        decaying.validate().unwrap();
        assert_eq!(decaying.learning_rate_at(0), 1e-3);
        assert!((decaying.learning_rate_at(50) - 5.5e-4).abs() < 1e-15);
        assert_eq!(decaying.learning_rate_at(100), 1e-4);
        assert_eq!(decaying.learning_rate_at(5000), 1e-4);
        let rising = LearnConfig {
            learning_rate_final: 1.0,
            ..decaying
        };
        let msg = rising.validate().unwrap_err().to_string();
        assert!(msg.contains("learning_rate_final"), "{msg}");
        let bad = LearnConfig {
            learning_rate: f64::NAN,
            ..LearnConfig::default()
        };
        assert!(
            bad.validate()
                .unwrap_err()
                .to_string()
                .contains("learning_rate")
        );
    }
}
