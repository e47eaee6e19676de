"""The PettingZoo environment: the API tests, seeding, the reward terms and bad input."""

from __future__ import annotations

import numpy as np
import pytest
from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test

import slicc


def test_the_parallel_env_passes_pettingzoos_api_test():
    parallel_api_test(slicc.parallel_env(), num_cycles=1000)


def test_the_parallel_env_is_a_pure_function_of_the_seed_over_many_steps():
    parallel_seed_test(slicc.parallel_env, num_cycles=1000)


def test_the_aec_form_passes_pettingzoos_api_test_in_the_stackelberg_order():
    env = slicc.aec_env()
    api_test(env, num_cycles=300)
    env.reset(seed=1)
    assert env.agent_selection == "prosocial"


def test_agents_spaces_and_observations_are_the_papers():
    env = slicc.parallel_env()
    assert env.possible_agents == ["prosocial", "introspective"]
    assert env.observation_space("prosocial").shape == (8,)
    assert env.observation_space("introspective").shape == (4,)
    assert env.action_space("introspective").n == 9
    # Built once, not per call.
    assert env.observation_space("prosocial") is env.observation_space("prosocial")
    assert env.action_space("prosocial") is env.action_space("prosocial")
    obs, _ = env.reset(seed=0)
    # I observes itself: the second half of P's observation of both robots.
    np.testing.assert_array_equal(obs["introspective"], obs["prosocial"][4:])
    assert obs["prosocial"].dtype == np.float32


def test_rewards_are_the_prototypes_of_the_reward_terms():
    # RP_alpha: P's reward holds the formation term, I's only its own goal and preference.
    env = slicc.parallel_env()
    env.reset(seed=2)
    rng = np.random.default_rng(0)
    steps = 0
    while env.agents:
        acts = {a: int(rng.integers(9)) for a in env.agents}
        _, rewards, terms, truncs, infos = env.step(acts)
        info = infos["prosocial"]
        r_p = info["r_int"] + info["r_goal"][0] + info["r_ap"][0]
        r_i = info["r_goal"][1] + info["r_ap"][1]
        assert rewards["prosocial"] == pytest.approx(r_p, abs=1e-12)
        assert rewards["introspective"] == pytest.approx(r_i, abs=1e-12)
        steps += 1
    outcome = info["outcome"]
    assert outcome["length"] == steps
    assert outcome["terminated"] == terms["prosocial"]
    assert terms["prosocial"] != truncs["prosocial"]
    assert outcome["success"] == (
        outcome["kept_formation"] and outcome["reached_target"] and outcome["long_enough"]
    )


def test_the_same_seed_gives_the_same_episode_and_another_seed_another():
    def episode(seed):
        env = slicc.parallel_env()
        obs, _ = env.reset(seed=seed)
        trace = [obs["prosocial"].copy()]
        while env.agents:
            obs, *_ = env.step({"prosocial": 3, "introspective": 3})
            trace.append(obs["prosocial"].copy())
        return np.array(trace)

    np.testing.assert_array_equal(episode(7), episode(7))
    assert not np.array_equal(episode(7)[:5], episode(8)[:5])


def test_a_team_of_two_followers_and_the_physics_simulator_are_config_choices():
    team = slicc.parallel_env(env__followers=2)
    assert team.possible_agents == ["prosocial", "introspective_1", "introspective_2"]
    assert team.observation_space("prosocial").shape == (12,)
    parallel_api_test(team, num_cycles=200)
    physics = slicc.parallel_env(**{"env.simulator": "physics"})
    obs, _ = physics.reset(seed=0)
    obs, rewards, *_ = physics.step({"prosocial": 3, "introspective": 3})
    assert all(np.isfinite(o).all() for o in obs.values())
    assert "physics" in physics.config_toml


def test_bad_input_is_a_clear_error_naming_the_field():
    with pytest.raises(slicc.ConfigError, match="env.followers"):
        slicc.parallel_env(env__followers=9)
    with pytest.raises(slicc.ConfigError, match="unknown key"):
        slicc.parallel_env(env__no_such_field=1)
    env = slicc.parallel_env()
    with pytest.raises(RuntimeError, match="reset"):
        env.step({"prosocial": 0, "introspective": 0})
    env.reset(seed=0)
    with pytest.raises(slicc.ConfigError, match="out of range"):
        env.step({"prosocial": 9, "introspective": 0})
    with pytest.raises(ValueError, match="missing"):
        env.step({"prosocial": 0})


def test_a_random_policy_loop_over_many_episodes_reports_success_rates():
    env = slicc.parallel_env()
    rng = np.random.default_rng(1)
    lengths = []
    for episode in range(20):
        env.reset(seed=100 + episode)
        while env.agents:
            _, _, _, _, infos = env.step({a: int(rng.integers(9)) for a in env.agents})
        lengths.append(infos["prosocial"]["outcome"]["length"])
    # Random actions drop the object long before the 200-step limit.
    assert 0 < np.mean(lengths) < env.max_steps


def test_a_bad_kernel_path_is_refused_at_import_and_the_portable_one_is_taken():
    """SLICC_KERNELS is checked when the module loads, as the CLI checks it at start."""
    import os
    import subprocess
    import sys

    def run(value: str, code: str) -> subprocess.CompletedProcess:
        env = dict(os.environ, SLICC_KERNELS=value)
        return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)

    bad = run("sse9", "import slicc")
    assert bad.returncode != 0
    assert "ConfigError" in bad.stderr
    assert 'SLICC_KERNELS="sse9" names no kernel path: use avx512, avx2 or portable' in bad.stderr
    # The portable path is on every CPU: the module loads, and steps as with the default.
    steps = "import slicc; e = slicc.parallel_env(); print(e.reset(seed=3)[0]['prosocial'].tolist())"
    portable = run("portable", steps)
    assert portable.returncode == 0, portable.stderr
    assert portable.stdout == run("", steps).stdout
