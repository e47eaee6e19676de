//! The whole stack over RustDDS on this machine: the simulator bridge and both policy nodes
//! in lockstep play `slicc eval`'s first episode of the run, bit for bit.

mod common;

use slicc::learn::LearnerKind;
use slicc::train::run::{load_trained, trained_episodes};

#[test]
fn a_lockstep_ros_episode_is_slicc_evals_first_episode() {
    lockstep_episode("lockstep", false);
}

/// The same, the nodes on the bridge's `/clock` (use_sim_time): their watchdog and stamps on
/// simulated time change nothing they decide.
#[test]
fn a_lockstep_episode_on_simulated_time_is_the_same() {
    lockstep_episode("lockstep-sim-time", true);
}

fn lockstep_episode(name: &str, use_sim_time: bool) {
    let run = common::small_run(name, LearnerKind::Slicc);
    // `slicc eval --run DIR --trajectory`: the first greedy episode.
    let (config, mut learner) = load_trained(&run).unwrap();
    let trained = trained_episodes(&run, &config).unwrap();
    let (_, steps) = slicc::train::eval::evaluate(
        &slicc::env::Simulators::KINEMATIC,
        &config.env,
        learner.as_mut(),
        1,
        config.seed,
        trained,
    )
    .unwrap();
    let expected = slicc::train::eval::trajectory_csv(&steps, &config.env.actions);

    let domain = common::domain(if use_sim_time { 26 } else { 10 });
    let sim = common::bridge(&run, domain, true, 0);
    let result = common::episode(&sim, |cfg| cfg.use_sim_time = use_sim_time);
    let result = result.expect("the episode ran");
    eprintln!(
        "lockstep episode over DDS (use_sim_time {use_sim_time}): {} steps, success {}",
        result.steps, result.success
    );
    assert_eq!(result.steps as usize, steps.len());
    assert_eq!(result.trajectory_csv, expected);
    common::remove(&run);
}
