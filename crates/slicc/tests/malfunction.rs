//! A robot's malfunction (paper section IV-B): the broken robot performs the remapped action,
//! the other robot and the healthy episodes are untouched, and the trainer and the greedy
//! evaluation switch it on at the configured episode.

use slicc::env::config::NoiseConfig;
use slicc::env::{
    MalfunctionConfig, MultiAgentEnv, Robot, RobotState, Simulators, TransportConfig, TransportEnv,
};
use slicc::train::{RunConfig, Trainer};

const LEFT: usize = 7; // w+1

fn broken_turns(after_episode: usize) -> TransportConfig {
    let mut c = TransportConfig {
        noise: NoiseConfig::zero(),
        ..TransportConfig::default()
    };
    c.malfunction =
        MalfunctionConfig::swapped_turns(Robot::Introspective, after_episode, &c.actions);
    c
}

fn headings_after_a_left_turn(env: &mut TransportEnv) -> (f64, f64) {
    let at_rest = |y| RobotState {
        x: 0.0,
        y,
        theta: 0.0,
        v: 0.1,
    };
    env.set_robots(&[at_rest(0.25), at_rest(-0.25)]);
    let mut r = [0.0; 2];
    env.step(&[LEFT, LEFT], &mut r).unwrap();
    let robots = env.robots();
    (robots[0].theta, robots[1].theta)
}

#[test]
fn a_broken_introspective_robot_turns_right_when_it_chooses_left() {
    let mut env = TransportEnv::new(broken_turns(0), 0).unwrap();
    // Healthy: both turn left by dw·dt = 0.2 · 0.1 (eq. 3).
    let (p, i) = headings_after_a_left_turn(&mut env);
    assert!(
        (p - 0.02).abs() < 1e-12 && (i - 0.02).abs() < 1e-12,
        "{p} {i}"
    );
    env.set_malfunctioning(true);
    assert!(env.malfunctioning());
    let (p, i) = headings_after_a_left_turn(&mut env);
    assert!((p - 0.02).abs() < 1e-12, "P is healthy: {p}");
    assert!((i + 0.02).abs() < 1e-12, "I turns right: {i}");
}

fn trainer(malfunction: Option<usize>) -> Trainer {
    let mut c = RunConfig {
        episodes: 8,
        ..RunConfig::default()
    };
    c.learn.hidden = 16;
    c.env.episode.max_steps = 40;
    if let Some(after) = malfunction {
        c.env.malfunction =
            MalfunctionConfig::swapped_turns(Robot::Introspective, after, &c.env.actions);
    }
    Trainer::new(c).unwrap()
}

#[test]
fn the_trainer_breaks_the_robot_after_the_configured_episode_and_not_before() {
    let (mut healthy, mut broken) = (trainer(None), trainer(Some(4)));
    for episode in 1..=8 {
        let (h, b) = (
            healthy.train_episode().unwrap(),
            broken.train_episode().unwrap(),
        );
        let same = h.reward.to_bits() == b.reward.to_bits() && h.length == b.length;
        if episode <= 4 {
            assert!(same, "episode {episode} is healthy in both runs");
        } else if episode == 5 {
            // ε is 1 this early: the random policy turns, and the turns now go the other way.
            assert!(!same, "episode 5 is the first with the malfunction");
        }
    }
}

#[test]
fn a_greedy_evaluation_meets_the_robot_as_it_is_after_the_trained_episodes() {
    // Broken, every action of I accelerates by 2dv: from rest, 0.04 m/s after one step.
    let mut env = TransportConfig {
        noise: NoiseConfig::zero(),
        ..TransportConfig::default()
    };
    env.malfunction.after_episode = 10;
    for i in 0..env.actions.count() {
        let name = env.actions.name(i);
        env.malfunction.remap.insert(name, "v+2".into());
    }
    let agents = slicc::env::task::agent_specs(&env);
    let mut learner = slicc::learn::build(
        slicc::learn::LearnerKind::Slicc,
        &slicc::learn::LearnConfig {
            hidden: 16,
            // Any untrained network whose first greedy action is not v+2 (checked below).
            init: slicc::nn::Init::Glorot,
            ..Default::default()
        },
        &agents,
        3,
    );
    let first_step = |trained: usize, learner: &mut dyn slicc::learn::Learner| {
        let (_, trajectory) =
            slicc::train::eval::evaluate(&Simulators::KINEMATIC, &env, learner, 1, 3, trained)
                .unwrap();
        (trajectory[0].states[1][3], trajectory[0].actions[1])
    };
    let (v, _) = first_step(10, learner.as_mut());
    assert!(
        (v - 0.04).abs() < 1e-12,
        "broken after 10 episodes: v = {v}"
    );
    let (v, chosen) = first_step(9, learner.as_mut());
    assert_ne!(chosen, 4, "this check needs a first action other than v+2");
    let healthy = env.actions.decode(chosen).unwrap().linear;
    assert!(
        (v - healthy).abs() < 1e-12,
        "healthy after 9: v = {v}, chose {chosen}"
    );
}

#[test]
fn the_weights_file_records_the_episodes_behind_it() {
    // So `slicc eval` of a run stopped early meets the robots as they were then, not as they
    // are at the end of the configured run.
    use slicc::train::Run;
    use slicc::train::run::{files, save_weights, trained_episodes};
    let dir = std::env::temp_dir().join(format!("slicc-weights-episodes-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let mut c = trainer(Some(2)).config().clone();
    c.output.checkpoint_every = 2;
    c.output.tensorboard = false;
    let mut run = Run::create(&dir, c.clone(), false).unwrap();
    for _ in 0..3 {
        run.train_episode().unwrap();
    }
    assert_eq!(
        trained_episodes(&dir, &c).unwrap(),
        2,
        "the checkpoint after episode 2"
    );
    // A file from before the count was recorded counts as the whole run.
    let mut nets = std::collections::HashMap::new();
    nets.insert("slicc".to_owned(), "{\"learner\":\"slicc\"}".to_owned());
    let learner = run.trainer().learner();
    slicc::train::run::write_networks(&dir.join(files::WEIGHTS), &learner.networks(), nets)
        .unwrap();
    assert_eq!(trained_episodes(&dir, &c).unwrap(), c.episodes);
    save_weights(&dir.join(files::WEIGHTS), learner, 3).unwrap();
    assert_eq!(trained_episodes(&dir, &c).unwrap(), 3);
    std::fs::remove_dir_all(&dir).unwrap();
}
