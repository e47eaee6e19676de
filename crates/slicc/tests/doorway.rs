//! The transport task through a doorway (`env.doorway`): P's view of the gap, contact with the
//! wall and arrival as terminal states, the progress reward computed by hand, the gap's draw
//! per episode, the scripted passage, and what refuses a doorway.

use slicc::env::config::NoiseConfig;
use slicc::env::{MultiAgentEnv, RobotState, TransportConfig, TransportEnv};
use slicc::learn::Scripted;
use slicc::train::RunConfig;

const NOTHING: usize = 0;
const FASTER: usize = 3; // +dv

/// The narrow preset (configs/doorway/narrow.toml), with or without noise.
fn narrow(noise: bool) -> TransportConfig {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let path = root.join("configs/doorway/narrow.toml");
    let mut c = RunConfig::load(&path, &[]).unwrap().env;
    if !noise {
        c.noise = NoiseConfig::zero();
    }
    c
}

fn robot(x: f64, y: f64, v: f64) -> RobotState {
    RobotState {
        x,
        y,
        theta: 0.0,
        v,
    }
}

#[test]
fn p_sees_the_gap_the_episode_drew_and_the_follower_only_itself() {
    let mut env = TransportEnv::new(narrow(true), 7).unwrap();
    assert_eq!(env.agents()[0].observation_size, 12);
    assert_eq!(env.agents()[1].observation_size, 4);
    let mut gaps = Vec::new();
    for _ in 0..3 {
        env.reset(None);
        let mut o = [0.0f32; 12];
        env.observe(0, &mut o);
        let p = env.robots()[0];
        let [left, right] = env.door().unwrap().jambs();
        // The left jamb in P's frame, rotated back, is where the door has it.
        let (s, c) = p.theta.sin_cos();
        let x = p.x + o[8] as f64 * c - o[9] as f64 * s;
        let y = p.y + o[8] as f64 * s + o[9] as f64 * c;
        assert!((x - left[0]).abs() < 1e-5 && (y - left[1]).abs() < 1e-5);
        assert!(((left[1] - right[1]) - 0.45).abs() < 1e-12);
        assert!(env.door().unwrap().centre()[1].abs() <= 0.3);
        gaps.push(env.door().unwrap().centre()[1]);
    }
    assert!(gaps[0] != gaps[1] && gaps[1] != gaps[2], "{gaps:?}");
    // The same seed draws the same doors.
    let mut again = TransportEnv::new(narrow(true), 7).unwrap();
    for g in &gaps {
        again.reset(None);
        assert_eq!(again.door().unwrap().centre()[1], *g);
    }
}

#[test]
fn driving_abreast_into_the_narrow_gap_touches_the_wall_and_ends_the_episode() {
    let c = narrow(false);
    let mut env = TransportEnv::new(c.clone(), 0).unwrap();
    env.reset(None);
    let door = *env.door().unwrap();
    let gy = door.centre()[1];
    // Side by side, centred on the gap, 0.2 m before the wall's face, at top speed.
    let x = 1.2 - 0.025 - 0.105 - 0.2;
    env.set_robots(&[robot(x, gy + 0.25, 0.22), robot(x, gy - 0.25, 0.22)]);
    let mut r = [0.0; 2];
    let mut steps = 0;
    loop {
        let before: Vec<f64> = env.robots().iter().map(|s| door.potential(s)).collect();
        let status = env.step(&[NOTHING, NOTHING], &mut r).unwrap();
        steps += 1;
        if status.done() {
            assert!(status.terminated);
            let o = env.info().outcome.unwrap();
            assert!(o.touched_wall && !o.dropped && !o.success(), "{o:?}");
            // r_goal^P = w ΔΦ - b_wall; with RP_alpha r^P adds r_int and r_ap (+0.05).
            let after = door.potential(&env.robots()[0]);
            let goal = 10.0 * (after - before[0]) - 10.0;
            let want = goal + env.info().terms.interaction + 0.05;
            assert!((r[0] - want).abs() < 1e-9, "{} vs {want}", r[0]);
            break;
        }
        // Until then, progress along the way through the gap is paid, 10 per metre: I's
        // r_goal + r_ap (+0.05, its a^v unchanged).
        let progress = door.potential(&env.robots()[1]) - before[1];
        assert!(progress > 0.01, "{progress}");
        assert!((r[1] - (10.0 * progress + 0.05)).abs() < 1e-9, "{r:?}");
        assert!(steps < 20, "never reached the wall");
    }
    // The robots' discs reach the wall's face after about 0.2 / 0.022 steps.
    assert!((8..=10).contains(&steps), "{steps}");
}

#[test]
fn one_behind_the_other_the_pair_passes_and_arrives() {
    let c = narrow(false);
    let mut env = TransportEnv::new(c, 0).unwrap();
    env.reset(None);
    let gy = env.door().unwrap().centre()[1];
    // In line on the gap's centre line, P ahead, at 0.2 m/s, holding the distance σ.
    env.set_robots(&[robot(0.9, gy, 0.2), robot(0.4, gy, 0.2)]);
    let mut r = [0.0; 2];
    let mut steps = 0usize;
    let status = loop {
        let status = env.step(&[NOTHING, NOTHING], &mut r).unwrap();
        steps += 1;
        if status.done() {
            break status;
        }
    };
    let o = env.info().outcome.unwrap();
    assert!(status.terminated && o.success() && !o.touched_wall, "{o:?}");
    // Arrival pays each robot its bonus on the last step.
    assert!(r[1] > 10.0, "{r:?}");
    // The object's centre (from x = 0.65, 0.02 m a step, at y = gy) arrives where it is 0.3
    // from the goal (2.4, 0).
    let x = 2.4 - (0.09 - gy * gy).sqrt();
    let want = ((x - 0.65) / 0.02).ceil() as usize;
    assert!(steps.abs_diff(want) <= 1, "{steps} steps, {want} by hand");
    // And the episode is over: the next step is refused.
    assert!(env.step(&[FASTER, FASTER], &mut r).is_err());
}

#[test]
fn the_scripted_reference_plans_the_passage() {
    let c = narrow(true);
    let mut env = TransportEnv::new(c.clone(), 3).unwrap();
    let mut scripted = Scripted::new(&c);
    let mut runner = slicc::train::EpisodeRunner::new(&env);
    let (mut successes, mut touches) = (0, 0);
    for _ in 0..50 {
        runner
            .run(&mut env, &mut scripted, 0.0, false, |_, _, _| {})
            .unwrap();
        let o = env.info().outcome.unwrap();
        successes += o.success() as usize;
        touches += o.touched_wall as usize;
    }
    // It lines up and passes one behind the other: it never touches the narrow wall, and
    // most episodes arrive with the formation kept (0.676 over 500 evaluation episodes).
    assert_eq!(touches, 0);
    assert!(successes >= 25, "{successes} of 50");
}

#[test]
fn a_team_is_refused_the_doorway_by_name() {
    let mut c = narrow(false);
    c.followers = 2;
    let e = c.validate().unwrap_err().to_string();
    assert!(
        e.contains("doorway.enabled") && e.contains("followers = 2"),
        "{e}"
    );
}
