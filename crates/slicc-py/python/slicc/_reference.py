"""A pure-Python (numpy) twin of slicc's kinematic cooperative-transport task.

This is a speed reference for ``python -m slicc.bench``: it steps the same task as the Rust
``TransportEnv`` (``crates/slicc/src/env/kinematic.rs``) so that the two can be timed side by
side. It is not used for training and is not bit-for-bit equal to the Rust environment (its
random numbers come from numpy, not from slicc's generators), but every step computes the
same quantities, in the same order, with the default config of docs/task.md and one follower:

* the unicycle dynamics of the paper's eqs. 1-4 with additive Gaussian noise, the heading
  wrapped to (-pi, pi] and the speed clamped to [-v_max, v_max] (``env/dynamics.rs``);
* the nine actions of ``A^type`` (section V-B, ``env/actions.rs``);
* the reward terms of section V-A, ``r_int``, ``r_goal^k`` and ``r_ap^k``, combined by the
  RP_alpha (default), RP_beta or centralized prototype (``env/reward.rs``);
* termination when the object drops, truncation at the time limit and the three success
  conditions of section V-C (``env/task.rs``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

AGENTS = ("prosocial", "introspective")

# The defaults of docs/task.md (TransportConfig::default() in env/config.rs).
DT = 0.1  # Δt (s)
V_MAX = 0.22  # |v| <= v_max (m/s)
SIGMA = 0.5  # σ, the object's length (m)
NOISE_STD = np.array([0.002, 0.002, 0.005, 0.002])  # ε_x, ε_y (m), ε_θ (rad), ε_v (m/s)
POSITION_JITTER = 0.05  # start: each coordinate ± this (m)
HEADING_JITTER = 0.1  # start: heading ± this (rad)
DV, DW, LEVELS = 0.02, 0.2, 2  # action increments (m/s, rad/s), multiples per sign
TARGET_V, TARGET_THETA = 0.15, math.pi / 4  # (v*, θ*)
ZETA, MU_UPPER, MU_LOWER = 0.03, 0.05, 0.02  # r_ap
MAX_STEPS = 200  # T, truncation
BREAK_DISTANCE = 0.2  # the object drops above this distance error (m)
SUCCESS_DISTANCE, SUCCESS_SPEED, SUCCESS_HEADING = 0.1, 0.03, 0.1
SUCCESS_MIN_STEPS = 150

State = tuple[float, float, float, float]  # (x, y, θ, v)


def _signed_level(i: int, levels: int) -> float:
    """Maps slot ``i`` of ``2 * levels`` to ``-levels, .., -1, +1, .., +levels``."""
    return float(i - levels if i < levels else i - levels + 1)


def _decode(index: int) -> tuple[float, float]:
    """The increment ``(a^v, a^w)`` of action ``index``: 0 nothing, then linear, then angular."""
    lin = ang = 2 * LEVELS
    if not 0 <= index <= lin + ang:
        raise ValueError(f"action {index} is out of range: allowed is 0..{lin + ang + 1}")
    if index == 0:
        return 0.0, 0.0
    if index <= lin:
        return DV * _signed_level(index - 1, LEVELS), 0.0
    return 0.0, DW * _signed_level(index - 1 - lin, LEVELS)


def wrap_angle(angle: float) -> float:
    """Wraps an angle to (-π, π]."""
    wrapped = angle % math.tau
    return wrapped - math.tau if wrapped > math.pi else wrapped


def robot_step(s: State, linear: float, angular: float, eps: np.ndarray) -> State:
    """One decision step of eqs. 1-4, then θ wrapped and v clamped."""
    x, y, theta, v = s
    ex, ey, etheta, ev = eps.tolist()
    x1 = x + v * math.cos(theta) * DT + ex  # eq. 1
    y1 = y + v * math.sin(theta) * DT + ey  # eq. 2
    theta1 = theta + angular * DT + etheta  # eq. 3
    v1 = v + linear + ev  # eq. 4
    return x1, y1, wrap_angle(theta1), min(max(v1, -V_MAX), V_MAX)


def pair_error(a: State, b: State) -> float:
    """The distance error ``| ||p^P - p^I|| - σ |``."""
    return abs(math.hypot(a[0] - b[0], a[1] - b[1]) - SIGMA)


def goal(s: State) -> float:
    """``r_goal^k = -||(v^k, θ^k) - (v*, θ*)||``, the heading difference wrapped."""
    return -math.hypot(s[3] - TARGET_V, wrap_angle(s[2] - TARGET_THETA))


def preference(linear_now: float, linear_before: float) -> float:
    """``r_ap^k = μ_upper`` if ``|a^v_t - a^v_{t-1}| <= ζ``, else ``-μ_lower``."""
    # The same 1e-12 tolerance as the Rust code keeps a change of exactly ζ on the `<=` side.
    return MU_UPPER if abs(linear_now - linear_before) <= ZETA + 1e-12 else -MU_LOWER


def reached_target(s: State) -> bool:
    """Success condition (2) for one robot: within tolerance of ``(v*, θ*)``."""
    return (abs(s[3] - TARGET_V) <= SUCCESS_SPEED
            and abs(wrap_angle(s[2] - TARGET_THETA)) <= SUCCESS_HEADING)


class ReferenceTransportEnv:
    """Pure-Python (numpy) twin of the kinematic transport task, for speed comparison only."""

    def __init__(self, seed: int = 0, *, reward: str = "rp_alpha") -> None:
        if reward not in ("rp_alpha", "rp_beta", "global"):
            raise ValueError(f"reward {reward!r}: allowed are rp_alpha, rp_beta, global")
        self.reward = reward
        self.agents = list(AGENTS)
        self._seed_streams(seed)
        self._robots: list[State] = [(0.0, 0.0, 0.0, 0.0)] * 2
        self._previous_linear = [0.0, 0.0]
        self._formation_kept = True
        self._t = 0
        self._done = True

    def _seed_streams(self, seed: int) -> None:
        # Two streams as in the Rust EnvRngs: start poses and noise.
        init, noise = np.random.SeedSequence(seed).spawn(2)
        self._init_rng = np.random.default_rng(init)
        self._noise_rng = np.random.default_rng(noise)

    def reset(self, seed: int | None = None) -> dict[str, np.ndarray]:
        """Starts an episode: P at (0, +σ/2), I at (0, -σ/2), heading 0, at rest, jittered."""
        if seed is not None:
            self._seed_streams(seed)
        u = self._init_rng.uniform
        pj, hj = POSITION_JITTER, HEADING_JITTER
        self._robots = [
            (dx + u(-pj, pj), (SIGMA / 2 + dy) + u(-pj, pj), u(-hj, hj), 0.0)
            for dx, dy in ((0.0, 0.0), (0.0, -SIGMA))  # P's place, then I's offset from P
        ]
        self._previous_linear = [0.0, 0.0]
        self._formation_kept = True
        self._t = 0
        self._done = False
        return self._observe()

    def _observe(self) -> dict[str, np.ndarray]:
        """``o^P = (s^P, s^I)`` (8 values), ``o^I = s^I`` (4 values), as float32."""
        p, i = self._robots
        return {"prosocial": np.array(p + i, dtype=np.float32),
                "introspective": np.array(i, dtype=np.float32)}

    def step(self, actions: dict[str, int]) -> tuple[
            dict[str, np.ndarray], dict[str, float], dict[str, bool],
            dict[str, bool], dict[str, dict[str, Any]]]:
        """Applies one joint action; returns PettingZoo-style per-agent dicts."""
        if self._done:
            raise RuntimeError("the episode is over: call reset before step")
        increments = [_decode(int(actions[name])) for name in AGENTS]
        # One draw of (ε_x, ε_y, ε_θ, ε_v) per robot, robot by robot.
        noise = self._noise_rng.normal(0.0, NOISE_STD, size=(2, 4))
        self._robots = [robot_step(s, lin, ang, eps)  # eqs. 1-4
                        for s, (lin, ang), eps in zip(self._robots, increments, noise)]
        robots = self._robots

        # Reward terms (section V-A).
        distance_error = pair_error(robots[0], robots[1])
        r_int = -distance_error  # r_int = -| ||p^P - p^I|| - σ |
        r_goal = [goal(s) for s in robots]
        r_ap = [preference(lin, before)
                for (lin, _), before in zip(increments, self._previous_linear)]
        self._previous_linear = [lin for lin, _ in increments]
        if self.reward == "rp_alpha":  # r^P = r_goal^P + r_int + r_ap^P
            r_p = r_goal[0] + r_int + r_ap[0]
        elif self.reward == "rp_beta":  # r^P = r_int + r_ap^P
            r_p = r_int + r_ap[0]
        else:  # r^g = r_int + r_goal^P + r_goal^I + r_ap^P + r_ap^I
            r_p = r_int + r_goal[0] + r_goal[1] + r_ap[0] + r_ap[1]
        r_i = r_p if self.reward == "global" else r_goal[1] + r_ap[1]  # r^I = r_goal^I + r_ap^I

        # Termination (the object drops), truncation (the time limit), success (section V-C).
        self._t += 1
        t = self._t
        self._formation_kept &= distance_error <= SUCCESS_DISTANCE
        terminated = distance_error > BREAK_DISTANCE
        truncated = not terminated and t >= MAX_STEPS
        self._done = terminated or truncated
        info: dict[str, Any] = {"t": t, "r_int": r_int, "r_goal": r_goal, "r_ap": r_ap,
                                "distance_error": distance_error}
        if self._done:
            outcome = {"kept_formation": self._formation_kept,
                       "reached_target": all(reached_target(s) for s in robots),
                       "long_enough": t >= SUCCESS_MIN_STEPS,
                       "terminated": terminated, "dropped": terminated,
                       "touched_wall": False, "length": t}  # open ground: no wall
            outcome["success"] = (outcome["kept_formation"] and outcome["reached_target"]
                                  and outcome["long_enough"])
            info["outcome"] = outcome

        rewards = {"prosocial": r_p, "introspective": r_i}
        terminations = {name: terminated for name in AGENTS}
        truncations = {name: truncated for name in AGENTS}
        return self._observe(), rewards, terminations, truncations, {n: info for n in AGENTS}
