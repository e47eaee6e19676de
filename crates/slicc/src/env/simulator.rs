//! The transport task behind one object-safe trait, whichever simulator moves the robots, and
//! the one place that builds it from a config. The physics simulator lives in its own crate
//! (`slicc-physics`, on rapier2d) so the core stays quick to build; a program that links it
//! hands its builder in as a [`Simulators`] value, as it hands in a user task's factory.

use super::api::MultiAgentEnv;
use super::config::TransportConfig;
use super::dynamics::RobotState;
use super::kinematic::TransportEnv;
use super::physics_config::Simulator;
use super::task::StepInfo;
use crate::error::ConfigError;

/// An environment of the transport task: the [`MultiAgentEnv`] the learners drive, plus what
/// training, evaluation and checkpoints need from it.
pub trait TransportTask: MultiAgentEnv {
    /// Diagnostics of the last step (or of the reset, before any step): the reward terms,
    /// the formation's error and, on the last step, the three success conditions.
    fn info(&self) -> &StepInfo;
    /// The task's configuration.
    fn config(&self) -> &TransportConfig;
    /// The robots' states `[P, I]` (`[P, I_1, .., I_k]`), in the policy's space (as
    /// observed, before noise).
    fn robots(&self) -> &[RobotState];
    /// Switches the config's `malfunction` on or off; the trainer does so before each
    /// episode, by episode number.
    fn set_malfunctioning(&mut self, on: bool);
    /// Whether the config's `malfunction` is on.
    fn malfunctioning(&self) -> bool;
    /// Pose `(x, y, θ)` of the carried object, where the simulator has one as a body.
    fn object_pose(&self) -> Option<[f64; 3]> {
        None
    }
}

impl TransportTask for TransportEnv {
    fn info(&self) -> &StepInfo {
        TransportEnv::info(self)
    }
    fn config(&self) -> &TransportConfig {
        TransportEnv::config(self)
    }
    fn robots(&self) -> &[RobotState] {
        TransportEnv::robots(self)
    }
    fn set_malfunctioning(&mut self, on: bool) {
        TransportEnv::set_malfunctioning(self, on)
    }
    fn malfunctioning(&self) -> bool {
        TransportEnv::malfunctioning(self)
    }
}

/// Builds a physics environment from a config (which it validates) and a seed.
pub type PhysicsBuilder = fn(&TransportConfig, u64) -> Result<Box<dyn TransportTask>, ConfigError>;

/// The simulators a program can build the transport task with: the kinematic model always,
/// the rigid-body simulator where the program links `slicc-physics` and hands its builder
/// in (`slicc_physics::simulators()`), as a program hands in a user task's factory. Nothing
/// is registered globally: what a function can build is in its arguments.
#[derive(Clone, Copy, Default)]
pub struct Simulators {
    physics: Option<PhysicsBuilder>,
}

impl std::fmt::Debug for Simulators {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Simulators")
            .field("physics", &self.physics.is_some())
            .finish()
    }
}

impl Simulators {
    /// The kinematic model only: what the core crate builds on its own.
    pub const KINEMATIC: Self = Self { physics: None };

    /// The kinematic model and the physics simulator `physics` builds.
    pub const fn with_physics(physics: PhysicsBuilder) -> Self {
        Self {
            physics: Some(physics),
        }
    }

    /// Whether `simulator = "physics"` configs can be built.
    pub fn has_physics(&self) -> bool {
        self.physics.is_some()
    }

    /// The environment `config.simulator` asks for, its randomness streams from `seed`.
    pub fn build(
        &self,
        config: &TransportConfig,
        seed: u64,
    ) -> Result<Box<dyn TransportTask>, ConfigError> {
        match config.simulator {
            Simulator::Kinematic => Ok(Box::new(TransportEnv::new(config.clone(), seed)?)),
            Simulator::Physics => match self.physics {
                Some(builder) => builder(config, seed),
                None => Err(ConfigError::Inconsistent {
                    field: "env.simulator".into(),
                    reason: "\"physics\" needs the slicc-physics crate, which was not handed \
                             in here: use the `slicc` command, or pass \
                             `slicc_physics::simulators()` (or \
                             `EnvSource::Builtin(slicc_physics::simulators())`) where you \
                             build, train or evaluate"
                        .into(),
                }),
            },
        }
    }
}
