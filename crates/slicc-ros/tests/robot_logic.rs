//! A policy node's logic with a made-up clock: the watchdog, the safety stops and bad input
//! (no network, no wall clock).

mod common;

use slicc::env::{RobotProfile, Scaling};
use slicc::learn::LearnerKind;
use slicc_ros::msgs::{Float32MultiArray, Odometry, Quaternion, Time};
use slicc_ros::robot::{RobotLogic, Role};

fn odom(x: f64, y: f64, yaw: f64, v: f64, step: i64) -> Odometry {
    let mut o = Odometry::default();
    o.header.stamp = Time::from_nanos(step * 100_000_000);
    o.pose.pose.position.x = x;
    o.pose.pose.position.y = y;
    o.pose.pose.orientation = Quaternion::from_yaw(yaw);
    o.twist.twist.linear.x = v;
    o
}

fn partner(seq: f32, x: f32, y: f32) -> Float32MultiArray {
    Float32MultiArray::labelled("seq,x,y,theta,v,b", vec![seq, x, y, 0.0, 0.0, 3.0])
}

#[test]
fn the_watchdog_stops_a_robot_whose_inputs_go_quiet() {
    let run = common::small_run("watchdog", LearnerKind::Slicc);
    // I: odometry fresh, then silent past the limit.
    let mut i = RobotLogic::new(&run, common::settings(Role::Introspective)).unwrap();
    assert!(i.decide(0.0).stopped.is_some(), "no odometry yet: stopped");
    i.on_odom(1.0, &odom(0.0, -0.25, 0.0, 0.0, 0)).unwrap();
    let moving = i.decide(1.2);
    assert!(moving.stopped.is_none() && moving.action.is_some());
    assert_eq!(moving.partner.as_ref().unwrap().data.len(), 6);
    let late = i.decide(1.51);
    assert_eq!(late.command, Default::default(), "zero velocity");
    assert!(late.stopped.unwrap().contains("odometry is 0.51 s old"));
    // P: its odometry fresh, the introspective robot's message gone (the node killed).
    let mut p = RobotLogic::new(&run, common::settings(Role::Prosocial)).unwrap();
    p.on_odom(0.0, &odom(0.0, 0.25, 0.0, 0.0, 0)).unwrap();
    p.on_partner(0.0, &partner(0.0, 0.0, -0.25)).unwrap();
    assert!(p.decide(0.1).stopped.is_none());
    p.on_odom(0.6, &odom(0.0, 0.25, 0.0, 0.0, 6)).unwrap();
    let alone = p.decide(0.6);
    assert_eq!(alone.command, Default::default());
    assert!(
        alone
            .stopped
            .unwrap()
            .contains("introspective robot's message is 0.60 s old")
    );
    common::remove(&run);
}

#[test]
fn the_prosocial_robot_stops_before_the_object_drops() {
    let run = common::small_run("drop", LearnerKind::Slicc);
    let mut p = RobotLogic::new(&run, common::settings(Role::Prosocial)).unwrap();
    p.on_odom(0.0, &odom(0.0, 0.25, 0.0, 0.0, 0)).unwrap();
    // I is 0.75 m away: the distance error 0.25 m is past the task's 0.2 m.
    p.on_partner(0.0, &partner(0.0, 0.0, -0.5)).unwrap();
    let out = p.decide(0.0);
    assert_eq!(out.command, Default::default());
    assert!(out.stopped.unwrap().contains("would be dropped"));
    common::remove(&run);
}

#[test]
fn bad_input_is_refused_with_the_reason_and_never_moves_the_robot() {
    let run = common::small_run("bad", LearnerKind::Slicc);
    let mut p = RobotLogic::new(&run, common::settings(Role::Prosocial)).unwrap();
    let e = p
        .on_odom(0.0, &odom(f64::NAN, 0.25, 0.0, 0.0, 0))
        .unwrap_err();
    assert!(e.contains("non-finite"), "{e}");
    assert!(p.decide(0.0).stopped.is_some());
    let e = p
        .on_partner(0.0, &Float32MultiArray::labelled("x", vec![1.0, 2.0]))
        .unwrap_err();
    assert!(e.contains("expected 6"), "{e}");
    p.on_odom(0.0, &odom(0.0, 0.25, 0.0, 0.0, 0)).unwrap();
    p.on_partner(0.0, &partner(0.0, 0.0, -0.25)).unwrap();
    assert!(p.decide(0.0).stopped.is_none());
    // A jump of meters: refused, and the robot stays stopped until the node restarts.
    let e = p.on_odom(0.1, &odom(3.0, 0.25, 0.0, 0.0, 1)).unwrap_err();
    assert!(e.contains("jumped 3.00 m"), "{e}");
    p.on_odom(0.2, &odom(0.0, 0.25, 0.0, 0.0, 2)).unwrap();
    p.on_partner(0.2, &partner(2.0, 0.0, -0.25)).unwrap();
    assert!(p.decide(0.2).stopped.unwrap().contains("jumped"));
    // A run of another learner: a clear error at start.
    let central = common::small_run("central", LearnerKind::Centralized);
    let e = RobotLogic::new(&central, common::settings(Role::Prosocial))
        .err()
        .unwrap();
    assert!(e.contains("SLiCC") && e.contains("centralized"), "{e}");
    common::remove(&run);
    common::remove(&central);
}

#[test]
fn commands_integrate_the_action_and_never_exceed_the_robot_limits() {
    let run = common::small_run("limits", LearnerKind::Slicc);
    let mut s = common::settings(Role::Introspective);
    // A slow robot and a generous scaling: the profile's limits still hold.
    s.profile = RobotProfile::kobuki();
    s.scaling = Scaling {
        linear: 10.0,
        angular: 10.0,
    };
    let mut i = RobotLogic::new(&run, s).unwrap();
    for step in 0..50 {
        let t = step as f64 * 0.1;
        i.on_odom(t, &odom(0.0, -0.25, 0.0, 0.0, step)).unwrap();
        let out = i.decide(t);
        assert!(out.command.linear.x.abs() <= RobotProfile::kobuki().max_linear);
        assert!(out.command.angular.z.abs() <= RobotProfile::kobuki().max_angular);
    }
    common::remove(&run);
}

#[test]
fn holding_repeats_the_last_command_until_the_watchdog_speaks() {
    let run = common::small_run("hold", LearnerKind::Slicc);
    let mut i = RobotLogic::new(&run, common::settings(Role::Introspective)).unwrap();
    assert!(
        i.hold(0.0).stopped.is_some(),
        "nothing decided yet: stopped"
    );
    i.on_odom(0.0, &odom(0.0, -0.25, 0.0, 0.0, 0)).unwrap();
    let decided = i.decide(0.0);
    assert!(decided.action.is_some());
    // No new odometry: the same command, step and message to P, no new increment.
    assert_eq!(i.hold(0.15), decided);
    assert_eq!(i.hold(0.3), decided);
    let late = i.hold(0.51);
    assert_eq!(late.command, Default::default(), "zero velocity");
    assert!(late.stopped.unwrap().contains("odometry is 0.51 s old"));
    // Odometry that keeps coming with a stamp that never moves on (no new decision): the
    // command holds only as long as the watchdog.
    i.on_odom(0.55, &odom(0.0, -0.25, 0.0, 0.0, 0)).unwrap();
    let decided = i.decide(0.6);
    assert!(decided.action.is_some());
    i.on_odom(0.7, &odom(0.0, -0.25, 0.0, 0.0, 0)).unwrap();
    assert_eq!(i.hold(0.8), decided);
    i.on_odom(1.05, &odom(0.0, -0.25, 0.0, 0.0, 0)).unwrap();
    let stuck = i.hold(1.15);
    assert_eq!(stuck.command, Default::default(), "zero velocity");
    assert!(
        stuck
            .stopped
            .unwrap()
            .contains("no new decision for 0.55 s")
    );
    common::remove(&run);
}

/// A copy of the fixture run with `from` in its config replaced by `to`.
fn fixture_with(name: &str, from: &str, to: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("slicc-ros-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let src = common::fixture();
    std::fs::copy(
        src.join("weights.safetensors"),
        dir.join("weights.safetensors"),
    )
    .unwrap();
    let config = std::fs::read_to_string(src.join("config.toml")).unwrap();
    assert!(config.contains(from));
    std::fs::write(dir.join("config.toml"), config.replacen(from, to, 1)).unwrap();
    dir
}

#[test]
fn a_custom_pair_formation_moves_the_start_and_the_drop_test() {
    // I's place 0.8 m to P's right, 0.3 m ahead: the pair keeps 0.854 m, not σ = 0.5.
    let run = fixture_with("formation", "formation = []", "formation = [[0.3, -0.8]]");
    let config = slicc::train::RunConfig::load_run(&run.join("config.toml")).unwrap();
    assert_eq!(Role::Prosocial.nominal_start(&config.env), [0.0, 0.25, 0.0]);
    let [x, y, _] = Role::Introspective.nominal_start(&config.env);
    assert!(
        (x - 0.3).abs() < 1e-12 && (y + 0.55).abs() < 1e-12,
        "{x} {y}"
    );
    let mut p = RobotLogic::new(&run, common::settings(Role::Prosocial)).unwrap();
    p.on_odom(0.0, &odom(0.0, 0.25, 0.0, 0.0, 0)).unwrap();
    // I at its place: holding the object, no drop (before: error 0.354 m past 0.2 m).
    p.on_partner(0.0, &partner(0.0, 0.3, -0.55)).unwrap();
    let out = p.decide(0.0);
    assert!(out.stopped.is_none(), "{:?}", out.stopped);
    // I σ = 0.5 m away, 0.354 m nearer than its place: the object would drop.
    p.on_partner(0.0, &partner(0.0, 0.0, -0.25)).unwrap();
    assert!(p.decide(0.0).stopped.unwrap().contains("would be dropped"));
    common::remove(&run);
}

#[test]
fn a_team_run_is_refused_naming_the_field() {
    let run = fixture_with("team", "followers = 1", "followers = 2");
    let e = RobotLogic::new(&run, common::settings(Role::Prosocial))
        .err()
        .unwrap();
    assert!(
        e.contains("env.followers = 2") && e.contains("env.followers = 1"),
        "{e}"
    );
    common::remove(&run);
}
