//! A small task of the user's own: two movers carry a bench along a corridor of cells to its
//! far end. Each mover steps left, stays or steps right; the bench is 2 cells long and breaks
//! if its ends move apart by more than a cell or come together. The leader (here "front")
//! sees both movers; the follower ("back") sees only where it is. A cell of progress of the
//! bench's middle pays 1 (a shaping toward the end: without it, random exploration almost never
//! reaches the reward at the end), every step costs 0.1, reaching the end pays 5, a broken bench
//! costs 5 and ends the episode.
//!
//! It implements `slicc::env::MultiAgentEnv` and nothing else of slicc's: the library's
//! trainer, run folder, checkpoints, resume, evaluation, inspect and ONNX export take it as it
//! is (see `main.rs`).

use slicc::env::{AgentSpec, EnvError, MultiAgentEnv, Outcome, StepStatus};

/// Cells of the corridor, 0 to `LENGTH - 1`.
pub const LENGTH: i32 = 8;
/// The bench's length in cells: the front mover is this far ahead of the back one.
pub const BENCH: i32 = 2;
/// Steps before the time limit.
pub const MAX_STEPS: usize = 30;

/// The corridor task.
pub struct Corridor {
    agents: [AgentSpec; 2],
    /// Positions of the front and back movers.
    front: i32,
    back: i32,
    t: usize,
    done: bool,
    success: Option<bool>,
    rng: u64,
}

impl Corridor {
    /// A corridor whose starts are drawn from `seed`.
    pub fn new(seed: u64) -> Self {
        Self {
            agents: [
                AgentSpec {
                    name: "front",
                    observation_size: 2,
                    action_count: 3,
                    observation_scale: vec![LENGTH as f32; 2],
                },
                AgentSpec {
                    name: "back",
                    observation_size: 1,
                    action_count: 3,
                    observation_scale: vec![LENGTH as f32],
                },
            ],
            front: BENCH,
            back: 0,
            t: 0,
            done: true,
            success: None,
            rng: seed,
        }
    }

    /// SplitMix64: the task's own small generator.
    fn next(&mut self) -> u64 {
        self.rng = self.rng.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.rng;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
}

impl MultiAgentEnv for Corridor {
    fn agents(&self) -> &[AgentSpec] {
        &self.agents
    }

    fn reset(&mut self, seed: Option<u64>) {
        if let Some(seed) = seed {
            self.rng = seed;
        }
        self.back = (self.next() % 3) as i32;
        self.front = self.back + BENCH;
        self.t = 0;
        self.done = false;
        self.success = None;
    }

    fn observe(&self, agent: usize, out: &mut [f32]) {
        match agent {
            0 => {
                out[0] = self.front as f32;
                out[1] = self.back as f32;
            }
            _ => out[0] = self.back as f32,
        }
    }

    fn step(&mut self, actions: &[usize], rewards: &mut [f64]) -> Result<StepStatus, EnvError> {
        if self.done {
            return Err(EnvError::EpisodeOver);
        }
        if actions.len() != 2 {
            return Err(EnvError::WrongArity {
                expected: 2,
                got: actions.len(),
            });
        }
        for (agent, &action) in actions.iter().enumerate() {
            if action >= 3 {
                return Err(EnvError::InvalidAction {
                    agent,
                    action,
                    count: 3,
                });
            }
        }
        let step = |a: usize| a as i32 - 1; // 0: left, 1: stay, 2: right
        let middle = self.front + self.back;
        self.front = (self.front + step(actions[0])).clamp(0, LENGTH - 1);
        self.back = (self.back + step(actions[1])).clamp(0, LENGTH - 1);
        self.t += 1;
        let gap = self.front - self.back;
        let broken = !(BENCH - 1..=BENCH + 1).contains(&gap);
        let arrived = !broken && self.front == LENGTH - 1 && gap == BENCH;
        let progress = (self.front + self.back - middle) as f64 / 2.0;
        let reward = if broken {
            -5.0
        } else if arrived {
            5.0 + progress - 0.1
        } else {
            progress - 0.1
        };
        // Both movers are paid the same: a cooperative task.
        rewards[0] = reward;
        rewards[1] = reward;
        let status = StepStatus {
            terminated: broken || arrived,
            truncated: !broken && !arrived && self.t >= MAX_STEPS,
        };
        if status.done() {
            self.done = true;
            self.success = Some(arrived);
        }
        Ok(status)
    }

    fn outcome(&self) -> Outcome {
        Outcome {
            success: self.success,
            conditions: None,
        }
    }

    /// Both movers are paid the team's reward: the team's return is one mover's.
    fn team_return(&self, returns: &[f64]) -> f64 {
        returns[0]
    }
}
