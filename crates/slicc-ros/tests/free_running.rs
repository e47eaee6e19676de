//! Free-running over RustDDS on this machine: the simulator bridge steps at 10 Hz on the
//! robots' `cmd_vel`, both policy nodes decide on their odometry as it comes, nothing waits
//! for anything. A trained pair must then succeed about as often as `slicc eval` says.

mod common;

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use slicc::train::run::{load_trained, trained_episodes};
use slicc_ros::node::{SimNodeConfig, run_robot, run_sim};
use slicc_ros::robot::Role;

#[test]
fn free_running_episodes_succeed_about_as_often_as_slicc_eval_says() {
    let run = common::fixture();
    let (config, mut learner) = load_trained(&run).unwrap();
    let trained = trained_episodes(&run, &config).unwrap();
    let (eval, _) =
        slicc::train::eval::evaluate(&config.env, learner.as_mut(), 20, config.seed, trained)
            .unwrap();
    let domain = common::domain(140);
    let episodes = 3;
    let mut successes = 0;
    for k in 0..episodes {
        let stop = Arc::new(AtomicBool::new(false));
        let robots: Vec<_> = [Role::Prosocial, Role::Introspective]
            .into_iter()
            .map(|role| {
                let cfg = common::node(&run, role, domain, false);
                let stop = stop.clone();
                std::thread::spawn(move || run_robot(&cfg, &stop))
            })
            .collect();
        let sim = SimNodeConfig {
            run: run.clone(),
            namespaces: ["/robot_p".into(), "/robot_i".into()],
            lockstep: false,
            stamped: true,
            command_timeout: 0.6,
            domain,
            timeout: 20.0,
            episode: k,
        };
        let result = run_sim(&sim, &AtomicBool::new(false));
        stop.store(true, Ordering::SeqCst);
        for r in robots {
            r.join().expect("no panic").expect("the node ran");
        }
        let result = result.expect("the episode ran");
        eprintln!(
            "free-running episode {k} over DDS at 10 Hz: {} steps, success {}",
            result.steps, result.success
        );
        successes += usize::from(result.success);
    }
    // "About as often": one episode fewer than eval's ratio gives, at most.
    let floor = ((eval.success_ratio * episodes as f64).ceil() as usize).saturating_sub(1);
    eprintln!(
        "free-running: {successes} of {episodes} succeeded; slicc eval: {} of {}",
        eval.successes, eval.episodes
    );
    assert!(
        successes >= floor,
        "{successes} of {episodes} free-running episodes succeeded, slicc eval {:.2}",
        eval.success_ratio
    );
}
