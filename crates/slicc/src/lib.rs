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
//!
//! Also [`bench`](mod@bench) (what a training step costs, for `slicc bench`), [`checkpoint`] (the state
//! format a learner saves into), [`fsio`] (atomic writes) and [`onnx`] (a run's networks as ONNX
//! models, for `slicc export`).
//!
//! The public items of these modules are the supported API: a learner of your own implements
//! [`learn::Learner`] on [`learn::QNetwork`]s built by [`learn::parts::build`]; a simulator
//! of your own implements [`env::TransportTask`] with [`env::task`]'s shared scoring (as
//! `slicc-physics` does). The SIMD kernels, the activation buffers and the bootstrap cache are
//! internal; the fuzz targets' entry points need the `fuzzing` feature and the crash tests'
//! hooks the `fault-injection` feature.
//!
//! ## Use
//!
//! Train SLiCC on the paper's task (here a few episodes of a small network), then evaluate its
//! policy greedily and ask it for one decision:
//!
//! ```
//! use slicc::learn::{FactValue, Learner};
//! use slicc::train::{RunConfig, Trainer};
//!
//! let mut config = RunConfig::default(); // SLiCC, RP_alpha, the paper's task and defaults
//! config.episodes = 3;
//! config.learn.hidden = 32;
//! let mut trainer = Trainer::new(config.clone())?;
//! while !trainer.is_done() {
//!     let episode = trainer.train_episode()?;
//!     println!("episode {}: reward {:.2}", episode.episode, episode.reward);
//! }
//! let greedy = trainer.evaluate(5)?; // ε = 0, with the policy weights
//! assert_eq!(greedy.episodes, 5);
//!
//! // A learner of its own, acting on observations (P: both robots, I: itself).
//! let env = slicc::env::Simulators::KINEMATIC.build(&config.env, 7)?;
//! let mut learner = slicc::learn::build(config.learner, &config.learn, env.agents(), 7);
//! let (o_p, o_i) = ([0.0, 0.25, 0.0, 0.0, 0.0, -0.25, 0.0, 0.0], [0.0, -0.25, 0.0, 0.0]);
//! let decision = learner.explain(&[&o_p[..], &o_i[..]])?; // SLiCC's: eqs. 5-7
//! let (a_p, a_i) = (decision.joint[0], decision.joint[1]);
//! assert!(a_p < 9 && a_i < 9);
//! assert_eq!(decision.fact("leader_action"), Some(&FactValue::Action(a_p)));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod bench;
pub mod checkpoint;
pub mod env;
pub mod error;
pub mod experiment;
mod fault;
pub mod fsio;
/// The fuzz targets' entry points (`fuzz/`); not part of the supported API.
#[cfg(any(test, feature = "fuzzing"))]
pub mod fuzzing;
pub mod game;
pub mod learn;
/// The networks (paper Fig. 4), QMIX's mixer, Adam and the losses: the `slicc-nn` crate.
pub use slicc_nn as nn;
pub mod onnx;
pub mod rng;
pub mod train;

pub use error::ConfigError;
