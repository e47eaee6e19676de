//! # slicc
//!
//! Stackelberg Learning in Cooperative Control (Koh, Ding, Heckman, Chen, Roncone): two robots
//! carry an object together; the prosocial robot P sees both robots, the introspective robot I
//! sees only itself, and every decision step is a Stackelberg bimatrix game between their
//! learned Q-functions.
//!
//! The module tree mirrors the paper:
//!
//! | module | paper |
//! |---|---|
//! | [`env`](mod@env) | section III, eqs. 1-4 (dynamics) and section V-A (rewards, success) |
//! | [`game`] | section IV-C, eqs. 5-7 (the stage game) |
//! | [`learn`] | section IV-D, Algorithm 1, eqs. 10-12: SLiCC; section V: centralized and independent DQN |
//! | [`nn`] | Fig. 4: the Q-networks (one tanh hidden layer), Adam, the TD losses |
//! | [`train`] | Algorithm 1's episode loop, run configs, run directories |
//! | [`experiment`] | section V-C: sweeps over configs and seeds, reports and the paper's claims |
//! | [`rng`] | the seeded randomness streams that make a run a pure function of (config, seed) |

pub mod env;
pub mod error;
pub mod experiment;
mod fault;
pub mod fsio;
pub mod fuzzing;
pub mod game;
pub mod learn;
pub mod nn;
pub mod rng;
pub mod state;
pub mod train;

pub use error::ConfigError;
