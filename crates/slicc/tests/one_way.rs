//! SLiCC run as two robots joined by one link from I to P (paper section IV-A): with a
//! perfect link it acts exactly as the joint policy; a lossy link drops its share of the
//! messages; nothing is ever sent from P to I.

use slicc::env::Simulators;
use slicc::experiment::communication::evaluate_one_way;
use slicc::learn::LearnerKind;
use slicc::learn::one_way::MESSAGE_BYTES;
use slicc::train::{RunConfig, Trainer};

fn trained(learner: LearnerKind, episodes: usize) -> Trainer {
    let mut config = RunConfig {
        learner,
        episodes,
        ..RunConfig::default()
    };
    if learner == LearnerKind::Centralized {
        config.env.reward = slicc::env::RewardPrototype::Global;
    }
    config.learn.hidden = 32;
    config.env.episode.max_steps = 60;
    config.env.episode.success_min_steps = 40;
    let mut t = Trainer::new(config).unwrap();
    while !t.is_done() {
        t.train_episode().unwrap();
    }
    t
}

#[test]
fn with_a_perfect_link_the_robots_apart_act_exactly_as_the_joint_policy() {
    let mut t = trained(LearnerKind::Slicc, 30);
    let joint = t.evaluate(20).unwrap();
    let c = t.config().clone();
    let apart = evaluate_one_way(
        &Simulators::KINEMATIC,
        &c.env,
        t.learner(),
        20,
        c.seed,
        t.episode(),
        0.0,
    )
    .unwrap();
    assert_eq!(apart.successes, joint.successes);
    assert_eq!(apart.reward_mean.to_bits(), joint.reward_mean.to_bits());
    assert_eq!(apart.length_mean.to_bits(), joint.length_mean.to_bits());
    assert_eq!(apart.messages_sent, apart.steps, "one message per step");
    assert_eq!(apart.messages_delivered, apart.steps);
    assert_eq!(apart.bytes_i_to_p, MESSAGE_BYTES as u64 * apart.steps);
    assert_eq!(apart.bytes_p_to_i, 0);
}

#[test]
fn a_lossy_link_drops_its_share_the_same_way_every_time() {
    let t = trained(LearnerKind::Slicc, 10);
    let c = t.config().clone();
    let run = |loss| {
        evaluate_one_way(
            &Simulators::KINEMATIC,
            &c.env,
            t.learner(),
            40,
            c.seed,
            t.episode(),
            loss,
        )
        .unwrap()
    };
    let lossy = run(0.3);
    let share = lossy.messages_delivered as f64 / lossy.messages_sent as f64;
    assert!(lossy.messages_sent > 1000, "{}", lossy.messages_sent);
    assert!((share - 0.7).abs() < 0.05, "delivered share {share}");
    assert_eq!(run(0.3), lossy, "a pure function of (policy, seed, loss)");
    let deaf = run(1.0);
    assert_eq!(deaf.messages_delivered, 0);
    assert_ne!(
        deaf.reward_mean.to_bits(),
        run(0.0).reward_mean.to_bits(),
        "P acting on I's nominal start state alone must change the outcome"
    );
}

#[test]
fn only_slicc_runs_apart_and_the_loss_is_a_probability() {
    let t = trained(LearnerKind::Centralized, 1);
    let c = t.config().clone();
    let e =
        evaluate_one_way(&Simulators::KINEMATIC, &c.env, t.learner(), 1, 0, 1, 0.0).unwrap_err();
    assert!(
        e.to_string().contains("SLiCC") && e.to_string().contains("centralized"),
        "{e}"
    );
    let t = trained(LearnerKind::Slicc, 1);
    let e =
        evaluate_one_way(&Simulators::KINEMATIC, &c.env, t.learner(), 1, 0, 1, 1.5).unwrap_err();
    assert!(e.to_string().contains("0 to 1"), "{e}");
}
