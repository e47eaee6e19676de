//! The simulators as ROS robots, as logic without a network: per robot odometry out, and a
//! command in per step. In lockstep the task steps once every robot's decision of the
//! current step has arrived, so a ROS episode is `slicc eval`'s first episode, bit for bit.
//! Free-running, the task steps at its rate on each robot's latest `cmd_vel`, decoded to the
//! task's nearest action ([`nearest_action`]).

use std::sync::atomic::{AtomicBool, Ordering};

use slicc::env::dynamics::RobotState;
use slicc::env::{ActionSet, TransportTask};
use slicc::train::RunConfig;
use slicc::train::eval::{TrajectoryStep, trajectory_csv};

use crate::msgs::{
    Header, Odometry, Point, Pose, PoseWithCovariance, Quaternion, Time, Twist, TwistWithCovariance,
};

/// The largest `--episode` of the bridge: its start pose is drawn after those of every
/// episode before it.
pub const MAX_EPISODE: usize = 1_000_000;

/// The task stepped by the robots' decisions.
pub struct SimLogic {
    config: RunConfig,
    task: Box<dyn TransportTask>,
    seq: u64,
    pending: Vec<Option<usize>>,
    /// Each robot's commanded speed, integrated from its actions as the policy nodes do
    /// (eq. 4 without noise, clamped to `v_max`): what a `cmd_vel` is decoded against.
    commanded: Vec<f64>,
    rewards: Vec<f64>,
    trajectory: Vec<TrajectoryStep>,
    done: bool,
}

impl SimLogic {
    /// The task of `config` (its simulator: kinematic or physics) with the environment
    /// randomness `slicc eval` uses for the run's seed, at the start of its first episode;
    /// with `skip > 0`, at the start pose of its episode `skip` (the noise that follows is
    /// not that episode's: `slicc eval` spent it on the episodes before). `skip` is at most
    /// [`MAX_EPISODE`].
    pub fn new(config: RunConfig, skip: usize) -> Result<Self, String> {
        Self::starting_at(config, skip, &AtomicBool::new(false))
    }

    /// [`SimLogic::new`], giving up with an error once `stop` is raised (a signal while the
    /// start poses before episode `skip` are drawn).
    pub fn starting_at(config: RunConfig, skip: usize, stop: &AtomicBool) -> Result<Self, String> {
        if config.env.followers != 1 {
            return Err(format!(
                "env.followers = {}: the ROS bridge drives the pair",
                config.env.followers
            ));
        }
        // The start poses come from one stream, episode after episode: reaching episode n
        // takes n resets (about 45 ns each on the kinematic task), so n is bounded.
        if skip > MAX_EPISODE {
            return Err(format!(
                "--episode {skip}: allowed is 0 to {MAX_EPISODE} (the start pose of episode n is drawn after those of the n episodes before it)"
            ));
        }
        let eval_seed = slicc::train::eval::environment_seed(config.seed);
        // A run trained with `env.simulator = "physics"` is bridged on the rigid-body simulator.
        let mut task = slicc_physics::simulators()
            .build(&config.env, eval_seed)
            .map_err(|e| e.to_string())?;
        for k in 0..=skip {
            if k % 1024 == 0 && stop.load(Ordering::SeqCst) {
                return Err(format!("stopped while reaching episode {skip} (at {k})"));
            }
            task.reset(None);
        }
        let robots = task.agents().len();
        Ok(Self {
            config,
            task,
            seq: 0,
            pending: vec![None; robots],
            commanded: vec![0.0; robots],
            rewards: vec![0.0; robots],
            trajectory: Vec::new(),
            done: false,
        })
    }

    /// The current step number (0 at the start).
    pub fn seq(&self) -> u64 {
        self.seq
    }

    /// Whether the episode ended.
    pub fn done(&self) -> bool {
        self.done
    }

    /// The run config being simulated.
    pub fn config(&self) -> &RunConfig {
        &self.config
    }

    /// The simulated time: the step number times `dt` (what `/clock` says).
    pub fn time(&self) -> Time {
        Time::from_nanos((self.seq as f64 * self.config.env.dt * 1e9).round() as i64)
    }

    /// Robot `k`'s odometry now: its pose in the task frame (frame `odom`), its speed in the
    /// body frame, stamped with the simulated time.
    pub fn odometry(&self, k: usize) -> Odometry {
        let s: RobotState = self.task.robots()[k];
        Odometry {
            header: Header {
                stamp: self.time(),
                frame_id: "odom".into(),
            },
            child_frame_id: "base_footprint".into(),
            pose: PoseWithCovariance {
                pose: Pose {
                    position: Point {
                        x: s.x,
                        y: s.y,
                        z: 0.0,
                    },
                    orientation: Quaternion::from_yaw(s.theta),
                },
                ..Default::default()
            },
            twist: TwistWithCovariance {
                twist: Twist::planar(s.v, 0.0),
                ..Default::default()
            },
        }
    }

    /// Robot `k` decided `action` for step `seq`. Once every robot decided the current step,
    /// the task steps; returns whether it did. Decisions for other steps are ignored.
    pub fn on_decision(&mut self, k: usize, seq: u64, action: usize) -> Result<bool, String> {
        if self.done || seq % (1 << 24) != self.seq % (1 << 24) {
            return Ok(false);
        }
        self.pending[k] = Some(action);
        if self.pending.iter().all(Option::is_some) {
            let actions: Vec<usize> = self.pending.iter().map(|a| a.expect("all set")).collect();
            self.step(&actions)?;
            return Ok(true);
        }
        Ok(false)
    }

    /// The action robot `k`'s velocity command `twist` asks for: see [`nearest_action`].
    pub fn action_of(&self, k: usize, twist: &Twist) -> usize {
        let env = &self.config.env;
        nearest_action(&env.actions, self.commanded[k], env.v_max, twist)
    }

    /// Steps the task with one action per robot, recording the step as `slicc eval
    /// --trajectory` does.
    pub fn step(&mut self, actions: &[usize]) -> Result<(), String> {
        let status = self
            .task
            .step(actions, &mut self.rewards)
            .map_err(|e| e.to_string())?;
        let env = &self.config.env;
        for (c, &a) in self.commanded.iter_mut().zip(actions) {
            let inc = env.actions.decode(a).unwrap_or_default();
            *c = (*c + inc.linear).clamp(-env.v_max, env.v_max);
        }
        let info = self.task.info();
        self.trajectory.push(TrajectoryStep {
            time: info.t as f64 * self.config.env.dt,
            states: self
                .task
                .robots()
                .iter()
                .map(RobotState::to_array)
                .collect(),
            actions: actions.to_vec(),
            terms: info.terms,
            rewards: self.rewards.clone(),
            distance_error: info.distance_error,
            object: self.task.object_pose(),
        });
        self.seq += 1;
        self.pending.iter_mut().for_each(|p| *p = None);
        self.done = status.done();
        Ok(())
    }

    /// The episode so far, in the CSV format of `slicc eval --trajectory`.
    pub fn trajectory_csv(&self) -> String {
        trajectory_csv(&self.trajectory, &self.config.env.actions)
    }

    /// Whether the finished episode succeeded.
    pub fn success(&self) -> Option<bool> {
        self.task.info().outcome.map(|o| o.success())
    }
}

/// The task action a velocity command asks of a robot whose commanded speed is `commanded`.
/// An action of the task either adds a linear increment to the commanded speed (eq. 4) or
/// turns at a rate for one step (eq. 3), never both; so a turn rate of at least half the
/// smallest step `dw` picks the turn nearest it, and otherwise the increment (or none) that
/// brings the commanded speed nearest `linear.x` is taken, the smaller on a tie. A policy
/// node's command decodes to its own action, but where `v_max` clamps the speed (then an
/// increment and none move the robot alike); any other command, a teleop's say, is followed
/// at the task's acceleration, one step at a time. A non-finite command is none.
pub fn nearest_action(actions: &ActionSet, commanded: f64, v_max: f64, twist: &Twist) -> usize {
    let (v, w) = (twist.linear.x, twist.angular.z);
    if !(v.is_finite() && w.is_finite()) {
        return 0;
    }
    let turn = actions.angular_levels > 0 && w.abs() >= actions.dw / 2.0;
    let mut best = (0, f64::INFINITY, f64::INFINITY);
    for a in 0..actions.count() {
        let inc = actions.decode(a).expect("within count");
        let (miss, size) = if turn {
            if inc.angular == 0.0 {
                continue;
            }
            ((inc.angular - w).abs(), inc.angular.abs())
        } else {
            if inc.angular != 0.0 {
                continue;
            }
            let speed = (commanded + inc.linear).clamp(-v_max, v_max);
            ((speed - v).abs(), inc.linear.abs())
        };
        if miss < best.1 - 1e-12 || (miss <= best.1 + 1e-12 && size < best.2) {
            best = (a, miss, size);
        }
    }
    best.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_far_episode_is_refused_and_a_stop_is_heard() {
        // Before: usize::MAX spun at 100% CPU, deaf to signals; 1e8 took 4.5 s.
        for far in [MAX_EPISODE + 1, usize::MAX] {
            let e = SimLogic::new(RunConfig::default(), far)
                .err()
                .expect("refused");
            assert!(
                e.contains(&format!("--episode {far}")) && e.contains("0 to 1000000"),
                "{e}"
            );
        }
        let stop = AtomicBool::new(true);
        let e = SimLogic::starting_at(RunConfig::default(), MAX_EPISODE, &stop)
            .err()
            .expect("stopped");
        assert!(e.contains("stopped"), "{e}");
        assert!(SimLogic::new(RunConfig::default(), 3).is_ok());
    }

    #[test]
    fn a_policy_command_decodes_to_its_action() {
        let actions = ActionSet::default();
        let v_max = 0.22;
        for commanded in [0.0, 0.02, 0.1, -0.06, 0.19] {
            for a in 0..actions.count() {
                let inc = actions.decode(a).unwrap();
                let speed = (commanded + inc.linear).clamp(-v_max, v_max);
                let twist = Twist::planar(speed, inc.angular);
                assert_eq!(
                    nearest_action(&actions, commanded, v_max, &twist),
                    a,
                    "commanded {commanded}, action {a}"
                );
            }
        }
    }

    #[test]
    fn other_commands_are_followed_one_step_at_a_time() {
        let actions = ActionSet::default();
        // A teleop's 0.2 m/s from standstill: the largest increment, v+2 (index 4).
        assert_eq!(
            nearest_action(&actions, 0.0, 0.22, &Twist::planar(0.2, 0.0)),
            4
        );
        // Already at the speed: none.
        assert_eq!(
            nearest_action(&actions, 0.2, 0.22, &Twist::planar(0.2, 0.0)),
            0
        );
        // At v_max, asking for more: none (the clamp makes v+1 the same move).
        assert_eq!(
            nearest_action(&actions, 0.22, 0.22, &Twist::planar(0.3, 0.0)),
            0
        );
        // A fast left turn: w+2 (index 8); a slight one below dw/2 is no turn.
        assert_eq!(
            nearest_action(&actions, 0.1, 0.22, &Twist::planar(0.1, 1.5)),
            8
        );
        assert_eq!(
            nearest_action(&actions, 0.1, 0.22, &Twist::planar(0.1, 0.05)),
            0
        );
        // Stop from 0.1 m/s: v-2 (index 1); NaN: none.
        assert_eq!(
            nearest_action(&actions, 0.1, 0.22, &Twist::planar(0.0, 0.0)),
            1
        );
        assert_eq!(
            nearest_action(&actions, 0.1, 0.22, &Twist::planar(f64::NAN, 0.0)),
            0
        );
    }
}
