//! A reference policy that does not learn: each robot turns to `θ*`, then holds `v*`, from its
//! own state alone, with no formation feedback. It is the line a learner must beat: a learned
//! controller that sees both robots should keep the formation better than one that ignores it.
//!
//! Through a doorway (`env.doorway`) it plans the passage from P's view (both robots and the
//! gap), as a learner with P's information could: line up on the line through the gap's
//! centre, pass with I trailing P at `σ` like a towed cart, then head for the goal once I has
//! cleared the wall; P slows while I is out of its place behind it.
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

/// Through a doorway: how far ahead on the line through the gap P aims (m).
const LOOKAHEAD: f64 = 0.4;
/// Through a doorway: P's cruising speed (m/s), below the TurtleBot3's 0.22 to keep turns tight.
const CRUISE: f64 = 0.15;

impl Scripted {
    /// The action that brings `(θ, v)` closest to `(heading, speed)`: the two errors weighed
    /// by what the largest action changes in one step, ties to the lower index.
    fn steer(&self, theta: f64, v: f64, heading: f64, speed: f64) -> usize {
        let c = &self.config;
        let a = c.actions;
        let heading_error = wrap_angle(heading - theta);
        let speed_error = speed - v;
        let turn = (a.dw * a.angular_levels as f64 * c.dt).max(1e-9);
        let push = (a.dv * a.linear_levels as f64).max(1e-9);
        let cost = |k: usize| {
            let inc = a.decode(k).expect("k is below count()");
            let h = (heading_error - inc.angular * c.dt) / turn;
            let s = (speed_error - inc.linear) / push;
            h * h + s * s
        };
        (0..a.count())
            .min_by(|&x, &y| cost(x).total_cmp(&cost(y)))
            .unwrap_or(0)
    }

    /// The pair's joint action through the doorway, from P's view `(s^P, s^I, jambs in P's
    /// frame)`.
    fn through_doorway(&self, o_p: &[f32], actions: &mut [usize]) {
        let c = &self.config;
        let f = |k: usize| o_p[k] as f64;
        let (px, py, pt, pv) = (f(0), f(1), f(2), f(3));
        let (ix, iy, it, iv) = (f(4), f(5), f(6), f(7));
        // The jambs back in the world frame, then the gap's centre, along (u) and normal (n).
        let (sn, cs) = pt.sin_cos();
        let world = |x: f64, y: f64| [px + x * cs - y * sn, py + x * sn + y * cs];
        let left = world(f(8), f(9));
        let right = world(f(10), f(11));
        let centre = [(left[0] + right[0]) / 2.0, (left[1] + right[1]) / 2.0];
        let width = (left[0] - right[0]).hypot(left[1] - right[1]).max(1e-9);
        let u = [(left[0] - right[0]) / width, (left[1] - right[1]) / width];
        let n = [u[1], -u[0]];
        let side = |x: f64, y: f64| (x - centre[0]) * n[0] + (y - centre[1]) * n[1];
        let (s_p, s_i) = (side(px, py), side(ix, iy));
        let clear = c.doorway.robot_radius + c.doorway.wall_thickness;
        // P: along the line through the gap until I is clear of the wall, then to the goal.
        let target = if s_i < clear {
            let ahead = s_p + LOOKAHEAD;
            [centre[0] + n[0] * ahead, centre[1] + n[1] * ahead]
        } else {
            c.doorway.goal
        };
        let heading_p = (target[1] - py).atan2(target[0] - px);
        // I: towards P, at the speed that keeps the object's length (a towed cart).
        let (dx, dy) = (px - ix, py - iy);
        let d = dx.hypot(dy);
        let bearing = dy.atan2(dx);
        let error = d - c.sigma;
        // P slows while I is out of its place behind it (turned away, or too far or near).
        let behind = wrap_angle(pt - bearing).abs() < 0.6 && error.abs() < 0.05;
        let speed_p = if behind { CRUISE } else { 0.3 * CRUISE };
        let speed_i = (pv * wrap_angle(pt - bearing).cos() + 2.0 * error).clamp(0.0, c.v_max);
        actions[0] = self.steer(pt, pv, heading_p, speed_p);
        actions[1] = self.steer(it, iv, bearing, speed_i);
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
        if self.config.doorway.enabled {
            self.through_doorway(obs[0], actions);
            return Ok(());
        }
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
            reason: if self.config.doorway.enabled {
                "P lines up on the gap and passes it with I trailing, then heads for the goal"
                    .into()
            } else {
                "each robot turns to θ*, then holds v*".into()
            },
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
