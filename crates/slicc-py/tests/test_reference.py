"""The pure-Python step that `python -m slicc.bench` times against is the Rust step."""

from __future__ import annotations

import numpy as np
import pytest

import slicc
from slicc import _reference

NO_RANDOMNESS = {
    "env.noise.x": 0.0,
    "env.noise.y": 0.0,
    "env.noise.theta": 0.0,
    "env.noise.v": 0.0,
    "env.start.position_jitter": 0.0,
    "env.start.heading_jitter": 0.0,
}


@pytest.mark.parametrize("reward", ["rp_alpha", "rp_beta", "global"])
def test_without_noise_the_reference_steps_exactly_as_the_rust_task(reward, monkeypatch):
    # Noise and start jitter off on both sides: then both are deterministic and must agree.
    monkeypatch.setattr(_reference, "NOISE_STD", np.zeros(4))
    monkeypatch.setattr(_reference, "POSITION_JITTER", 0.0)
    monkeypatch.setattr(_reference, "HEADING_JITTER", 0.0)
    # r^g is the centralized (and VDN) learners' reward: a config for SLiCC refuses it.
    learner = "centralized" if reward == "global" else "slicc"
    rust = slicc.parallel_env(**NO_RANDOMNESS, **{"env.reward": reward, "learner": learner})
    python = _reference.ReferenceTransportEnv(0, reward=reward)
    rng = np.random.default_rng(3)
    for episode in range(5):
        obs_r, _ = rust.reset(seed=episode)
        obs_p = python.reset(seed=episode)
        np.testing.assert_array_equal(obs_r["prosocial"], obs_p["prosocial"])
        steps = 0
        while rust.agents:
            # Mostly speed up and turn gently, so some episodes run long.
            acts = {a: int(rng.choice([0, 3, 3, 7, 6, 1])) for a in rust.agents}
            obs_r, rew_r, term_r, trunc_r, info_r = rust.step(acts)
            obs_p, rew_p, term_p, trunc_p, info_p = python.step(acts)
            for a in ("prosocial", "introspective"):
                np.testing.assert_allclose(obs_r[a], obs_p[a], rtol=0, atol=1e-6)
                assert rew_r[a] == pytest.approx(rew_p[a], abs=1e-9)
                assert (term_r[a], trunc_r[a]) == (term_p[a], trunc_p[a])
            steps += 1
        outcome_r = info_r["prosocial"]["outcome"]
        outcome_p = info_p["prosocial"]["outcome"]
        assert outcome_r == outcome_p
        assert steps == outcome_r["length"]
