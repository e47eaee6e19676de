//! A small trained run for the tests.

use std::path::{Path, PathBuf};

use slicc::env::{RobotProfile, Scaling};
use slicc::learn::LearnerKind;
use slicc::train::{Run, RunConfig};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use slicc_ros::node::{RobotNodeConfig, SimNodeConfig, SimResult, run_robot, run_sim};
use slicc_ros::robot::{Origin, RobotSettings, Role};

#[allow(dead_code)]
/// Trains `learner` for a few episodes of a small network into a fresh directory.
pub fn small_run(name: &str, learner: LearnerKind) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("slicc-ros-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let mut config = RunConfig {
        learner,
        episodes: 30,
        ..RunConfig::default()
    };
    config.learn.hidden = 32;
    config.learn.batch_size = 16;
    if learner == LearnerKind::Centralized {
        config.env.reward = slicc::env::RewardPrototype::Global;
    }
    let mut run = Run::create(&dir, config, false).expect("a new run");
    while !run.is_done() {
        run.train_episode().expect("an episode");
    }
    dir
}

/// Removes a test's run directory.
#[allow(dead_code)]
pub fn remove(dir: &Path) {
    let _ = std::fs::remove_dir_all(dir);
}

/// A Burger's node in the task frame, unscaled, with the default watchdog and jump limit.
#[allow(dead_code)]
pub fn settings(role: Role) -> RobotSettings {
    RobotSettings {
        role,
        origin: Origin::Odom,
        profile: RobotProfile::burger(),
        scaling: Scaling::NONE,
        watchdog: 0.5,
        max_jump: 0.5,
    }
}

/// The trained pair of `tests/fixtures/rp-alpha` (its README says how it was made).
#[allow(dead_code)]
pub fn fixture() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/rp-alpha")
}

/// A DDS domain of the test's own (`base` plus the process id modulo 16), so other tests' or
/// a user's traffic stays apart. The tests' bases are 10, 26, 42, 58 and 74: every domain
/// stays at most 101, whose ports lie below Linux's ephemeral range (ROS's advice).
#[allow(dead_code)]
pub fn domain(base: u16) -> u16 {
    base + (std::process::id() % 16) as u16
}

/// The policy node of `role` for `run`: `/robot_p` or `/robot_i`, TwistStamped, in the task
/// frame, unscaled.
#[allow(dead_code)]
pub fn node(run: &Path, role: Role, domain: u16, lockstep: bool) -> RobotNodeConfig {
    RobotNodeConfig {
        run: run.to_path_buf(),
        settings: settings(role),
        namespace: match role {
            Role::Prosocial => "/robot_p".into(),
            Role::Introspective => "/robot_i".into(),
        },
        partner_topic: "/slicc/introspective".into(),
        stamped: true,
        lockstep,
        use_sim_time: false,
        domain,
        node_name: None,
        remaps: Vec::new(),
    }
}

/// The bridge for `run` on `domain`: `/robot_p` and `/robot_i`, TwistStamped, a 0.6 s
/// command timeout, giving up after 60 s without the robots.
#[allow(dead_code)]
pub fn bridge(run: &Path, domain: u16, lockstep: bool, episode: usize) -> SimNodeConfig {
    SimNodeConfig {
        run: run.to_path_buf(),
        namespaces: ["/robot_p".into(), "/robot_i".into()],
        lockstep,
        stamped: true,
        command_timeout: 0.6,
        domain,
        timeout: 60.0,
        episode,
    }
}

/// One episode of `sim` with both policy nodes of `sim.run` as threads (`node` as
/// [`node`] gives them, then `tweak`ed), stopped once it ends.
#[allow(dead_code)]
pub fn episode(
    sim: &SimNodeConfig,
    tweak: impl Fn(&mut RobotNodeConfig),
) -> Result<SimResult, String> {
    let stop = Arc::new(AtomicBool::new(false));
    let robots: Vec<_> = [Role::Prosocial, Role::Introspective]
        .into_iter()
        .map(|role| {
            let mut cfg = node(&sim.run, role, sim.domain, sim.lockstep);
            tweak(&mut cfg);
            let stop = stop.clone();
            std::thread::spawn(move || run_robot(&cfg, &stop))
        })
        .collect();
    let result = run_sim(sim, &AtomicBool::new(false));
    stop.store(true, Ordering::SeqCst);
    for r in robots {
        r.join().expect("no panic").expect("the node ran");
    }
    result
}
