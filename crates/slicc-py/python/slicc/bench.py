"""What a step of the environment costs from Python: ``python -m slicc.bench``.

Four loops of the same random policy (uniform joint actions drawn in advance, a reset at the
end of every episode) on the paper's kinematic task:

1. ``rust``: the Rust environment stepping itself (no Python in the loop): the floor;
2. ``core``: ``slicc.TransportEnv.step`` called from Python, one call per step;
3. ``pettingzoo``: ``slicc.parallel_env()`` through PettingZoo's dict API;
4. ``N envs``: N PettingZoo envs stepped in turn from one Python thread;
5. ``pure python``: ``slicc._reference``, the same step (eqs. 1-4 and the rewards) in numpy.

Reported as steps per second and as ratios to the pure-Python step measured in the same run,
so the numbers compare across machines; the per-call overhead is ``core`` minus ``rust``.
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Callable

import numpy as np

import slicc
from slicc import _core
from slicc._reference import ReferenceTransportEnv


def _actions(steps: int, agents: int, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, 9, size=(steps, agents)).tolist()


def _time(loop: Callable[[], int], repeats: int) -> float:
    """Best steps/s over ``repeats`` runs of ``loop`` (which returns its step count)."""
    best = 0.0
    for _ in range(repeats):
        start = time.perf_counter()
        steps = loop()
        best = max(best, steps / (time.perf_counter() - start))
    return best


def measure(steps: int = 20000, envs: int = 8, repeats: int = 3, seed: int = 0) -> dict:
    """Steps per second of each loop (see the module's docstring)."""
    joint = _actions(steps, 2, seed)

    def rust() -> int:
        n, _seconds = _core.native_random_steps(steps, seed=seed)
        return n

    def core() -> int:
        env = slicc.TransportEnv(seed=seed)
        env.reset(seed)
        for a in joint:
            _, _, term, trunc, _ = env.step(a)
            if term or trunc:
                env.reset()
        return steps

    def pettingzoo() -> int:
        env = slicc.parallel_env(seed=seed)
        env.reset(seed=seed)
        names = env.possible_agents
        for a in joint:
            env.step(dict(zip(names, a)))
            if not env.agents:
                env.reset()
        return steps

    def many() -> int:
        pool = [slicc.parallel_env(seed=seed + k) for k in range(envs)]
        for k, env in enumerate(pool):
            env.reset(seed=seed + k)
        names = pool[0].possible_agents
        for t in range(0, steps, envs):
            for k, env in enumerate(pool):
                env.step(dict(zip(names, joint[(t + k) % steps])))
                if not env.agents:
                    env.reset()
        return steps - steps % envs

    def reference() -> int:
        env = ReferenceTransportEnv(seed)
        env.reset(seed)
        names = ("prosocial", "introspective")
        for a in joint:
            _, _, term, trunc, _ = env.step(dict(zip(names, a)))
            if term["prosocial"] or trunc["prosocial"]:
                env.reset()
        return steps

    rates = {
        "rust": _time(rust, repeats),
        "core": _time(core, repeats),
        "pettingzoo": _time(pettingzoo, repeats),
        f"{envs} envs": _time(many, repeats),
        "pure python": _time(reference, repeats),
    }
    return rates


class NullEnv:
    """A PettingZoo ``ParallelEnv`` that does almost nothing, in Speaker-Listener's shapes
    (observations of 3 and 11 values, 3 and 5 actions, 25-step episodes): what is left of
    ``from rust`` against ``env alone`` on it is the crossing itself, without the noise of a
    real environment's step (``python -m slicc.bench --env slicc.bench:NullEnv``). Each step
    returns fresh dicts, as a real environment does; the arrays are its own."""

    metadata = {"name": "null"}

    def __init__(self, max_cycles: int = 25) -> None:
        from gymnasium import spaces

        self.possible_agents = ["speaker_0", "listener_0"]
        self.agents = list(self.possible_agents)
        sizes = {"speaker_0": 3, "listener_0": 11}
        self._obs_spaces = {a: spaces.Box(-np.inf, np.inf, (n,), np.float32) for a, n in sizes.items()}
        self._act_spaces = {"speaker_0": spaces.Discrete(3), "listener_0": spaces.Discrete(5)}
        self._arrays = {a: np.zeros(n, np.float32) for a, n in sizes.items()}
        self._max = max_cycles
        self._t = 0

    def observation_space(self, agent: str):
        return self._obs_spaces[agent]

    def action_space(self, agent: str):
        return self._act_spaces[agent]

    def reset(self, seed=None, options=None):
        self._t = 0
        self.agents = list(self.possible_agents)
        return dict(self._arrays), {a: {} for a in self.agents}

    def step(self, actions: dict):
        self._t += 1
        over = self._t >= self._max
        agents = self.agents
        obs = dict(self._arrays)
        if over:
            self.agents = []
        return (obs, {a: 0.0 for a in agents}, {a: False for a in agents},
                {a: over for a in agents}, {a: {} for a in agents})


def measure_env(env: str, env_kwargs: dict, steps: int = 20000, repeats: int = 3, seed: int = 0) -> dict:
    """The cost of crossing into a PettingZoo environment (``--env``), in three loops of
    uniformly random joint actions: ``env alone`` (its own ``step`` with a dict, from a
    Python loop: the floor), ``adapter`` (``slicc.tasks.Adapter.step``, from Python) and
    ``from rust`` (the adapter driven from Rust as the trainer drives it, the GIL taken per
    step). The crossing is ``from rust`` minus ``env alone``, per step."""
    from slicc import tasks

    factory, _ = tasks.resolve(env, env_kwargs)
    probe = tasks.Adapter(factory())
    rng = np.random.default_rng(seed)
    joint = np.stack([rng.integers(0, n, size=steps) for n in probe.counts], axis=1).tolist()
    names = probe.names

    def alone() -> int:
        e = factory()
        e.reset(seed=seed)
        for a in joint:
            e.step(dict(zip(names, a)))
            if not e.agents:
                e.reset()
        return steps

    def adapter() -> int:
        a = tasks.Adapter(factory())
        a.reset(seed)
        for act in joint:
            _, _, term, trunc, _ = a.step(act)
            if term or trunc:
                a.reset(None)
        return steps

    def from_rust() -> int:
        make = tasks.make_adapter_factory(factory, "success")
        n, _seconds = _core.task_random_steps(make, steps, seed=seed)
        return n

    return {
        "env alone": _time(alone, repeats),
        "adapter": _time(adapter, repeats),
        "from rust": _time(from_rust, repeats),
    }


def main() -> None:
    parser = argparse.ArgumentParser(
        prog="python -m slicc.bench",
        description="Steps per second of the slicc environment from Python, against the same "
        "step in pure Python (numpy) measured in the same run.",
    )
    parser.add_argument("--steps", type=int, default=20000, help="steps per loop (20000)")
    parser.add_argument("--envs", type=int, default=8, help="envs stepped in turn (8)")
    parser.add_argument("--repeats", type=int, default=3, help="best of this many runs (3)")
    parser.add_argument("--json", action="store_true", help="print JSON")
    parser.add_argument(
        "--env",
        metavar="MODULE:FACTORY",
        help="instead, the cost of crossing into this PettingZoo environment per step, e.g. "
        "mpe2.simple_speaker_listener_v4:parallel_env (discrete actions are asked for); "
        "'null' is an environment that does almost nothing (slicc.bench:NullEnv), on which "
        "the crossing alone is measured",
    )
    args = parser.parse_args()
    if args.env:
        kwargs = {"continuous_actions": False} if args.env.startswith("mpe2.") else {}
        if args.env == "null":
            args.env = "slicc.bench:NullEnv"
        rates = measure_env(args.env, kwargs, args.steps, args.repeats)
        if args.json:
            print(json.dumps(rates, indent=2))
            return
        print(f"{'loop':<14}{'steps/s':>12}{'us/step':>10}")
        for name, rate in rates.items():
            print(f"{name:<14}{rate:>12,.0f}{1e6 / rate:>10.2f}")
        crossing = 1e6 / rates["from rust"] - 1e6 / rates["env alone"]
        pyo3 = 1e6 / rates["from rust"] - 1e6 / rates["adapter"]
        print(f"\nthe crossing per step beyond the environment's own step: {crossing:.2f} us "
              f"(of which the Rust-Python call: {pyo3:.2f} us)")
        return
    rates = measure(args.steps, args.envs, args.repeats)
    if args.json:
        print(json.dumps(rates, indent=2))
        return
    floor = rates["pure python"]
    print(f"{'loop':<14}{'steps/s':>12}{'x pure python':>16}{'us/step':>10}")
    for name, rate in rates.items():
        print(f"{name:<14}{rate:>12,.0f}{rate / floor:>16.1f}{1e6 / rate:>10.2f}")
    overhead = 1e6 / rates["core"] - 1e6 / rates["rust"]
    print(f"\nPython call overhead per step (core - rust): {overhead:.2f} us")


if __name__ == "__main__":
    main()
