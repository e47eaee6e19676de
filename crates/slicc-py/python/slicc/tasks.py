"""Any PettingZoo environment as a slicc task: requirements checked once, then one call per
step from the Rust trainer.

The Rust side (``slicc._core``) drives an :class:`Adapter`: ``specs()`` once, then
``reset(seed)`` and ``step(actions)``, each returning every agent's observation flattened
into one float32 array (agents in ``possible_agents`` order), so a step crosses into Python
once.
"""

from __future__ import annotations

import importlib
from typing import Any, Callable, Optional, Union

import numpy as np

EnvLike = Union[str, Callable[[], Any], Any]


def _space_name(space: Any) -> str:
    return f"{type(space).__module__}.{type(space).__name__}{getattr(space, 'shape', '')}"


class Adapter:
    """A PettingZoo ``ParallelEnv`` (an AEC env is converted) for the Rust trainer.

    Requirements, checked here with the agent and space named: ``Discrete`` actions, ``Box``
    observations (flatten others first: ``pettingzoo.utils.wrappers`` or SuperSuit's
    ``flatten_v0``), a fixed ``possible_agents``. The joint episode ends when any agent's
    does: an agent that terminates ends it as terminated (no bootstrap), a truncation as
    truncated (the learners still bootstrap). ``success`` is read from the agents' infos
    (``success_key``): true where any agent reports a true value on the last step.

    Each observed value's typical magnitude (``learn.scale_inputs``) is its ``Box`` bound
    where that is finite, else 1 until :meth:`estimate_unbounded` measures it;
    :meth:`use_recorded_scales` replaces both with a run's.

    An environment with a global state (a ``Box`` ``state_space`` and ``state()``, as MPE's)
    offers it to the learners that train on it (QMIX's mixer): :meth:`state_spec` and
    :meth:`state`, its scales found as the observations' are.
    """

    def __init__(self, env: Any, success_key: str = "success") -> None:
        try:
            from pettingzoo.utils.env import AECEnv
            from pettingzoo.utils.conversions import aec_to_parallel
        except ImportError as e:  # pragma: no cover - pettingzoo is a dependency
            raise ImportError("slicc's environments need pettingzoo: pip install pettingzoo") from e
        if isinstance(env, AECEnv):
            env = aec_to_parallel(env)
        if not hasattr(env, "possible_agents") or not hasattr(env, "step"):
            raise TypeError(
                f"env: {type(env).__name__} is not a PettingZoo ParallelEnv or AEC env "
                "(it needs possible_agents, reset, step, observation_space and action_space)"
            )
        self.env = env
        self.names = list(env.possible_agents)
        self.success_key = success_key
        from gymnasium import spaces

        self.sizes: list[int] = []
        self.counts: list[int] = []
        self.scales: list[list[float]] = []
        self.scaled_by: list[str] = []
        self._unbounded: list[np.ndarray] = []
        for name in self.names:
            act = env.action_space(name)
            if not isinstance(act, spaces.Discrete):
                raise TypeError(
                    f"env: agent {name!r} has action space {_space_name(act)}; slicc's learners "
                    "take Discrete actions (discretise a Box, or flatten a MultiDiscrete to one "
                    "Discrete, with a wrapper first)"
                )
            if int(act.start) != 0:
                raise TypeError(f"env: agent {name!r}: Discrete actions must start at 0, not {act.start}")
            obs = env.observation_space(name)
            if not isinstance(obs, spaces.Box):
                raise TypeError(
                    f"env: agent {name!r} has observation space {_space_name(obs)}; slicc takes "
                    "Box observations: flatten it first (gymnasium.spaces.flatten_space with "
                    "a wrapper, or SuperSuit's flatten_v0)"
                )
            size = int(np.prod(obs.shape))
            low = np.asarray(obs.low, dtype=np.float64).ravel()
            high = np.asarray(obs.high, dtype=np.float64).ravel()
            bound = np.maximum(np.abs(low), np.abs(high))
            finite = np.isfinite(bound) & (bound > 0)
            # The typical magnitude of each value (learn.scale_inputs): the Box's bound where
            # it is finite, else 1.
            self.scales.append(np.where(finite, bound, 1.0).astype(np.float32).tolist())
            self.scaled_by.append("bounds" if finite.all() else ("partly bounds" if finite.any() else "none"))
            self._unbounded.append(~finite)
            self.sizes.append(size)
            self.counts.append(int(act.n))
        self._obs = np.zeros(sum(self.sizes), dtype=np.float32)
        # Each agent's slot of the flat buffer, shaped as its space: a step copies each
        # observation straight into its slot (the common case, below).
        self._slots: list[tuple[str, tuple, np.ndarray]] = []
        at = 0
        for name, size in zip(self.names, self.sizes):
            shape = tuple(env.observation_space(name).shape)
            self._slots.append((name, shape, self._obs[at : at + size].reshape(shape)))
            at += size
        self._live: list = []
        self._everyone = False
        # The global state, where the environment has one.
        self.state_size = 0
        self.state_scale: list[float] = []
        self.state_scaled_by: Optional[str] = None
        self._state_unbounded = np.zeros(0, dtype=bool)
        space = getattr(env, "state_space", None)
        if isinstance(space, spaces.Box) and callable(getattr(env, "state", None)):
            low = np.asarray(space.low, dtype=np.float64).ravel()
            high = np.asarray(space.high, dtype=np.float64).ravel()
            bound = np.maximum(np.abs(low), np.abs(high))
            finite = np.isfinite(bound) & (bound > 0)
            self.state_size = int(np.prod(space.shape))
            self.state_scale = np.where(finite, bound, 1.0).astype(np.float32).tolist()
            self.state_scaled_by = "bounds" if finite.all() else ("partly bounds" if finite.any() else "none")
            self._state_unbounded = ~finite

    def use_recorded_scales(self, scales: Any) -> None:
        """Takes the observation scales a run recorded: one list per agent, in
        ``possible_agents`` order, each of the agent's observation size, finite and positive
        (what ``task.args.observation_scales`` holds; the Rust trainer calls this)."""
        if not isinstance(scales, (list, tuple)) or len(scales) != len(self.names):
            got = f"{len(scales)} entries" if isinstance(scales, (list, tuple)) else repr(scales)[:40]
            raise ValueError(
                f"observation scales: expected one list per agent ({len(self.names)}: "
                f"{self.names}), got {got}"
            )
        for name, size, scale in zip(self.names, self.sizes, scales):
            if not isinstance(scale, (list, tuple)) or len(scale) != size:
                raise ValueError(
                    f"observation scales: agent {name!r} observes {size} values, so its list "
                    f"needs {size} scales, got {scale!r:.60}"
                )
            bad = [v for v in scale if not (isinstance(v, (int, float)) and np.isfinite(v) and v > 0)]
            if bad:
                raise ValueError(
                    f"observation scales: agent {name!r}: {bad[0]!r} is not a finite positive number"
                )
        self.scales = [[float(v) for v in scale] for scale in scales]
        self.scaled_by = ["recorded"] * len(self.names)

    def use_recorded_state_scale(self, scale: Any) -> None:
        """Takes the global state's scale a run recorded (``task.args.state_scale``): one
        finite positive number per state value."""
        if not isinstance(scale, (list, tuple)) or len(scale) != self.state_size:
            raise ValueError(
                f"state scale: the environment's state holds {self.state_size} values, so the "
                f"list needs {self.state_size}, got {scale!r:.60}"
            )
        bad = [v for v in scale if not (isinstance(v, (int, float)) and np.isfinite(v) and v > 0)]
        if bad:
            raise ValueError(f"state scale: {bad[0]!r} is not a finite positive number")
        self.state_scale = [float(v) for v in scale]
        self.state_scaled_by = "recorded"

    def unbounded(self, with_state: bool = False) -> bool:
        """Whether any observed value's (or, ``with_state``, state value's) ``Box`` bound is
        infinite (or zero)."""
        state = with_state and bool(self._state_unbounded.any())
        return any(mask.any() for mask in self._unbounded) or state

    def state_spec(self) -> Optional[tuple[int, list[float]]]:
        """The global state's size and scales, or None where the environment has none."""
        return (self.state_size, self.state_scale) if self.state_size else None

    def state(self) -> np.ndarray:
        """The environment's global state now, flattened to float32."""
        value = np.asarray(self.env.state(), dtype=np.float32).ravel()
        if value.size != self.state_size:
            raise ValueError(
                f"state() returned {value.size} values, but state_space holds {self.state_size}"
            )
        return value

    def estimate_unbounded(self, steps: int, seed: int, with_state: bool = False) -> None:
        """Measures the typical magnitude of each value whose ``Box`` gives none: its root
        mean square over ``steps`` steps of uniformly random actions (episodes reset with
        seeds drawn from ``seed``), then frozen. A value that stays 0 keeps 1. The values
        with finite bounds keep them. With ``with_state`` the global state's values are
        measured so too (reading ``state()``, for a learner that trains on it). Deterministic
        given the environment and ``seed``."""
        if not self.unbounded(with_state):
            return
        rng = np.random.default_rng(seed)
        squares = np.zeros(self._obs.size, dtype=np.float64)
        state_squares = np.zeros(self.state_size, dtype=np.float64)
        measure_state = with_state and bool(self._state_unbounded.any())
        seen = 0
        obs = self.reset(int(rng.integers(2**63)))
        for _ in range(steps):
            squares += np.square(obs, dtype=np.float64)
            if measure_state:
                state_squares += np.square(self.state(), dtype=np.float64)
            seen += 1
            actions = [int(rng.integers(n)) for n in self.counts]
            obs, _paid, terminated, truncated, _success = self.step(actions)
            if terminated or truncated:
                obs = self.reset(int(rng.integers(2**63)))
        rms = np.sqrt(squares / max(seen, 1))
        at = 0
        for k, (size, mask) in enumerate(zip(self.sizes, self._unbounded)):
            if mask.any():
                part = rms[at : at + size]
                estimate = np.where(part > 1e-6, part, 1.0).astype(np.float32)
                scale = np.asarray(self.scales[k], dtype=np.float32)
                self.scales[k] = np.where(mask, estimate, scale).tolist()
                self.scaled_by[k] = "estimate" if mask.all() else "bounds and estimate"
            at += size
        if measure_state:
            part = np.sqrt(state_squares / max(seen, 1))
            estimate = np.where(part > 1e-6, part, 1.0).astype(np.float32)
            mask = self._state_unbounded
            scale = np.asarray(self.state_scale, dtype=np.float32)
            self.state_scale = np.where(mask, estimate, scale).tolist()
            self.state_scaled_by = "estimate" if mask.all() else "bounds and estimate"

    def specs(self) -> list[tuple[str, int, int, list[float]]]:
        return [
            (name, size, count, scale)
            for name, size, count, scale in zip(self.names, self.sizes, self.counts, self.scales)
        ]

    def _flatten(self, obs: dict) -> np.ndarray:
        try:
            # Every agent present, each an array of its space's shape (the common case): each
            # copied into its slot. Shapes are checked one by one: a total that matches is not
            # enough, and a scalar must not be broadcast.
            for name, shape, slot in self._slots:
                part = obs[name]
                if part.shape != shape:
                    break
                slot[...] = part
            else:
                return self._obs
        except (KeyError, AttributeError, ValueError, TypeError):
            pass
        at = 0
        for name, size in zip(self.names, self.sizes):
            if name in obs:
                value = np.asarray(obs[name], dtype=np.float32)
                if value.size != size:
                    raise ValueError(
                        f"agent {name!r} observed {value.size} values (shape {value.shape}), but its "
                        f"observation space holds {size}: each observation must have its space's shape"
                    )
                self._obs[at : at + size] = value.ravel()
            at += size
        return self._obs

    def reset(self, seed: Optional[int]) -> np.ndarray:
        obs, _infos = self.env.reset(seed=None if seed is None else int(seed) % (2**63))
        self._live = list(self.env.agents)
        self._everyone = self._live == self.names
        self._obs.fill(0.0)
        return self._flatten(obs)

    def step(self, actions: list[int]) -> tuple[np.ndarray, list[float], bool, bool, Optional[bool]]:
        names = self.names
        if self._everyone:
            joint = dict(zip(names, actions))
        else:
            live = set(self._live)
            joint = {name: actions[k] for k, name in enumerate(names) if name in live}
        obs, rewards, terms, truncs, infos = self.env.step(joint)
        paid = [float(rewards.get(name, 0.0)) for name in names]
        terminated = any(terms.values())
        truncated = any(truncs.values())
        agents = self.env.agents
        if len(agents) != len(self._live):
            # An agent that left without a flag, or no agents left, ends the episode too.
            if not (terminated or truncated):
                if agents:
                    terminated = True
                else:
                    truncated = True
            self._live = list(agents)
            self._everyone = False
        success: Optional[bool] = None
        if terminated or truncated:
            key = self.success_key
            seen = [info[key] for info in infos.values() if key in info]
            success = any(bool(v) for v in seen) if seen else None
        return self._flatten(obs), paid, bool(terminated), bool(truncated), success


def resolve(env: EnvLike, env_kwargs: Optional[dict] = None) -> tuple[Callable[[], Any], Optional[str]]:
    """``env`` as a zero-argument factory and the importable name a run records for it
    (``"package.module:factory"``), or None where it has none (an instance, a lambda)."""
    if env_kwargs is not None and not isinstance(env_kwargs, dict):
        raise ValueError(
            f"env_kwargs={env_kwargs!r}: give a dict of keyword arguments for the factory "
            "(e.g. env_kwargs={'N': 3})"
        )
    kwargs = dict(env_kwargs or {})
    if isinstance(env, str):
        if ":" not in env:
            raise ValueError(
                f"env={env!r}: name a factory as 'package.module:function' "
                "(e.g. 'mpe2.simple_speaker_listener_v4:parallel_env')"
            )
        module, _, attr = env.partition(":")
        try:
            factory = getattr(importlib.import_module(module), attr)
        except (ImportError, AttributeError) as e:
            raise ValueError(f"env={env!r}: cannot import it: {e}") from e
        return (lambda: factory(**kwargs)), env
    if callable(env) and not hasattr(env, "possible_agents"):
        name = None
        module, qual = getattr(env, "__module__", None), getattr(env, "__qualname__", "")
        if module and qual and "<" not in qual and module != "__main__":
            name = f"{module}:{qual}"
        return (lambda: env(**kwargs)), name
    if kwargs:
        raise ValueError("env_kwargs apply to a factory or a name, not to an environment instance")
    return (lambda: env), None


def make_adapter_factory(factory: Callable[[], Any], success_key: str) -> Callable[[int], Adapter]:
    """What the Rust trainer calls with a seed for each environment it needs: a fresh one
    from ``factory`` (an instance given directly is reused: one environment at a time). The
    trainer gives it the observation scales the run recorded, where it estimated them."""

    def make(_seed: int) -> Adapter:
        return Adapter(factory(), success_key=success_key)

    return make


def describe(env: Any) -> str:
    return getattr(env, "metadata", {}).get("name") or type(env).__name__


__all__ = ["Adapter", "resolve", "make_adapter_factory", "describe"]
