#!/usr/bin/env python3
"""What the trained networks do: one greedy episode per run, and P's hidden units on it.

    python3 docs/results/learning/inside.py OUT LABEL=RUN ...

Each RUN is a run directory holding weights.safetensors and episode.csv, the trajectory of one
greedy episode (`slicc eval --run RUN --episodes 1 --trajectory RUN/episode.csv`). Writes
OUT/episode.png (speeds, headings and the distance error along the episode) and
OUT/saturation.png (how P's 1024 tanh units sit on the episode's observations, trained and at
initialisation). Needs numpy and matplotlib.
"""
import csv
import json
import struct
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def safetensors(path):
    """The F32 tensors of a safetensors file, by name."""
    raw = Path(path).read_bytes()
    (n,) = struct.unpack("<Q", raw[:8])
    header = json.loads(raw[8 : 8 + n])
    out = {}
    for name, info in header.items():
        if name == "__metadata__":
            continue
        a, b = info["data_offsets"]
        out[name] = np.frombuffer(raw[8 + n + a : 8 + n + b], dtype="<f4").reshape(info["shape"])
    return out


def main():
    if len(sys.argv) < 3 or any("=" not in a for a in sys.argv[2:]):
        sys.exit("usage: python3 docs/results/learning/inside.py OUT LABEL=RUN...")
    out = Path(sys.argv[1])
    runs = [a.split("=", 1) for a in sys.argv[2:]]
    for _, run in runs:
        for f in ["weights.safetensors", "episode.csv"]:
            if not (Path(run) / f).is_file():
                hint = f"slicc eval --run {run} --episodes 1 --trajectory {Path(run) / 'episode.csv'}" if f == "episode.csv" else "a run written by `slicc train`"
                sys.exit(f"inside.py: {Path(run) / f}: missing; expected {hint}")
    out.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(len(runs), 3, figsize=(13, 2.8 * len(runs)), squeeze=False)
    sat = []
    for row, (label, run) in enumerate(runs):
        steps = list(csv.DictReader(open(Path(run) / "episode.csv")))
        t = [float(s["time"]) for s in steps]
        col = lambda k: [float(s[k]) for s in steps]  # noqa: E731
        ax = axes[row][0]
        ax.plot(t, col("v_p"), label="v of P")
        ax.plot(t, col("v_i"), label="v of I")
        ax.axhspan(0.12, 0.18, color="green", alpha=0.1, label="v* ± 0.03")
        ax.set_ylabel(f"{label}\nm/s", fontsize=8)
        ax.legend(fontsize=7)
        ax = axes[row][1]
        ax.plot(t, col("theta_p"), label="θ of P")
        ax.plot(t, col("theta_i"), label="θ of I")
        ax.axhspan(np.pi / 4 - 0.1, np.pi / 4 + 0.1, color="green", alpha=0.1, label="θ* ± 0.1")
        ax.set_ylabel("rad", fontsize=8)
        ax.legend(fontsize=7)
        ax = axes[row][2]
        ax.plot(t, col("distance_error"), color="black")
        ax.axhspan(-0.1, 0.1, color="green", alpha=0.1, label="success ±0.1 m")
        ax.set_ylabel("distance error (m)", fontsize=8)
        ax.legend(fontsize=7)
        # P's hidden layer on the episode's observations o^P = (s^P, s^I).
        w = safetensors(Path(run) / "weights.safetensors")
        obs = np.array([[float(s[k]) for k in ["x_p", "y_p", "theta_p", "v_p", "x_i", "y_i", "theta_i", "v_i"]] for s in steps])
        if "P.input_scale" in w:
            obs = obs * w["P.input_scale"]
        pre = obs @ w["P.fc1.weight"].T + w["P.fc1.bias"]
        sat.append((label, np.abs(np.tanh(pre)).ravel()))
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    fig.tight_layout()
    fig.savefig(out / "episode.png", dpi=100)

    # At initialisation, the same observations through freshly drawn first layers (the two
    # initialisations' distributions; not the runs' own draws).
    rng = np.random.default_rng(0)
    obs0 = obs
    glorot = np.sqrt(6 / (8 + 1024))
    inits = {
        "Glorot at init (±0.076, zero biases)": (rng.uniform(-glorot, glorot, (1024, 8)), np.zeros(1024)),
        "PyTorch at init (±0.354, biases too)": (rng.uniform(-1 / np.sqrt(8), 1 / np.sqrt(8), (1024, 8)), rng.uniform(-1 / np.sqrt(8), 1 / np.sqrt(8), 1024)),
    }
    fig, ax = plt.subplots(figsize=(8, 3.6))
    bins = np.linspace(0, 1, 41)
    for label, (w1, b1) in inits.items():
        ax.hist(np.abs(np.tanh(obs0 @ w1.T + b1)).ravel(), bins=bins, histtype="step", density=True, ls="--", label=label)
    for label, a in sat:
        ax.hist(a, bins=bins, histtype="step", density=True, label=f"{label}, trained")
    ax.set_xlabel("|tanh| of P's hidden units over one greedy episode's observations")
    ax.set_ylabel("density")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "saturation.png", dpi=110)


if __name__ == "__main__":
    main()
