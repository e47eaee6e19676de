//! Free-running over RustDDS on this machine: the simulator bridge steps at 10 Hz on the
//! robots' `cmd_vel`, both policy nodes decide on their odometry as it comes, nothing waits
//! for anything. A trained pair must then succeed about as often as `slicc eval` says.

mod common;

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use slicc::train::run::{load_trained, trained_episodes};
use slicc_ros::node::run_sim;

#[test]
fn free_running_episodes_succeed_about_as_often_as_slicc_eval_says() {
    let run = common::fixture();
    let (config, mut learner) = load_trained(&run).unwrap();
    let trained = trained_episodes(&run, &config).unwrap();
    let (eval, _) = slicc::train::eval::evaluate(
        &slicc::env::Simulators::KINEMATIC,
        &config.env,
        learner.as_mut(),
        20,
        config.seed,
        trained,
    )
    .unwrap();
    let episodes = 3;
    // The episodes run at once, each on its own DDS domain (100.., 116.., 132..: apart from
    // every other test's): at 10 Hz in real time, one after another they took a minute.
    let results: Vec<_> = std::thread::scope(|s| {
        let runs: Vec<_> = (0..episodes)
            .map(|k| {
                let run = &run;
                s.spawn(move || {
                    let mut sim =
                        common::bridge(run, common::domain(100 + 16 * k as u16), false, k);
                    sim.timeout = 20.0;
                    common::episode(&sim, |_| {}).expect("the episode ran")
                })
            })
            .collect();
        runs.into_iter().map(|r| r.join().unwrap()).collect()
    });
    let mut successes = 0;
    for (k, result) in results.iter().enumerate() {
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

/// Any `cmd_vel` drives the bridge, a teleop's say: a constant 0.1 m/s (as `Twist`) is reached
/// one increment a step, and once the commands stop the robots slow down to a stop.
#[test]
fn a_teleop_cmd_vel_drives_the_bridge_robots() {
    use slicc_ros::msgs::{Odometry, Twist, types};
    use slicc_ros::node::{Ros, command_qos, context, drain, sensor_qos, topic_in};
    use std::time::{Duration, Instant};

    let domain = common::domain(58);
    let stop = Arc::new(AtomicBool::new(false));
    let mut sim = common::bridge(&common::fixture(), domain, false, 0);
    sim.stamped = false;
    sim.timeout = 20.0;
    let bridge = {
        let stop = stop.clone();
        std::thread::spawn(move || run_sim(&sim, &stop))
    };
    let ctx = context(domain).unwrap();
    let mut ros = Ros::new(&ctx, "/", "test_teleop").unwrap();
    let namespaces = ["/robot_p", "/robot_i"];
    let cmds: Vec<ros2_client::Publisher<Twist>> = namespaces
        .iter()
        .map(|ns| {
            ros.publisher(&topic_in(ns, "cmd_vel"), types::twist(), command_qos())
                .unwrap()
        })
        .collect();
    let odoms: Vec<ros2_client::Subscription<Odometry>> = namespaces
        .iter()
        .map(|ns| {
            ros.subscription(&topic_in(ns, "odom"), types::odometry(), sensor_qos())
                .unwrap()
        })
        .collect();
    let mut latest: Vec<Option<Odometry>> = vec![None, None];
    // Drive for `seconds` (commanding `speed`, or nothing), then the latest odometry.
    let mut drive = |speed: Option<f64>, seconds: f64| {
        let start = Instant::now();
        while start.elapsed().as_secs_f64() < seconds {
            if let Some(v) = speed {
                for p in &cmds {
                    p.publish(Twist::planar(v, 0.0)).unwrap();
                }
            }
            std::thread::sleep(Duration::from_millis(100));
            for (k, sub) in odoms.iter().enumerate() {
                if let Some(o) = drain(sub, &mut |e| panic!("{e}")).pop() {
                    latest[k] = Some(o);
                }
            }
        }
        latest.clone()
    };
    // Discovery first: odometry at the start, nothing moving yet.
    let start = drive(None, 2.0);
    let x0: Vec<f64> = start
        .iter()
        .map(|o| {
            o.as_ref()
                .expect("the bridge's odometry")
                .pose
                .pose
                .position
                .x
        })
        .collect();
    // 0.1 m/s is 2.5 steps of 2 dv: reached within a second, held after.
    let driven = drive(Some(0.1), 2.5);
    for (k, o) in driven.iter().enumerate() {
        let o = o.as_ref().unwrap();
        let (v, x) = (o.twist.twist.linear.x, o.pose.pose.position.x);
        eprintln!("robot {k}: v {v:.3} m/s, moved {:.3} m", x - x0[k]);
        assert!(
            (v - 0.1).abs() < 0.05,
            "robot {k} at {v} m/s, commanded 0.1"
        );
        assert!(x - x0[k] > 0.1, "robot {k} moved {} m", x - x0[k]);
    }
    // The commands stop: past the 0.6 s timeout the robots slow down to a stop.
    let halted = drive(None, 2.5);
    for (k, o) in halted.iter().enumerate() {
        let v = o.as_ref().unwrap().twist.twist.linear.x;
        eprintln!("robot {k}: {v:.3} m/s after the commands stopped");
        assert!(v.abs() < 0.03, "robot {k} still at {v} m/s");
    }
    stop.store(true, Ordering::SeqCst);
    let ended = bridge.join().expect("no panic");
    assert!(
        ended.is_err_and(|e| e.contains("stopped")),
        "the bridge stopped on request"
    );
}
