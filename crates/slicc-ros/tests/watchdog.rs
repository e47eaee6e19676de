//! The watchdog over RustDDS on this machine: the test plays both robots' odometry and
//! watches the policy nodes' decisions and `cmd_vel`. Silence the odometry and both robots
//! stop; kill the introspective node and the prosocial robot stops. The bounds are loose on
//! purpose (a loaded machine delays messages): a stop must come after the watchdog's 0.5 s,
//! never before, and within seconds.

mod common;

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use slicc::learn::LearnerKind;
use slicc_ros::msgs::{Float32MultiArray, Odometry, Quaternion, Time, TwistStamped, types};
use slicc_ros::node::{Ros, command_qos, context, drain, run_robot, sensor_qos, topic_in};
use slicc_ros::robot::Role;

const NAMESPACES: [&str; 2] = ["/robot_p", "/robot_i"];

/// The robots standing at their start, the object held (distance error 0).
fn odom(k: usize, step: i64) -> Odometry {
    let mut o = Odometry::default();
    o.header.stamp = Time::from_nanos(step * 100_000_000);
    o.header.frame_id = "odom".into();
    o.pose.pose.position.y = if k == 0 { 0.25 } else { -0.25 };
    o.pose.pose.orientation = Quaternion::from_yaw(0.0);
    o
}

struct Robots {
    odom: Vec<ros2_client::Publisher<Odometry>>,
    decisions: Vec<ros2_client::Subscription<Float32MultiArray>>,
    cmd_p: ros2_client::Subscription<TwistStamped>,
    step: i64,
    last_odom: Instant,
}

impl Robots {
    /// Publishes odometry at 10 Hz to the robots in `to` until `done` holds for each robot's
    /// decisions since the call (their actions, -1 when stopped), or panics after `limit`.
    /// Returns the time since the last odometry sent, when it held.
    fn feed(
        &mut self,
        to: [bool; 2],
        limit: f64,
        what: &str,
        done: impl Fn(&[Vec<f32>]) -> bool,
    ) -> f64 {
        let start = Instant::now();
        let mut seen: Vec<Vec<f32>> = vec![Vec::new(); 2];
        let mut next = Instant::now();
        loop {
            if Instant::now() >= next {
                for (k, p) in self.odom.iter().enumerate() {
                    if to[k] {
                        p.publish(odom(k, self.step)).expect("odometry sent");
                        self.last_odom = Instant::now();
                    }
                }
                self.step += 1;
                next += Duration::from_millis(100);
            }
            for (k, sub) in self.decisions.iter().enumerate() {
                for m in drain(sub, &mut |e| panic!("{e}")) {
                    seen[k].push(m.data[1]);
                }
            }
            if done(&seen) {
                return self.last_odom.elapsed().as_secs_f64();
            }
            assert!(
                start.elapsed().as_secs_f64() < limit,
                "{what}: not within {limit} s; decisions seen {seen:?}"
            );
            std::thread::sleep(Duration::from_millis(2));
        }
    }

    /// The latest `cmd_vel` of P since the last call.
    fn latest_cmd_p(&self) -> Option<TwistStamped> {
        drain(&self.cmd_p, &mut |e| panic!("{e}")).pop()
    }
}

fn moving(seen: &[f32]) -> bool {
    seen.last().is_some_and(|a| *a >= 0.0)
}

fn stopped(seen: &[f32]) -> bool {
    seen.last().is_some_and(|a| *a < 0.0)
}

#[test]
fn a_robot_stops_when_its_odometry_or_its_partner_goes_quiet() {
    let run = common::small_run("watchdog-dds", LearnerKind::Slicc);
    let domain = common::domain(74);
    let ctx = context(domain).unwrap();
    let mut ros = Ros::new(&ctx, "/", "test_robots").unwrap();
    let mut robots = Robots {
        odom: NAMESPACES
            .iter()
            .map(|ns| {
                ros.publisher(&topic_in(ns, "odom"), types::odometry(), command_qos())
                    .unwrap()
            })
            .collect(),
        decisions: NAMESPACES
            .iter()
            .map(|ns| {
                ros.subscription(
                    &topic_in(ns, "slicc/decision"),
                    types::float32_multi_array(),
                    command_qos(),
                )
                .unwrap()
            })
            .collect(),
        cmd_p: ros
            .subscription(
                &topic_in(NAMESPACES[0], "cmd_vel"),
                types::twist_stamped(),
                sensor_qos(),
            )
            .unwrap(),
        step: 0,
        last_odom: Instant::now(),
    };
    let stops: Vec<Arc<AtomicBool>> = (0..2).map(|_| Arc::new(AtomicBool::new(false))).collect();
    let mut nodes: Vec<_> = [Role::Prosocial, Role::Introspective]
        .into_iter()
        .zip(&stops)
        .map(|(role, stop)| {
            let cfg = common::node(&run, role, domain, false);
            let stop = stop.clone();
            Some(std::thread::spawn(move || run_robot(&cfg, &stop)))
        })
        .collect();

    // Both robots play once their odometry (and P: I's message) arrives.
    robots.feed([true, true], 30.0, "both robots deciding", |s| {
        moving(&s[0]) && moving(&s[1])
    });

    // Odometry silent: both stop after the watchdog, P's cmd_vel zero.
    let after = robots.feed([false, false], 10.0, "both robots stopped", |s| {
        stopped(&s[0]) && stopped(&s[1])
    });
    eprintln!("odometry silent: both robots stopped {after:.2} s after the last message");
    assert!(
        after >= 0.45,
        "stopped {after:.2} s after the last odometry, before the 0.5 s watchdog"
    );
    let cmd = robots.latest_cmd_p().expect("P's cmd_vel");
    assert_eq!(cmd.twist, Default::default(), "zero velocity");

    // Odometry back: both play again.
    robots.feed([true, true], 10.0, "both robots deciding again", |s| {
        moving(&s[0]) && moving(&s[1])
    });

    // The introspective node killed: P, its odometry still fresh, stops after the watchdog.
    stops[1].store(true, Ordering::SeqCst);
    let killed = Instant::now();
    nodes[1]
        .take()
        .unwrap()
        .join()
        .expect("no panic")
        .expect("I ran");
    robots.feed([true, false], 10.0, "P stopped without I", |s| {
        stopped(&s[0])
    });
    let after = killed.elapsed().as_secs_f64();
    eprintln!("introspective node killed: P stopped {after:.2} s later");
    assert!(
        after >= 0.45,
        "P stopped {after:.2} s after I, before the 0.5 s watchdog"
    );
    let cmd = robots.latest_cmd_p().expect("P's cmd_vel");
    assert_eq!(cmd.twist, Default::default(), "zero velocity");

    stops[0].store(true, Ordering::SeqCst);
    nodes[0]
        .take()
        .unwrap()
        .join()
        .expect("no panic")
        .expect("P ran");
    common::remove(&run);
}
