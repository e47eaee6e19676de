"""Any PettingZoo environment through the Rust trainer: MPE Speaker-Listener (mpe2) with every
learner, an exact resume, the run's record, evaluation, Level-Based Foraging, and the
requirement errors."""

from __future__ import annotations

import os
from pathlib import Path
import signal

import numpy as np
import pytest

import slicc
from slicc.tasks import Adapter

SL = "mpe2.simple_speaker_listener_v4:parallel_env"
SL_ARGS = {"max_cycles": 25, "continuous_actions": False}
SMALL = {"learn.hidden": 32, "learn.batch_size": 16, "learn.replay_capacity": 2000, "eval.every": 0}


@pytest.mark.parametrize(
    "learner", ["slicc", "centralized", "independent", "vdn", "qmix", "nash-dqn", "bi-dqn"]
)
def test_every_pair_learner_trains_on_speaker_listener(tmp_path, learner):
    run = slicc.train(
        env=SL, env_kwargs=SL_ARGS, learner=learner, leader="speaker_0", seed=1,
        out=tmp_path / learner, steps=300, progress=False, **SMALL,
    )
    rows = (run / "metrics.csv").read_text().splitlines()[1:]
    assert 12 <= len(rows) <= 13  # 25-step episodes until 300 steps
    config = (run / "config.toml").read_text()
    assert 'factory = "mpe2.simple_speaker_listener_v4:parallel_env"' in config
    assert 'name = "speaker_0"' in config and 'role = "P"' in config
    # The team reward for the joint-value learners, each agent's own for the others.
    assert ('reward = "team"' in config) == (learner in ("centralized", "vdn", "qmix"))
    report = slicc.evaluate(run, episodes=3)
    assert report["episodes"] == 3 and report["length_mean"] == 25.0
    assert not report["has_success"] and report["success_ratio"] is None
    assert len(report["agent_returns"]) == 2 and np.isfinite(report["reward_mean"])


def test_a_pettingzoo_run_resumes_exactly(tmp_path, ctrl_c):
    common = dict(env=SL, env_kwargs=SL_ARGS, leader="speaker_0", seed=2, progress=False, **SMALL)
    whole = slicc.train(out=tmp_path / "whole", episodes=16, **common)
    seen = []

    def interrupt_at_seventh(episode, total, reward, success):
        seen.append(episode)
        if episode == 7:
            os.kill(os.getpid(), signal.SIGINT)  # what Ctrl-C does

    cut = tmp_path / "cut"
    with pytest.raises(KeyboardInterrupt):
        slicc.train(out=cut, episodes=16, **{**common, "progress": interrupt_at_seventh})
    assert seen == list(range(1, 8))
    # The environment is rebuilt from the run's record.
    slicc.train(out=cut, resume=True, progress=False)
    assert (cut / "metrics.csv").read_text() == (whole / "metrics.csv").read_text()
    assert (cut / "weights.safetensors").read_bytes() == (whole / "weights.safetensors").read_bytes()


def test_the_policy_acts_on_a_pettingzoo_run(tmp_path):
    run = slicc.train(env=SL, env_kwargs=SL_ARGS, seed=3, out=tmp_path / "r", episodes=4,
                      progress=False, **SMALL)
    policy = slicc.load_run(run)
    assert policy.agents == ["speaker_0", "listener_0"]
    # P (the speaker, the first agent) sees its own 3 values and the listener's 11.
    action = policy.act(np.zeros(14, dtype=np.float32), np.zeros(11, dtype=np.float32))
    assert action.shape == (2,) and 0 <= action[0] < 3 and 0 <= action[1] < 5
    decision = policy.decide(np.zeros(14, dtype=np.float32), np.zeros(11, dtype=np.float32))
    assert decision["q_p"].shape == (3, 5) and decision["q_i"].shape == (5,)


def test_level_based_foraging_trains(tmp_path):
    pytest.importorskip("lbforaging")
    from lbforaging.foraging.environment import ForagingEnv  # noqa: F401

    from pettingzoo.utils.conversions import parallel_wrapper_fn  # noqa: F401

    import gymnasium as gym

    def lbf():
        return _GymMultiAgent(gym.make("Foraging-8x8-2p-2f-coop-v3", max_episode_steps=25))

    run = slicc.train(env=lbf, seed=1, out=tmp_path / "lbf", steps=200, progress=False, **SMALL)
    assert len((run / "metrics.csv").read_text().splitlines()) > 2


# LBF's Gymnasium env (a tuple of agents) as a PettingZoo ParallelEnv.
from slicc.wrappers import GymTupleParallelEnv as _GymMultiAgent  # noqa: E402


def test_requirements_are_checked_with_the_agent_and_space_named():
    from mpe2 import simple_speaker_listener_v4

    continuous = simple_speaker_listener_v4.parallel_env(continuous_actions=True)
    with pytest.raises(TypeError, match="speaker_0.*Discrete"):
        Adapter(continuous)
    with pytest.raises(TypeError, match="not a PettingZoo"):
        Adapter(object())
    with pytest.raises(ValueError, match="package.module:function"):
        slicc.train(env="mpe2", progress=False)
    with pytest.raises(ValueError, match="leader='nobody'"):
        slicc.train(env=SL, env_kwargs=SL_ARGS, leader="nobody", progress=False)
    # An AEC env is converted.
    aec = simple_speaker_listener_v4.env(continuous_actions=False)
    assert Adapter(aec).names == ["speaker_0", "listener_0"]


class _Misshapen:
    """A two-agent ParallelEnv whose observations do not match their Box(3) spaces."""

    metadata = {"name": "misshapen"}

    def __init__(self, shapes):
        import gymnasium

        self.possible_agents = ["a0", "a1"]
        self.agents = list(self.possible_agents)
        self._shapes = shapes
        self._spaces = {a: gymnasium.spaces.Box(-1.0, 1.0, (3,), np.float32) for a in self.possible_agents}

    def observation_space(self, agent):
        return self._spaces[agent]

    def action_space(self, agent):
        import gymnasium

        return gymnasium.spaces.Discrete(3)

    def _obs(self):
        return {a: np.zeros(s, np.float32) if s != () else np.float32(0.5) for a, s in zip(self.agents, self._shapes)}

    def reset(self, seed=None, options=None):
        return self._obs(), {a: {} for a in self.agents}

    def step(self, actions):
        flags = {a: False for a in self.agents}
        return self._obs(), {a: 0.0 for a in self.agents}, flags, flags, {a: {} for a in self.agents}


@pytest.mark.parametrize("shapes", [((4,), (2,)), ((), (3,)), ((3,), (4,))])
def test_an_observation_that_does_not_fit_its_space_is_refused_naming_the_agent(shapes):
    # 4 + 2 values fill the 6 slots too: each agent's own size is what counts.
    adapter = Adapter(_Misshapen(shapes))
    with pytest.raises(ValueError, match="agent 'a[01]' observed .* values .* its observation space holds 3"):
        adapter.reset(0)


def test_bad_arguments_name_themselves(tmp_path):
    with pytest.raises(ValueError, match="env_kwargs=\\[1, 2\\]: give a dict"):
        slicc.train(env=SL, env_kwargs=[1, 2], progress=False)
    with pytest.raises(ValueError, match="episodes=0: allowed is a whole number from 1"):
        slicc.evaluate(tmp_path, episodes=0)


class _Unbounded:
    """Two agents: a0's Box has no bounds and it observes [100, -3, 0, ±4] (the sign by the
    step's parity), a1's Box is [-2, 2]^2. Five-step episodes."""

    metadata = {"name": "unbounded"}

    def __init__(self):
        import gymnasium

        self.possible_agents = ["a0", "a1"]
        self.agents = list(self.possible_agents)
        self._spaces = {
            "a0": gymnasium.spaces.Box(-np.inf, np.inf, (4,), np.float32),
            "a1": gymnasium.spaces.Box(-2.0, 2.0, (2,), np.float32),
        }
        self._t = 0

    def observation_space(self, agent):
        return self._spaces[agent]

    def action_space(self, agent):
        import gymnasium

        return gymnasium.spaces.Discrete(2)

    def _obs(self):
        sign = 1.0 if self._t % 2 == 0 else -1.0
        return {"a0": np.array([100.0, -3.0, 0.0, 4.0 * sign], np.float32), "a1": np.array([1.0, -1.0], np.float32)}

    def reset(self, seed=None, options=None):
        self._t = 0
        self.agents = list(self.possible_agents)
        return self._obs(), {a: {} for a in self.agents}

    def step(self, actions):
        self._t += 1
        done = self._t >= 5
        truncs = {a: done for a in self.agents}
        terms = {a: False for a in self.agents}
        rewards = {a: float(actions[a]) for a in self.agents}
        return self._obs(), rewards, terms, truncs, {a: {} for a in self.agents}


def _recorded_agents(run):
    import tomllib

    task = tomllib.loads((run / "config.toml").read_text())["task"]
    return {a["name"]: a["observation_scale"] for a in task["agents"]}, task["args"]


def test_unbounded_observations_are_scaled_by_an_estimate_that_the_run_keeps(tmp_path):
    common = dict(env=_Unbounded(), seed=4, progress=False, learn__scale_inputs=True, **SMALL)
    run = slicc.train(out=tmp_path / "auto", episodes=4, observation_scale_steps=200, **common)
    scales, args = _recorded_agents(run)
    # a0's values: their root mean squares (0 keeps 1); a1's: its bounds. P sees both.
    assert scales["a0"] == [100.0, 3.0, 1.0, 4.0, 2.0, 2.0]
    assert scales["a1"] == [2.0, 2.0]
    assert args["observation_scale"] == ["estimate", "bounds"]
    assert args["observation_scale_steps"] == 200
    # Resuming and evaluating rebuild the environment with the recorded scales.
    slicc.train(out=run, env=_Unbounded(), episodes=6, resume=True, progress=False)
    assert len((run / "metrics.csv").read_text().splitlines()) == 1 + 6
    assert slicc.evaluate(run, episodes=2, env=_Unbounded())["episodes"] == 2
    # "bounds" keeps the old rule: 1 where the Box has no bound.
    run = slicc.train(out=tmp_path / "bounds", episodes=2, observation_scale="bounds", **common)
    scales, args = _recorded_agents(run)
    assert scales["a0"] == [1.0, 1.0, 1.0, 1.0, 2.0, 2.0] and args["observation_scale"] == ["none", "bounds"]
    # Nothing is measured where the networks do not scale their inputs.
    plain = {**common, "learn__scale_inputs": False}
    run = slicc.train(out=tmp_path / "plain", episodes=2, **plain)
    scales, args = _recorded_agents(run)
    assert scales["a0"][:4] == [1.0] * 4 and "observation_scales" not in args
    # Recorded scales that do not fit the environment are refused, naming the agent.
    adapter = Adapter(_Unbounded())
    with pytest.raises(ValueError, match="expected one list per agent \\(2: \\['a0', 'a1'\\]\\), got 1 entries"):
        adapter.use_recorded_scales([[1.0] * 4])
    with pytest.raises(ValueError, match="agent 'a1' observes 2 values, so its list needs 2 scales"):
        adapter.use_recorded_scales([[1.0] * 4, [1.0]])
    with pytest.raises(ValueError, match="agent 'a0': 0.0 is not a finite positive number"):
        adapter.use_recorded_scales([[1.0, 0.0, 1.0, 1.0], [1.0, 1.0]])
    with pytest.raises(ValueError, match="observation_scale='mean': allowed are 'auto' and 'bounds'"):
        slicc.train(out=tmp_path / "x", observation_scale="mean", **common)
    with pytest.raises(ValueError, match="observation_scale_steps=0: allowed is a whole number"):
        slicc.train(out=tmp_path / "x", observation_scale_steps=0, **common)


class _Stateful(_Unbounded):
    """_Unbounded with a global state no agent observes: the step count, a constant and a
    zero, in a Box without bounds."""

    metadata = {"name": "stateful"}

    def __init__(self):
        super().__init__()
        import gymnasium

        self.state_space = gymnasium.spaces.Box(-np.inf, np.inf, (3,), np.float32)

    def state(self):
        return np.array([10.0 * self._t, -5.0, 0.0], np.float32)


class _WithoutState:
    """Speaker-Listener with its state hidden: only what PettingZoo's ParallelEnv requires."""

    def __init__(self, **kwargs):
        from mpe2 import simple_speaker_listener_v4

        self._env = simple_speaker_listener_v4.parallel_env(**kwargs)
        self.possible_agents = self._env.possible_agents
        self.metadata = self._env.metadata

    @property
    def agents(self):
        return self._env.agents

    def observation_space(self, agent):
        return self._env.observation_space(agent)

    def action_space(self, agent):
        return self._env.action_space(agent)

    def reset(self, seed=None, options=None):
        return self._env.reset(seed=seed, options=options)

    def step(self, actions):
        return self._env.step(actions)


def test_the_centralized_learner_acts_on_the_environments_own_state(tmp_path):
    import tomllib

    common = dict(learner="centralized", seed=4, progress=False, **SMALL)
    run = slicc.train(
        env=_Stateful(), out=tmp_path / "state", episodes=30, observation_scale_steps=200,
        learn__scale_inputs=True, **common,
    )
    task = tomllib.loads((run / "config.toml").read_text())["task"]
    # By default ("auto") its P observes the state: 3 values, scaled as QMIX's state is.
    assert task["leader_observes"] == "state"
    assert task["agents"][0]["observation_size"] == 3
    assert task["agents"][0]["observation_scale"] == pytest.approx([10 * 6**0.5, 5.0, 1.0], rel=1e-6)
    assert task["args"]["state_scale_from"] == "estimate"
    slicc.train(out=run, env=_Stateful(), episodes=40, resume=True, progress=False)
    assert len((run / "metrics.csv").read_text().splitlines()) == 1 + 40
    assert slicc.evaluate(run, episodes=2, env=_Stateful())["episodes"] == 2
    # Its policy takes the state as P's observation.
    policy = slicc.load_run(run)
    assert policy.act(np.array([10.0, -5.0, 0.0], np.float32), np.array([1.0, -1.0], np.float32)).shape == (2,)
    # "all" keeps it on the observations: P's view of 4 + 2 values.
    run = slicc.train(env=_Stateful(), out=tmp_path / "all", episodes=3, leader_observes="all", **common)
    task = tomllib.loads((run / "config.toml").read_text())["task"]
    assert (task["leader_observes"], task["agents"][0]["observation_size"]) == ("all", 6)
    # On MPE, whose state is P's view with the speaker leading, it trains the same bit for bit.
    sl = dict(leader="speaker_0", steps=300, **common)
    on_state = slicc.train(env=SL, env_kwargs=SL_ARGS, out=tmp_path / "sl", **sl)
    on_obs = slicc.train(env=SL, env_kwargs=SL_ARGS, out=tmp_path / "sl-all", leader_observes="all", **sl)
    assert tomllib.loads((on_state / "config.toml").read_text())["task"]["leader_observes"] == "state"
    assert (on_state / "metrics.csv").read_text() == (on_obs / "metrics.csv").read_text()
    # A state() that raises is named, with what the environment said.
    broken = _Stateful()
    calls = []

    def refuse():
        calls.append(1)
        if len(calls) > 3:
            raise NotImplementedError("no state here")
        return np.zeros(3, np.float32)

    broken.state = refuse
    with pytest.raises(slicc.SliccError, match="no state here"):
        slicc.train(env=broken, out=tmp_path / "broken", episodes=3, **common)


def test_qmix_mixes_on_the_environments_own_state(tmp_path):
    import tomllib

    common = dict(learner="qmix", seed=4, progress=False, learn__scale_inputs=True, **SMALL)
    run = slicc.train(env=_Stateful(), out=tmp_path / "state", episodes=30, observation_scale_steps=200, **common)
    task = tomllib.loads((run / "config.toml").read_text())["task"]
    # The state's scales: each value's root mean square over the probe's steps (t = 0..4 in
    # turn: 10 sqrt(6)), 0 keeping 1, recorded with the run and given back on resume.
    assert task["state"]["size"] == 3
    assert task["state"]["scale"] == pytest.approx([10 * 6**0.5, 5.0, 1.0], rel=1e-6)
    assert task["args"]["state_scale_from"] == "estimate"
    slicc.train(out=run, env=_Stateful(), episodes=40, resume=True, progress=False)
    assert len((run / "metrics.csv").read_text().splitlines()) == 1 + 40
    assert slicc.evaluate(run, episodes=2, env=_Stateful())["episodes"] == 2
    # MPE's state is its agents' observations one after the other, what P's view holds with
    # the speaker leading: QMIX on it trains as on P's view, bit for bit.
    sl = dict(leader="speaker_0", steps=300, **{**common, "learn__scale_inputs": False})
    with_state = slicc.train(env=SL, env_kwargs=SL_ARGS, out=tmp_path / "sl", **sl)
    assert tomllib.loads((with_state / "config.toml").read_text())["task"]["state"]["size"] == 14
    hidden = slicc.train(env=lambda: _WithoutState(**SL_ARGS), out=tmp_path / "hidden", **sl)
    assert "state" not in tomllib.loads((hidden / "config.toml").read_text())["task"]
    assert (with_state / "metrics.csv").read_text() == (hidden / "metrics.csv").read_text()
    # A state that does not fit its space is named: by the scales' probe, and in training.
    bad = _Stateful()
    bad.state = lambda: np.zeros(2, np.float32)
    message = "state\\(\\) returned 2 values, but state_space holds 3"
    with pytest.raises(ValueError, match=message):
        slicc.train(env=bad, out=tmp_path / "bad", episodes=3, **common)
    with pytest.raises(slicc.SliccError, match=message):
        slicc.train(env=bad, out=tmp_path / "bad2", episodes=3, **{**common, "learn__scale_inputs": False})
    # A learner that does not train on the state never reads it, nor records it.
    broken = _Stateful()

    def refuse():
        raise NotImplementedError("no state here")

    broken.state = refuse
    run = slicc.train(env=broken, out=tmp_path / "iql", episodes=3, **{**common, "learner": "independent"})
    assert "state" not in tomllib.loads((run / "config.toml").read_text())["task"]


def test_the_tutorials_own_environment_trains_as_written(tmp_path, monkeypatch, capsys):
    # docs/python.md, "Writing one from scratch": the block runs as written and learns.
    docs = Path(__file__).resolve().parents[3] / "docs" / "python.md"
    text = docs.read_text()
    start = text.index("### Writing one from scratch")
    block = text[text.index("```python\n", start) + len("```python\n"):]
    block = block[: block.index("```\n")]
    monkeypatch.chdir(tmp_path)
    exec(compile(block, str(docs), "exec"), {"__name__": "tutorial"})
    success, reward = capsys.readouterr().out.split()[-2:]
    assert float(success) >= 0.95, (success, reward)
    assert (tmp_path / "runs" / "meet" / "config.toml").exists()


class _Leaver:
    """Two agents; b leaves after two steps without a flag; a's infos report `reached` (a
    success key of its own) on the last step. A Dict observation space if `dict_obs`."""

    metadata = {"name": "leaver"}

    def __init__(self, dict_obs=False):
        import gymnasium

        self.possible_agents = ["a", "b"]
        box = gymnasium.spaces.Box(-1.0, 1.0, (2,), np.float32)
        self._space = gymnasium.spaces.Dict({"x": box}) if dict_obs else box

    def observation_space(self, agent):
        return self._space

    def action_space(self, agent):
        import gymnasium

        return gymnasium.spaces.Discrete(2)

    def reset(self, seed=None, options=None):
        self.agents = list(self.possible_agents)
        self.t = 0
        return {a: np.zeros(2, np.float32) for a in self.agents}, {a: {} for a in self.agents}

    def step(self, actions):
        self.t += 1
        live = list(self.agents)
        if self.t == 2:
            self.agents = ["a"]  # b leaves, no termination or truncation flag
        flags = {a: False for a in live}
        infos = {a: ({"reached": actions.get("a") == 1} if self.t == 2 else {}) for a in live}
        obs = {a: np.full(2, 0.5, np.float32) for a in self.agents}
        return obs, {a: 1.0 for a in live}, flags, flags, infos


def test_an_agent_that_leaves_ends_the_episode_and_a_success_key_of_its_own_is_read(tmp_path):
    adapter = Adapter(_Leaver(), success_key="reached")
    adapter.reset(0)
    assert adapter.step([0, 0])[2:] == (False, False, None)
    # b left without a flag: the episode ends there, as terminated, with a's success read.
    obs, paid, terminated, truncated, success = adapter.step([1, 1])
    assert (terminated, truncated, success) == (True, False, True)
    assert paid == [1.0, 1.0]
    assert obs[2:].tolist() == [0.5, 0.5]  # the absent agent keeps its last observation
    run = slicc.train(env=_Leaver, success_key="reached", learner="independent", episodes=20, seed=1,
                      out=tmp_path / "leaver", progress=False, **SMALL)
    result = slicc.evaluate(run, episodes=5, env=_Leaver)
    assert result["has_success"] and result["episodes"] == 5
    assert all(n == 2 for n in [int(r.split(",")[1]) for r in (run / "metrics.csv").read_text().splitlines()[1:]])
    # A space other than Box is named with the wrapper that flattens it.
    with pytest.raises(TypeError, match="flatten"):
        Adapter(_Leaver(dict_obs=True))


def test_the_recorded_success_key_is_read_with_and_without_tomllib(tmp_path, monkeypatch):
    import sys

    from slicc.training import _recorded_success_key

    (tmp_path / "config.toml").write_text(
        '[task]\nname = "x"\n\n[task.args]\nsuccess_key = "reached \\\\ there"\nfactory = "m:f"\n\n'
        '[task.args.kwargs]\nsuccess_key = "nope"\n'
    )
    assert _recorded_success_key(tmp_path) == "reached \\ there"
    monkeypatch.setitem(sys.modules, "tomllib", None)  # as on Python 3.9 and 3.10
    assert _recorded_success_key(tmp_path) == "reached \\ there"
    (tmp_path / "config.toml").write_text("[task.args]\nsuccess_key = 'a \\ literal'\n")
    assert _recorded_success_key(tmp_path) == "a \\ literal"
    (tmp_path / "config.toml").write_text("[task]\nname = 'x'\n")
    assert _recorded_success_key(tmp_path) == "success"
