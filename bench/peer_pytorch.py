#!/usr/bin/env python3
"""The PyTorch peer of `slicc bench`: the same SLiCC training loop (paper Algorithm 1, the
defaults of docs/task.md) written the way a competent PyTorch user would: batched tensors, a
preallocated replay buffer, one forward/backward per network per step, fused Adam where the
installed PyTorch has it, one thread. It prints one line, `steps_per_second: X`, after running
`--steps` environment steps past a warm-up.

Run it through `slicc bench --peer` (bench/run_peer.sh installs PyTorch into a venv first).
"""
import argparse
import math
import time

import numpy as np
import torch
from torch import nn

DT, V_MAX, SIGMA = 0.1, 0.22, 0.5
NOISE = (0.002, 0.002, 0.005, 0.002)
DV, DW = 0.02, 0.2
V_T, TH_T = 0.15, math.pi / 4
ZETA, MU_UP, MU_LO = 0.03, 0.05, 0.02
T_MAX, BREAK = 200, 0.2
GAMMA, BATCH, CAPACITY, LR, SYNC = 0.95, 64, 100_000, 2.5e-4, 2000
EPS_START, EPS_DECAY, EPS_MIN = 1.0, 0.99, 0.05  # epsilon of episode e: max(min, start decay^e)
N = 9
INCREMENTS = [(0.0, 0.0), (-2 * DV, 0.0), (-DV, 0.0), (DV, 0.0), (2 * DV, 0.0),
              (0.0, -2 * DW), (0.0, -DW), (0.0, DW), (0.0, 2 * DW)]


def wrap(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


class Transport:
    """Eqs. 1-4 for two robots, RP_alpha rewards, termination on a dropped object."""

    def __init__(self, rng):
        self.rng = rng

    def reset(self):
        j = self.rng.uniform(-0.05, 0.05, size=4)
        h = self.rng.uniform(-0.1, 0.1, size=2)
        self.s = np.array([[j[0], SIGMA / 2 + j[1], h[0], 0.0],
                           [j[2], -SIGMA / 2 + j[3], h[1], 0.0]])
        self.prev_v = [0.0, 0.0]
        self.t = 0
        return self.obs()

    def obs(self):
        return self.s.reshape(-1).astype(np.float32), self.s[1].astype(np.float32)

    def step(self, a_p, a_i):
        r_ap = []
        for k, a in enumerate((a_p, a_i)):
            av, aw = INCREMENTS[a]
            x, y, th, v = self.s[k]
            e = self.rng.normal(0.0, NOISE)
            self.s[k] = (x + v * math.cos(th) * DT + e[0], y + v * math.sin(th) * DT + e[1],
                         wrap(th + aw * DT + e[2]), min(max(v + av + e[3], -V_MAX), V_MAX))
            r_ap.append(MU_UP if abs(av - self.prev_v[k]) <= ZETA else -MU_LO)
            self.prev_v[k] = av
        d = math.hypot(self.s[0, 0] - self.s[1, 0], self.s[0, 1] - self.s[1, 1])
        r_int = -abs(d - SIGMA)
        goal = [-math.hypot(self.s[k, 3] - V_T, wrap(self.s[k, 2] - TH_T)) for k in (0, 1)]
        self.t += 1
        terminated = abs(d - SIGMA) > BREAK
        truncated = not terminated and self.t >= T_MAX
        return (goal[0] + r_int + r_ap[0], goal[1] + r_ap[1]), terminated, truncated


def mlp(n_in, n_out):
    return nn.Sequential(nn.Linear(n_in, 1024), nn.Tanh(), nn.Linear(1024, n_out))


def adam(params):
    try:
        return torch.optim.Adam(params, lr=LR, fused=True)
    except (RuntimeError, TypeError, ValueError):
        return torch.optim.Adam(params, lr=LR, foreach=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--warmup", type=int, default=500)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    torch.set_num_threads(1)
    torch.manual_seed(args.seed)
    rng = np.random.default_rng(args.seed)
    env = Transport(rng)
    q_p, q_i = mlp(8, N * N), mlp(4, N)
    t_p, t_i = mlp(8, N * N), mlp(4, N)
    t_p.load_state_dict(q_p.state_dict())
    t_i.load_state_dict(q_i.state_dict())
    opt_p, opt_i = adam(q_p.parameters()), adam(q_i.parameters())
    buf = {
        "op": torch.zeros(CAPACITY, 8), "oi": torch.zeros(CAPACITY, 4),
        "np": torch.zeros(CAPACITY, 8), "ni": torch.zeros(CAPACITY, 4),
        "ap": torch.zeros(CAPACITY, dtype=torch.long), "ai": torch.zeros(CAPACITY, dtype=torch.long),
        "rp": torch.zeros(CAPACITY), "ri": torch.zeros(CAPACITY), "done": torch.zeros(CAPACITY),
    }
    size = cursor = updates = episode = 0
    eps = EPS_START
    steps = 0
    start = None
    o_p, o_i = env.reset()
    while steps < args.warmup + args.steps:
        if steps == args.warmup:
            start = time.perf_counter()
        with torch.no_grad():  # eqs. 5-7
            qp = q_p(torch.from_numpy(o_p)).view(N, N)
            qi = q_i(torch.from_numpy(o_i))
            b = int(qi.argmax())
            e = qp.view(-1).max()
            a_p = int((qp[:, b] - e).abs().argmin())
        a_p = int(rng.integers(N)) if rng.random() < eps else a_p
        a_i = int(rng.integers(N)) if rng.random() < eps else b
        (r_p, r_i), term, trunc = env.step(a_p, a_i)
        n_p, n_i = env.obs()
        c = cursor
        buf["op"][c] = torch.from_numpy(o_p)
        buf["oi"][c] = torch.from_numpy(o_i)
        buf["np"][c] = torch.from_numpy(n_p)
        buf["ni"][c] = torch.from_numpy(n_i)
        buf["ap"][c], buf["ai"][c] = a_p, a_i
        buf["rp"][c], buf["ri"][c], buf["done"][c] = r_p, r_i, float(term)
        cursor = (cursor + 1) % CAPACITY
        size = min(size + 1, CAPACITY)
        if term or trunc:
            episode += 1
            eps = max(EPS_MIN, EPS_START * EPS_DECAY ** episode)
            o_p, o_i = env.reset()
        else:
            o_p, o_i = n_p, n_i
        steps += 1
        if size < BATCH:
            continue
        idx = torch.randint(size, (BATCH,))
        op, oi, np_, ni = buf["op"][idx], buf["oi"][idx], buf["np"][idx], buf["ni"][idx]
        ap_, ai_ = buf["ap"][idx], buf["ai"][idx]
        rp, ri, done = buf["rp"][idx], buf["ri"][idx], buf["done"][idx]
        with torch.no_grad():  # eqs. 10-12
            f_i = q_i(ni).argmax(1)
            next_p = t_p(np_).view(BATCH, N, N).gather(2, f_i.view(BATCH, 1, 1).expand(BATCH, N, 1)).squeeze(2).max(1).values
            next_i = t_i(ni).max(1).values
            y_p = rp + GAMMA * (1 - done) * next_p
            y_i = ri + GAMMA * (1 - done) * next_i
        loss_p = ((q_p(op).gather(1, (ap_ * N + ai_).view(-1, 1)).squeeze(1) - y_p) ** 2).mean()
        loss_i = ((q_i(oi).gather(1, ai_.view(-1, 1)).squeeze(1) - y_i) ** 2).mean()
        opt_p.zero_grad(set_to_none=True)
        loss_p.backward()
        opt_p.step()
        opt_i.zero_grad(set_to_none=True)
        loss_i.backward()
        opt_i.step()
        updates += 1
        if updates % SYNC == 0:
            t_p.load_state_dict(q_p.state_dict())
            t_i.load_state_dict(q_i.state_dict())
    elapsed = time.perf_counter() - start
    print(f"torch: {torch.__version__}")
    print(f"steps_per_second: {args.steps / elapsed:.1f}")


if __name__ == "__main__":
    main()
