//! The per-step game of paper section IV-C: each decision step is a bimatrix game between P's
//! payoff matrix `Q^P(o^P, ·, ·)` and I's payoff vector `Q^I(o^I, ·)`; and the other rules a
//! learner can pick a joint action by (`team` is the same game with several followers): the centralized joint argmax, a Nash equilibrium.

pub mod joint;
pub mod nash;
pub mod payoff;
pub mod stackelberg;
pub mod team;

pub use joint::joint_argmax;
pub use nash::{Equilibrium, NashSolver, pure_equilibria};
pub use payoff::{GameError, PayoffMatrix, argmax};
pub use stackelberg::{
    StackelbergDecision, best_response, expected_pair, leader_action, leader_decision, solve,
};
