//! The transport task end to end: dynamics through the environment, termination vs truncation,
//! each success condition failing alone, and seeding.

use slicc::env::config::NoiseConfig;
use slicc::env::{MultiAgentEnv, RewardPrototype, RobotState, TransportConfig, TransportEnv};
use std::f64::consts::FRAC_PI_4;

const NOTHING: usize = 0;
const FASTER: usize = 3; // +dv
const LEFT: usize = 7; // +dw

fn quiet_config() -> TransportConfig {
    TransportConfig {
        noise: NoiseConfig::zero(),
        ..TransportConfig::default()
    }
}

fn robot(x: f64, y: f64, theta: f64, v: f64) -> RobotState {
    RobotState { x, y, theta, v }
}

/// The two robots' states `[P, I]`.
fn pair(env: &TransportEnv) -> [RobotState; 2] {
    env.robots()
        .try_into()
        .expect("the paper's task has two robots")
}

/// Both robots already at the target heading and speed, side by side at distance σ.
fn at_target(env: &mut TransportEnv) {
    let (v, th) = (0.15, FRAC_PI_4);
    // Perpendicular offset to the heading keeps them side by side while driving.
    let (ox, oy) = (-th.sin() * 0.25, th.cos() * 0.25);
    env.set_robots(&[robot(ox, oy, th, v), robot(-ox, -oy, th, v)]);
}

#[test]
fn a_noise_free_step_matches_eqs_1_to_4() {
    let mut env = TransportEnv::new(quiet_config(), 0).unwrap();
    env.set_robots(&[robot(0.0, 0.25, 0.0, 0.1), robot(0.0, -0.25, 0.5, 0.2)]);
    let mut r = [0.0; 2];
    env.step(&[FASTER, LEFT], &mut r).unwrap();
    let [p, i] = pair(&env);
    // P: x' = 0 + 0.1·cos 0·0.1 = 0.01, v' = 0.12.
    assert!((p.x - 0.01).abs() < 1e-12 && (p.y - 0.25).abs() < 1e-12);
    assert!((p.v - 0.12).abs() < 1e-12 && p.theta == 0.0);
    // I: x' = 0.2·cos(0.5)·0.1, y' = -0.25 + 0.2·sin(0.5)·0.1, θ' = 0.5 + 0.2·0.1.
    assert!((i.x - 0.02 * 0.5f64.cos()).abs() < 1e-12);
    assert!((i.y - (-0.25 + 0.02 * 0.5f64.sin())).abs() < 1e-12);
    assert!((i.theta - 0.52).abs() < 1e-12 && (i.v - 0.2).abs() < 1e-12);

    // Rewards of that step under RP_alpha, by hand.
    let d = ((p.x - i.x).powi(2) + (p.y - i.y).powi(2)).sqrt();
    let r_int = -(d - 0.5).abs();
    let goal = |v: f64, th: f64| -((v - 0.15f64).powi(2) + (th - FRAC_PI_4).powi(2)).sqrt();
    // P went 0 -> +0.02 (within ζ): +0.05. I's a^v stayed 0: +0.05.
    let want_p = goal(0.12, 0.0) + r_int + 0.05;
    let want_i = goal(0.2, 0.52) + 0.05;
    assert!((r[0] - want_p).abs() < 1e-12, "{} vs {want_p}", r[0]);
    assert!((r[1] - want_i).abs() < 1e-12);
    let info = *env.info();
    assert!((info.terms.interaction - r_int).abs() < 1e-12);
    assert_eq!(info.t, 1);
}

#[test]
fn observations_follow_the_information_structure() {
    let mut env = TransportEnv::new(quiet_config(), 0).unwrap();
    env.set_robots(&[robot(1.0, 2.0, 0.3, 0.1), robot(3.0, 4.0, -0.3, 0.2)]);
    let mut op = [0.0f32; 8];
    let mut oi = [0.0f32; 4];
    env.observe(0, &mut op);
    env.observe(1, &mut oi);
    assert_eq!(op, [1.0, 2.0, 0.3, 0.1, 3.0, 4.0, -0.3, 0.2]);
    assert_eq!(oi, [3.0, 4.0, -0.3, 0.2]);
    assert_eq!(env.agents()[0].observation_size, 8);
    assert_eq!(env.agents()[1].observation_size, 4);
    assert_eq!(env.agents()[1].action_count, 9);
}

#[test]
fn dropping_the_object_terminates() {
    let mut env = TransportEnv::new(quiet_config(), 0).unwrap();
    // Already 0.19 too far apart; P backs away at 0.2 m/s: 0.02 m per step.
    env.set_robots(&[
        robot(0.0, 0.345, std::f64::consts::FRAC_PI_2, 0.2),
        robot(0.0, -0.345, 0.0, 0.0),
    ]);
    let mut r = [0.0; 2];
    let s = env.step(&[NOTHING, NOTHING], &mut r).unwrap();
    assert!(s.terminated && !s.truncated);
    let o = env.info().outcome.unwrap();
    assert!(o.terminated && !o.kept_formation && !o.success());
    assert_eq!(o.length, 1);
    assert!(
        env.step(&[0, 0], &mut r).is_err(),
        "step after the end must fail"
    );
}

#[test]
fn the_time_limit_truncates_and_a_perfect_run_succeeds() {
    let mut env = TransportEnv::new(quiet_config(), 0).unwrap();
    at_target(&mut env);
    let mut r = [0.0; 2];
    for t in 1..=200 {
        let s = env.step(&[NOTHING, NOTHING], &mut r).unwrap();
        assert!(!s.terminated);
        assert_eq!(s.truncated, t == 200, "step {t}");
    }
    let o = env.info().outcome.unwrap();
    assert!(o.success(), "{o:?}");
    assert!(!o.terminated && o.length == 200);
}

#[test]
fn each_success_condition_can_fail_alone() {
    let mut r = [0.0; 2];
    let run = |env: &mut TransportEnv, last_action: usize, steps: usize, r: &mut [f64; 2]| {
        for t in 0..steps {
            let a = if t + 1 == steps { last_action } else { NOTHING };
            env.step(&[a, a], r).unwrap();
        }
        env.info().outcome.unwrap()
    };

    // (1) alone: driving in parallel 0.65 m apart, a distance error of 0.15 at every step:
    // beyond the 0.1 of success, short of the 0.2 that drops the object.
    let mut env = TransportEnv::new(quiet_config(), 0).unwrap();
    at_target(&mut env);
    let [mut p, mut i] = pair(&env);
    let (nx, ny) = (-FRAC_PI_4.sin(), FRAC_PI_4.cos());
    p.x += nx * 0.075;
    p.y += ny * 0.075;
    i.x -= nx * 0.075;
    i.y -= ny * 0.075;
    env.set_robots(&[p, i]);
    let o = run(&mut env, NOTHING, 200, &mut r);
    assert!(
        !o.kept_formation && o.reached_target && o.long_enough,
        "{o:?}"
    );
    assert!(!o.success() && !o.terminated);

    // (2) alone: both brake by 2dv on the last step: v = 0.11, 0.04 below v*.
    let mut env = TransportEnv::new(quiet_config(), 0).unwrap();
    at_target(&mut env);
    let o = run(&mut env, 1, 200, &mut r);
    assert!(
        o.kept_formation && !o.reached_target && o.long_enough,
        "{o:?}"
    );
    // ... while braking by dv (v = 0.13, within 0.03) still succeeds.
    let mut env = TransportEnv::new(quiet_config(), 0).unwrap();
    at_target(&mut env);
    assert!(run(&mut env, 2, 200, &mut r).success());

    // (3) alone: a 120-step time limit under a 150-step minimum.
    let mut c = quiet_config();
    c.episode.max_steps = 120;
    let mut env = TransportEnv::new(c, 0).unwrap();
    at_target(&mut env);
    let o = run(&mut env, NOTHING, 120, &mut r);
    assert!(
        o.kept_formation && o.reached_target && !o.long_enough,
        "{o:?}"
    );
    assert!(!o.success() && !o.terminated && o.length == 120);
}

#[test]
fn the_same_seed_gives_the_same_trajectory() {
    let run = |seed: u64| {
        let mut env = TransportEnv::new(TransportConfig::default(), seed).unwrap();
        let mut trace = Vec::new();
        let mut r = [0.0; 2];
        for _ in 0..3 {
            env.reset(None);
            for t in 0..50 {
                let s = env.step(&[t % 9, (t * 7) % 9], &mut r).unwrap();
                trace.extend(env.robots().iter().flat_map(|s| s.to_array()));
                trace.extend(r);
                if s.done() {
                    break;
                }
            }
        }
        trace
    };
    let a = run(42);
    assert_eq!(a, run(42), "same seed, same numbers");
    assert_ne!(a, run(43), "different seeds differ");
}

#[test]
fn reset_with_a_seed_restarts_the_streams() {
    let mut env = TransportEnv::new(TransportConfig::default(), 1).unwrap();
    env.reset(Some(9));
    let first = pair(&env);
    env.reset(None);
    assert_ne!(first, pair(&env));
    env.reset(Some(9));
    assert_eq!(first, pair(&env));
}

#[test]
fn starts_follow_the_spec() {
    let mut env = TransportEnv::new(TransportConfig::default(), 5).unwrap();
    for _ in 0..100 {
        env.reset(None);
        let [p, i] = pair(&env);
        assert!(p.x.abs() <= 0.05 && (p.y - 0.25).abs() <= 0.05);
        assert!(i.x.abs() <= 0.05 && (i.y + 0.25).abs() <= 0.05);
        assert!(p.theta.abs() <= 0.1 && i.theta.abs() <= 0.1);
        assert!(p.v == 0.0 && i.v == 0.0);
    }
}

#[test]
fn rp_beta_and_global_change_only_the_rewards() {
    let mut rewards = Vec::new();
    for proto in [
        RewardPrototype::RpAlpha,
        RewardPrototype::RpBeta,
        RewardPrototype::Global,
    ] {
        let c = TransportConfig {
            reward: proto,
            ..TransportConfig::default()
        };
        let mut env = TransportEnv::new(c, 3).unwrap();
        env.reset(None);
        let mut r = [0.0; 2];
        env.step(&[4, 8], &mut r).unwrap();
        let t = env.info().terms;
        rewards.push((r, t, pair(&env)));
    }
    let (ra, ta, sa) = rewards[0];
    let (rb, tb, sb) = rewards[1];
    let (rg, _, _) = rewards[2];
    assert_eq!(sa, sb);
    assert_eq!(ta, tb);
    assert!((rb[0] - (tb.interaction + tb.preference[0])).abs() < 1e-12);
    assert_eq!(ra[1], rb[1]);
    assert!((rg[0] - ta.global()).abs() < 1e-12);
    // 0 -> +2dv = 0.04 > ζ: P's preference is -μ_lower; I turned (a^v = 0): +μ_upper.
    assert_eq!(ta.preference[0], -0.02);
    assert_eq!(ta.preference[1], 0.05);
}

#[test]
fn invalid_actions_are_errors() {
    let mut env = TransportEnv::new(TransportConfig::default(), 0).unwrap();
    env.reset(None);
    let mut r = [0.0; 2];
    let e = env.step(&[9, 0], &mut r).unwrap_err();
    assert!(e.to_string().contains("0..9"), "{e}");
    assert!(env.step(&[0], &mut r).is_err());
}

#[test]
fn with_grip_sense_a_follower_feels_the_objects_link_to_p_and_its_stretch() {
    let config = TransportConfig {
        grip_sense: true,
        ..quiet_config()
    };
    let mut env = TransportEnv::new(config, 0).unwrap();
    assert_eq!(env.agents()[1].observation_size, 7);
    assert_eq!(env.agents()[1].observation_scale[4..], [1.0, 1.0, 0.1]);
    assert_eq!(env.agents()[0].observation_size, 8); // P's view is unchanged
    // I heading 0 with P 0.6 m to its left: the link points along I's +y, stretched 0.1 m.
    env.set_robots(&[robot(0.0, 0.3, 0.0, 0.0), robot(0.0, -0.3, 0.0, 0.0)]);
    let mut o = [0.0f32; 7];
    env.observe(1, &mut o);
    let want = [0.0, -0.3, 0.0, 0.0, 0.0, 1.0, 0.1];
    for (a, b) in o.iter().zip(want) {
        assert!((a - b).abs() < 1e-6, "{o:?}");
    }
    // Turned to face P (θ = π/2), the link is straight ahead.
    env.set_robots(&[
        robot(0.0, 0.3, 0.0, 0.0),
        robot(0.0, -0.2, FRAC_PI_4 * 2.0, 0.0),
    ]);
    env.observe(1, &mut o);
    assert!(
        (o[4] - 1.0).abs() < 1e-6 && o[5].abs() < 1e-6 && o[6].abs() < 1e-6,
        "{o:?}"
    );
}
