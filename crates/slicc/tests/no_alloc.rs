//! After warm-up, training allocates nothing: a counting global allocator watches whole
//! training episodes (environment steps, action selection, replay insert and sampling, target
//! computation, both networks' updates) of every learner. This file is its own test binary, so
//! the allocator sees only this test's thread.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use slicc::env::RewardPrototype;
use slicc::learn::LearnerKind;
use slicc::train::{RunConfig, Trainer};

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

// SAFETY: every call is passed unchanged to the system allocator, which upholds
// `GlobalAlloc`'s contract; counting touches no allocation.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        // SAFETY: the caller's `layout` is passed on as `alloc`'s contract requires.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` came from `System` (every allocation here does) with this `layout`.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        // SAFETY: as for `dealloc`; `new_size` is the caller's, as `realloc` requires.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn training_episodes_allocate_nothing_after_warm_up() {
    // Every learner on the pair; those that take followers with two of them, on the dense
    // and on the lazy optimizer with the best-reply leader.
    let mut cases: Vec<(LearnerKind, usize, bool)> =
        LearnerKind::ALL.iter().map(|&l| (l, 1, false)).collect();
    for learner in LearnerKind::ALL
        .into_iter()
        .filter(|l| l.supports_followers())
    {
        cases.extend([(learner, 2, false), (learner, 2, true)]);
    }
    for (learner, followers, lazy) in cases {
        let mut config = RunConfig {
            learner,
            ..RunConfig::default()
        };
        config.env.followers = followers;
        if lazy {
            config.learn.optimizer = slicc::learn::Optimizer::SparseAdam;
            config.learn.leader_choice = slicc::learn::LeaderChoice::BestReply;
        }
        config.learn.hidden = 256; // the paper's layout, smaller for test time
        config.learn.replay_capacity = 5000;
        if learner.learns_team_reward() {
            config.env.reward = RewardPrototype::Global;
        }
        let mut t = Trainer::new(config).unwrap();
        while t.total_steps() < 200 {
            t.train_episode().unwrap();
        }
        let before = ALLOCATIONS.with(Cell::get);
        let steps_before = t.total_steps();
        for _ in 0..5 {
            t.train_episode().unwrap();
        }
        let allocations = ALLOCATIONS.with(Cell::get) - before;
        let steps = t.total_steps() - steps_before;
        assert!(steps > 100, "{learner:?}: {steps} steps is too few to tell");
        assert_eq!(
            allocations, 0,
            "{learner:?} with {followers} followers (lazy Adam: {lazy}): {allocations} \
             allocations in {steps} training steps"
        );
    }
}
