//! A reference policy that does not learn: each robot turns to `θ*`, then holds `v*`, from its
//! own state alone, with no formation feedback. It is the line a learner must beat: a learned
//! controller that sees both robots should keep the formation better than one that ignores it.
//! It is a [`Learner`] whose `learn` never updates anything, so every evaluation path (the
//! greedy evaluation, trajectories, transfer) runs it as it runs a trained policy.

use super::decision::Decision;
use super::learner::{LearnError, LearnStats, Learner, LearnerKind};
use super::parts::{Parts, PartsMut};
use super::replay::Batch;
use crate::env::TransportConfig;
use crate::env::dynamics::wrap_angle;

/// Turn to the target heading, then hold the target speed (per robot, from `(x, y, θ, v)`).
#[derive(Debug, Clone)]
pub struct Scripted {
    config: TransportConfig,
}

impl Scripted {
    /// The controller for the task `config` (its actions, `dt`, `v*` and `θ*`).
    pub fn new(config: &TransportConfig) -> Self {
        Self {
            config: config.clone(),
        }
    }

    /// One robot's action from its state `s = (x, y, θ, v)`: while the heading is off by more
    /// than half the smallest turn (`dw Δt / 2`), the turn that brings `θ` closest to `θ*`;
    /// then the speed increment (or none) that brings `v` closest to `v*`. Ties go to the
    /// lower action index, so "nothing" wins when it is as good.
    pub fn robot_action(&self, s: &[f32]) -> usize {
        let c = &self.config;
        let heading_error = wrap_angle(c.target.theta - s[2] as f64);
        let speed_error = c.target.v - s[3] as f64;
        let turning = heading_error.abs() > c.actions.dw * c.dt / 2.0;
        let cost = |a: usize| {
            let inc = c.actions.decode(a).expect("a is below count()");
            match (turning, inc.linear == 0.0, inc.angular == 0.0) {
                (true, true, _) => (heading_error - inc.angular * c.dt).abs(),
                (false, _, true) => (speed_error - inc.linear).abs(),
                _ => f64::INFINITY,
            }
        };
        (0..c.actions.count())
            .min_by(|&a, &b| cost(a).total_cmp(&cost(b)))
            .unwrap_or(0)
    }
}

impl Learner for Scripted {
    /// Each robot decides for itself, from its own state, as independent learners do (it has
    /// no networks; front ends call it "scripted").
    fn kind(&self) -> LearnerKind {
        LearnerKind::Independent
    }

    /// Each robot's own action; `epsilon` is ignored (the controller does not explore).
    fn act(
        &mut self,
        obs: &[&[f32]],
        _epsilon: f64,
        actions: &mut [usize],
    ) -> Result<(), LearnError> {
        // P's observation starts with its own state; each follower's is its own state.
        for (a, o) in actions.iter_mut().zip(obs) {
            *a = self.robot_action(&o[..4]);
        }
        Ok(())
    }

    fn explain(&mut self, obs: &[&[f32]]) -> Result<Decision, LearnError> {
        let mut joint = vec![0; obs.len()];
        self.act(obs, 0.0, &mut joint)?;
        Ok(Decision {
            learner: "scripted",
            joint,
            tables: vec![],
            facts: vec![],
            reason: "each robot turns to θ*, then holds v*".into(),
        })
    }

    /// Never called: without experience, `learn` has no minibatch to update on.
    fn update(&mut self, _batch: &Batch) -> Result<LearnStats, LearnError> {
        Ok(LearnStats::default())
    }

    /// No networks, no experience: remembering, saving and loading do nothing.
    fn parts(&self) -> Parts<'_> {
        Parts {
            networks: &[],
            experience: None,
        }
    }

    fn parts_mut(&mut self) -> PartsMut<'_> {
        PartsMut {
            networks: &mut [],
            experience: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state(theta: f64, v: f64) -> [f32; 4] {
        [0.0, 0.0, theta as f32, v as f32]
    }

    #[test]
    fn turns_first_then_holds_the_target_speed() {
        let c = TransportConfig::default();
        let s = Scripted::new(&c);
        let name = |a| c.actions.name(a);
        // Heading 0, θ* = π/4: the largest left turn (2 dw Δt = 0.04 rad a step).
        assert_eq!(name(s.robot_action(&state(0.0, 0.0))), "w+2");
        // 0.025 rad short: +dw (0.02 rad a step) comes closest.
        assert_eq!(
            name(s.robot_action(&state(c.target.theta - 0.025, 0.0))),
            "w+1"
        );
        // Past the target heading: turn right.
        assert_eq!(name(s.robot_action(&state(1.2, 0.15))), "w-2");
        // On heading, at rest: the largest speed-up; near v*: nothing.
        assert_eq!(name(s.robot_action(&state(c.target.theta, 0.0))), "v+2");
        assert_eq!(name(s.robot_action(&state(c.target.theta, 0.145))), "none");
        assert_eq!(name(s.robot_action(&state(c.target.theta, 0.17))), "v-1");
        // Headings wrap: from -3 rad the shorter way to π/4 is right, through ±π (2.50 rad
        // against 3.79 left); from -2 rad it is left.
        assert_eq!(name(s.robot_action(&state(-3.0, 0.15))), "w-2");
        assert_eq!(name(s.robot_action(&state(-2.0, 0.15))), "w+2");
    }
}
