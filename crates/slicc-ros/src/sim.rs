//! The simulators as ROS robots, as logic without a network: per robot odometry out, and a
//! command in per step. In lockstep the task steps once every robot's decision of the
//! current step has arrived, so a ROS episode is `slicc eval`'s first episode, bit for bit.

use slicc::env::TransportTask;
use slicc::env::dynamics::RobotState;
use slicc::train::RunConfig;
use slicc::train::eval::{TrajectoryStep, trajectory_csv};

use crate::msgs::{
    Header, Odometry, Point, Pose, PoseWithCovariance, Quaternion, Time, Twist, TwistWithCovariance,
};

/// The task stepped by the robots' decisions.
pub struct SimLogic {
    config: RunConfig,
    task: Box<dyn TransportTask>,
    seq: u64,
    pending: Vec<Option<usize>>,
    rewards: Vec<f64>,
    trajectory: Vec<TrajectoryStep>,
    done: bool,
}

impl SimLogic {
    /// The task of `config` (its simulator: kinematic or physics) with the environment
    /// randomness `slicc eval` uses for the run's seed, at the start of its first episode;
    /// with `skip > 0`, at the start pose of its episode `skip` (the noise that follows is
    /// not that episode's: `slicc eval` spent it on the episodes before).
    pub fn new(config: RunConfig, skip: usize) -> Result<Self, String> {
        if config.env.followers != 1 {
            return Err(format!(
                "env.followers = {}: the ROS bridge drives the pair",
                config.env.followers
            ));
        }
        let eval_seed = slicc::train::eval::environment_seed(config.seed);
        let mut task = slicc::env::build_task(&config.env, eval_seed).map_err(|e| e.to_string())?;
        for _ in 0..=skip {
            task.reset(None);
        }
        let robots = task.agents().len();
        Ok(Self {
            config,
            task,
            seq: 0,
            pending: vec![None; robots],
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

    /// Robot `k`'s odometry now: its pose in the task frame (frame `odom`), its speed in the
    /// body frame, stamped with the step's simulated time `seq · dt`.
    pub fn odometry(&self, k: usize) -> Odometry {
        let s: RobotState = self.task.robots()[k];
        let nanos = (self.seq as f64 * self.config.env.dt * 1e9).round() as i64;
        Odometry {
            header: Header {
                stamp: Time::from_nanos(nanos),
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

    /// Steps the task with one action per robot, recording the step as `slicc eval
    /// --trajectory` does.
    pub fn step(&mut self, actions: &[usize]) -> Result<(), String> {
        let status = self
            .task
            .step(actions, &mut self.rewards)
            .map_err(|e| e.to_string())?;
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
