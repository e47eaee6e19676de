//! The simulator against what the robots must do: follow the unicycle's arc, respect each
//! profile's limits, keep the object between the robots, and replay bit for bit.

use slicc::env::{
    MultiAgentEnv, PhysicsConfig, RobotProfile, RobotState, Simulator, TransportConfig,
    TransportTask,
};
use slicc_physics::{PhysicsEnv, RobotWorld, Twist};

fn world_of(profile: RobotProfile, poses: &[RobotState], object: Option<f64>) -> RobotWorld {
    let config = PhysicsConfig {
        robot: profile,
        ..PhysicsConfig::default()
    };
    RobotWorld::new(&config, poses, object)
}

fn at(x: f64, y: f64, theta: f64) -> RobotState {
    RobotState {
        x,
        y,
        theta,
        v: 0.0,
    }
}

/// Constant wheel speeds (a constant twist, once the driver's slew is over) trace the circle
/// the unicycle model predicts: centre, radius and angular rate.
#[test]
fn a_constant_twist_follows_the_unicycle_arc() {
    for profile in [RobotProfile::burger(), RobotProfile::kobuki()] {
        let (v, w) = (0.15, 0.5);
        let mut world = world_of(profile.clone(), &[at(0.0, 0.0, 0.0)], None);
        world.command(
            0,
            Twist {
                linear: v,
                angular: w,
            },
        );
        // Settle: the slew takes at most 0.3 s for either profile, the motors ~0.1 s more.
        for _ in 0..1000 {
            world.step();
        }
        let s0 = world.body(0);
        assert!(
            (s0.forward - v).abs() < 2e-3,
            "{}: v = {}",
            profile.name,
            s0.forward
        );
        // The turn rate, from the heading over 0.1 s.
        for _ in 0..100 {
            world.step();
        }
        let turned = slicc::env::dynamics::wrap_angle(world.body(0).theta - s0.theta) / 0.1;
        assert!((turned - w).abs() < 2e-3, "{}: ω = {turned}", profile.name);
        let s0 = world.body(0);
        // Unicycle from the settled pose: centre at radius v/ω to the left of the heading.
        let r = v / w;
        let (cx, cy) = (s0.x - r * s0.theta.sin(), s0.y + r * s0.theta.cos());
        let mut worst = 0.0f64;
        for step in 1..=5000 {
            world.step();
            if step % 100 == 0 {
                let s = world.body(0);
                let t = step as f64 * 0.001;
                let theta = s0.theta + w * t;
                let (px, py) = (cx + r * theta.sin(), cy - r * theta.cos());
                worst = worst.max((s.x - px).hypot(s.y - py));
                // On the circle at every sample, and sliding sideways by less than 1 mm/s.
                assert!(
                    ((s.x - cx).hypot(s.y - cy) - r).abs() < 2e-3,
                    "{}",
                    profile.name
                );
                assert!(
                    s.lateral.abs() < 1e-3,
                    "{}: lateral {}",
                    profile.name,
                    s.lateral
                );
            }
        }
        // After 5 s (2.5 rad of arc), within 1 cm of the unicycle's position.
        assert!(
            worst < 0.01,
            "{}: {worst} m from the unicycle arc",
            profile.name
        );
    }
}

/// Step commands far beyond the limits: speed never exceeds the profile's top speed and
/// changes no faster than its acceleration limits allow. Rates are measured over 10 ms
/// windows (the turn rate from the heading).
#[test]
fn each_profile_respects_its_velocity_and_acceleration_limits() {
    use slicc::env::dynamics::wrap_angle;
    for name in RobotProfile::NAMES {
        let profile = RobotProfile::named(name).unwrap();
        let mut world = world_of(profile.clone(), &[at(0.0, 0.0, 0.0)], None);
        let window = 0.01;
        let (mut max_v, mut max_w) = (0.0f64, 0.0f64);
        let (mut max_acc, mut max_alpha) = (0.0f64, 0.0f64);
        let mut prev = world.body(0);
        let (mut prev_v, mut prev_w) = (0.0, 0.0);
        // Each step command from rest (mixing a fast linear and angular command would let the
        // driver's curvature-keeping wheel saturation change ω faster than its slew).
        let stop = Twist::default();
        for (phase, twist) in [
            Twist {
                linear: 10.0,
                angular: 0.0,
            },
            stop,
            Twist {
                linear: -10.0,
                angular: 0.0,
            },
            stop,
            Twist {
                linear: 0.0,
                angular: 50.0,
            },
            Twist {
                linear: 0.0,
                angular: -50.0,
            },
        ]
        .into_iter()
        .enumerate()
        {
            world.command(0, twist);
            for _ in 0..300 {
                for _ in 0..10 {
                    world.step();
                }
                let s = world.body(0);
                let v = s.forward;
                let w = wrap_angle(s.theta - prev.theta) / window;
                max_v = max_v.max(v.abs());
                max_w = max_w.max(w.abs());
                max_acc = max_acc.max((v - prev_v).abs() / window);
                max_alpha = max_alpha.max((w - prev_w).abs() / window);
                (prev, prev_v, prev_w) = (s, v, w);
            }
            if phase == 0 {
                assert!(
                    (prev_v - profile.max_linear).abs() < 1e-3,
                    "{name}: v = {prev_v}"
                );
            }
        }
        // Reaches the top turn rate (on the spot: wheels at ±ω b/2 <= the top wheel speed).
        let top_turn = profile
            .max_angular
            .min(2.0 * profile.max_linear / profile.wheel_separation);
        assert!(
            (prev_w.abs() - top_turn).abs() < 1e-2 * top_turn,
            "{name}: ω = {prev_w}"
        );
        assert!(max_v <= profile.max_linear * 1.001, "{name}: v = {max_v}");
        assert!(max_w <= top_turn * 1.01, "{name}: ω = {max_w}");
        // The motors follow the slewed command with a lag, never faster than it.
        assert!(
            max_acc <= profile.max_linear_accel * 1.02,
            "{name}: a = {max_acc}"
        );
        assert!(
            max_alpha <= profile.max_angular_accel * 1.05,
            "{name}: α = {max_alpha}"
        );
    }
}

/// P drives on and turns away while I is told to stop; returns the largest formation error
/// over 3 s and how far I moved.
fn turn_away(object: bool) -> (f64, f64) {
    let sigma = 0.5;
    let poses = [at(0.0, sigma / 2.0, 0.0), at(0.0, -sigma / 2.0, 0.0)];
    let mut world = world_of(RobotProfile::burger(), &poses, object.then_some(sigma));
    world.command(
        0,
        Twist {
            linear: 0.2,
            angular: 0.8,
        },
    );
    world.command(1, Twist::default());
    let i_before = world.body(1);
    let mut max_error = 0.0f64;
    for _ in 0..3000 {
        world.step();
        let (p, i) = (world.body(0), world.body(1));
        max_error = max_error.max(((p.x - i.x).hypot(p.y - i.y) - sigma).abs());
    }
    let i_after = world.body(1);
    (
        max_error,
        (i_after.x - i_before.x).hypot(i_after.y - i_before.y),
    )
}

/// Driving together, the object stays centred between the robots and on the line joining
/// them, and the wheels hold the pair on its arc; when one robot stops and the other turns
/// away, the stretched grip pulls the stopped one along and holds the formation error well
/// below what it becomes without the object.
#[test]
fn the_joints_keep_the_object_between_the_robots_and_pull_on_them() {
    let sigma = 0.5;
    let poses = [at(0.0, sigma / 2.0, 0.0), at(0.0, -sigma / 2.0, 0.0)];
    let mut world = world_of(RobotProfile::burger(), &poses, Some(sigma));
    // A left turn about I's side: P on the outside at 0.25 m/s, I inside at 0.05 m/s, both
    // at 0.4 rad/s; the object must be swung round (a centripetal load on the grips).
    world.command(
        0,
        Twist {
            linear: 0.25,
            angular: 0.4,
        },
    );
    world.command(
        1,
        Twist {
            linear: 0.05,
            angular: 0.4,
        },
    );
    let (mut worst_off, mut worst_twist, mut worst_slip) = (0.0f64, 0.0f64, 0.0f64);
    for step in 0..5000 {
        world.step();
        let (p, i) = (world.body(0), world.body(1));
        let [ox, oy, otheta] = world.object_pose().unwrap();
        let (mx, my) = ((p.x + i.x) / 2.0, (p.y + i.y) / 2.0);
        worst_off = worst_off.max((ox - mx).hypot(oy - my));
        let along = (p.y - i.y).atan2(p.x - i.x);
        worst_twist = worst_twist.max(slicc::env::dynamics::wrap_angle(otheta - along).abs());
        if step >= 1000 {
            worst_slip = worst_slip.max(p.lateral.abs()).max(i.lateral.abs());
        }
    }
    // Measured: 1.9 cm and 0.024 rad at most, the object trailing its anchors (rapier's soft
    // joints lag a moving anchor by roughly its speed / (2π · 5 Hz)).
    assert!(worst_off < 0.03, "object {worst_off} m off the midpoint");
    assert!(
        worst_twist < 0.05,
        "object turned {worst_twist} rad off the P-I line"
    );
    // Under the grips' load the wheels creep sideways by about load · h / m per step: measured
    // 1.0 mm/s at most here.
    assert!(worst_slip < 2e-3, "lateral slip {worst_slip} m/s");

    let (with, dragged) = turn_away(true);
    let (without, alone) = turn_away(false);
    assert!(
        alone < 1e-6,
        "without the object I stays put, moved {alone} m"
    );
    assert!(
        dragged > 0.02,
        "the grip should pull I along, moved {dragged} m"
    );
    assert!(
        with < 0.8 * without,
        "grip error {with} m vs {without} m without the object"
    );
}

/// Episodes start where the kinematic task's start, for the same seed (up to the f32 of the
/// physics engine).
#[test]
fn episodes_start_from_the_kinematic_tasks_poses() {
    let config = physics_config(true);
    let mut physics = PhysicsEnv::new(config.clone(), 11).unwrap();
    let mut kinematic = slicc::env::TransportEnv::new(config, 11).unwrap();
    for _ in 0..5 {
        physics.reset(None);
        kinematic.reset(None);
        let (a, b) = (physics.robots(), kinematic.robots());
        for k in 0..2 {
            assert!((a[k].x - b[k].x).abs() < 1e-6 && (a[k].y - b[k].y).abs() < 1e-6);
            assert!((a[k].theta - b[k].theta).abs() < 1e-6, "{a:?} vs {b:?}");
        }
        assert!(b[0].theta != 0.0, "the start is jittered");
    }
}

fn physics_config(seed_noise: bool) -> TransportConfig {
    let mut c = TransportConfig {
        simulator: Simulator::Physics,
        ..TransportConfig::default()
    };
    if !seed_noise {
        c.noise = slicc::env::config::NoiseConfig::zero();
    }
    c
}

/// Two environments from the same seed, driven by the same action sequence, give the same
/// observations, rewards and outcomes bit for bit; a different seed does not.
#[test]
fn replays_are_bit_identical_for_the_same_seed() {
    let run = |seed: u64| {
        let mut env = PhysicsEnv::new(physics_config(true), seed).unwrap();
        let mut trace = Vec::new();
        let mut obs = [0.0f32; 8];
        let mut rewards = [0.0; 2];
        let mut a = 12345u64;
        for _ in 0..3 {
            env.reset(None);
            loop {
                a = a
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let actions = [(a >> 33) as usize % 9, (a >> 45) as usize % 9];
                let status = env.step(&actions, &mut rewards).unwrap();
                env.observe(0, &mut obs);
                trace.extend(obs.iter().map(|o| o.to_bits() as u64));
                trace.extend(rewards.iter().map(|r| r.to_bits()));
                if status.done() {
                    let o = env.info().outcome.unwrap();
                    trace.push(o.length as u64);
                    break;
                }
            }
        }
        trace
    };
    let first = run(7);
    assert!(first.len() > 100);
    assert_eq!(first, run(7));
    assert_ne!(first, run(8));
}

/// Doing nothing from a perfect start: the robots stay at rest, the formation holds, and the
/// episode runs to the time limit, scored like the kinematic task (r_int = 0 every step).
#[test]
fn standing_still_is_scored_like_the_kinematic_task() {
    let mut c = physics_config(false);
    c.start.position_jitter = 0.0;
    c.start.heading_jitter = 0.0;
    let mut env = PhysicsEnv::new(c.clone(), 0).unwrap();
    env.reset(None);
    let mut kin = slicc::env::TransportEnv::new(c, 0).unwrap();
    kin.reset(None);
    let (mut r, mut rk) = ([0.0; 2], [0.0; 2]);
    loop {
        let s = env.step(&[0, 0], &mut r).unwrap();
        kin.step(&[0, 0], &mut rk).unwrap();
        for k in 0..2 {
            assert!((r[k] - rk[k]).abs() < 1e-6, "{r:?} vs {rk:?}");
        }
        if s.done() {
            assert!(s.truncated && !s.terminated);
            break;
        }
    }
    let [p, i] = env.robots() else {
        panic!("two robots")
    };
    assert!(p.v.abs() < 1e-6 && (p.y - 0.25).abs() < 1e-6 && (i.y + 0.25).abs() < 1e-6);
}

/// A team of P and three followers carries its plate: it starts where the kinematic task
/// starts, drives forward together without dropping it, and the plate moves with the team.
#[test]
fn a_team_of_four_starts_as_the_kinematic_task_and_carries_its_plate_forward() {
    let config = TransportConfig {
        followers: 3,
        ..physics_config(false)
    };
    let mut physics = PhysicsEnv::new(config.clone(), 3).unwrap();
    let mut kinematic = slicc::env::TransportEnv::new(config, 3).unwrap();
    physics.reset(None);
    kinematic.reset(None);
    let (a, b) = (physics.robots().to_vec(), kinematic.robots().to_vec());
    assert_eq!(a.len(), 4);
    for k in 0..4 {
        assert!((a[k].x - b[k].x).abs() < 1e-6 && (a[k].y - b[k].y).abs() < 1e-6);
    }
    let start = physics.object_pose().expect("a carried plate");
    let mut rewards = [0.0; 4];
    // Speed up together (+dv each step for 5 steps), then hold for 40 steps.
    for t in 0..45 {
        let a = if t < 5 { 3 } else { 0 };
        let status = physics.step(&[a; 4], &mut rewards).unwrap();
        assert!(
            !status.terminated,
            "dropped at step {t}: {:?}",
            physics.info()
        );
    }
    assert!(physics.info().distance_error < 0.1, "{:?}", physics.info());
    let end = physics.object_pose().unwrap();
    let moved = (end[0] - start[0]).hypot(end[1] - start[1]);
    assert!(moved > 0.1, "the plate moved {moved} m");
}

/// The simulator comes in as a value, not a global: a trainer handed
/// `slicc_physics::source()` trains and evaluates a physics run, on `PhysicsEnv` (its object
/// has a pose), while the core's own source refuses the same config and says what to pass.
#[test]
fn the_physics_simulator_is_handed_in_not_registered() {
    let mut config = slicc::train::RunConfig {
        env: physics_config(false),
        episodes: 1,
        ..Default::default()
    };
    config.env.episode.max_steps = 5;
    config.learn.hidden = 8;
    config.learn.batch_size = 4;
    config.learn.replay_capacity = 100;
    let refused = slicc::train::Trainer::new(config.clone()).err().unwrap();
    assert!(
        refused.to_string().contains("slicc_physics::simulators()"),
        "{refused}"
    );
    let mut trainer =
        slicc::train::Trainer::with_source(config.clone(), slicc_physics::source()).unwrap();
    let episode = trainer.train_episode().unwrap();
    assert_eq!(episode.length, 5);
    trainer.evaluate(1).unwrap();
    let mut env = slicc_physics::simulators().build(&config.env, 3).unwrap();
    env.reset(None);
    assert!(
        env.object_pose().is_some(),
        "the physics simulator has an object body"
    );
    let mut kinematic = slicc::env::Simulators::KINEMATIC
        .build(&slicc::env::TransportConfig::default(), 3)
        .unwrap();
    kinematic.reset(None);
    assert!(kinematic.object_pose().is_none());
}

#[test]
fn the_doorway_is_refused_until_the_simulator_has_walls() {
    let mut config = physics_config(false);
    config.doorway.enabled = true;
    let e = PhysicsEnv::new(config, 0).unwrap_err().to_string();
    assert!(
        e.contains("env.doorway.enabled") && e.contains("kinematic"),
        "{e}"
    );
}
