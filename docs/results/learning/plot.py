#!/usr/bin/env python3
"""Figures and the table of docs/learning.md from a study directory.

    python3 docs/results/learning/plot.py STUDY OUT VARIANT...

STUDY holds one directory per variant, each holding one run directory per seed (`s0`, `s1`,
...) written by `slicc train`, each with `eval500.json` (`slicc eval --run R --episodes 500
--json`), e.g. runs/study/default/s10/eval500.json is seed 10 of the variant `default`. A
variant given as NAME=LABEL is shown as LABEL. Writes OUT/table.md, OUT/greedy-success.png,
OUT/greedy-success-one-seed.png, OUT/failures.png and OUT/td-loss.png (OUT/episode.png and
OUT/saturation.png are inside.py's). Needs numpy and matplotlib.
"""
import csv
import json
import re
import sys
from pathlib import Path

USAGE = "usage: python3 docs/results/learning/plot.py STUDY OUT VARIANT[=LABEL]..."
LAYOUT = "STUDY/VARIANT/s<seed>/ (e.g. runs/study/default/s10/), each run with metrics.csv, eval.csv and eval500.json"
METRICS = ["success", "kept_formation", "reached_target", "terminated", "td_loss_p", "td_loss_i"]


def fail(message):
    """Stops with a message instead of a traceback."""
    sys.exit(f"plot.py: {message}")


try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: E402
    import numpy as np  # noqa: E402
except ImportError as e:
    fail(f"{e}: plot.py needs numpy and matplotlib (pip install numpy matplotlib)")


def rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def rolling(x, w=100):
    x = np.asarray(x, dtype=float)
    c = np.cumsum(np.insert(x, 0, 0.0))
    out = np.empty_like(x)
    for i in range(len(x)):
        lo = max(0, i + 1 - w)
        out[i] = (c[i + 1] - c[lo]) / (i + 1 - lo)
    return out


def is_seed_dir(p):
    return p.is_dir() and re.fullmatch(r"s[0-9]+", p.name) is not None


def runs_of(study, name):
    # Finished runs only: those with their 500-episode evaluation.
    return sorted(
        (p for p in (study / name).iterdir() if is_seed_dir(p) and (p / "eval500.json").exists()),
        key=lambda p: int(p.name[1:]),
    )


def header(path):
    with open(path) as f:
        return next(csv.reader(f), [])


def check(study, variants):
    """Fails with what was expected, and where, unless every variant has a finished run."""
    if not study.is_dir():
        fail(f"{study}: no such directory; expected the study's runs as {LAYOUT}")
    present = sorted(p.name for p in study.iterdir() if p.is_dir())
    for name, _ in variants:
        d = study / name
        if not d.is_dir():
            hint = ""
            if any(is_seed_dir(study / p) for p in present):
                hint = f" ({study} holds seed directories itself: move them into {study / name}/)"
            fail(
                f"{d}: no such directory (variant `{name}`); expected {LAYOUT}. "
                f"Directories in {study}: {', '.join(present) or 'none'}{hint}"
            )
        seeds = sorted(p.name for p in d.iterdir() if is_seed_dir(p))
        if not seeds:
            others = sorted(p.name for p in d.iterdir())
            hint = ""
            if (d / "metrics.csv").exists():
                hint = f" ({d} is a run itself: name it {study / 'VARIANT' / 's<seed>'} and pass VARIANT)"
            fail(
                f"{d}: no run directories named s<seed> (s0, s10, ...); expected {LAYOUT}. "
                f"Found: {', '.join(others) or 'nothing'}{hint}"
            )
        runs = runs_of(study, name)
        if not runs:
            fail(
                f"{d}: none of its runs ({', '.join(seeds)}) has eval500.json; write it with "
                f"slicc eval --run {d / seeds[0]} --episodes 500 --json > {d / seeds[0] / 'eval500.json'}"
            )
        for r in runs:
            try:
                json.loads((r / "eval500.json").read_text())["success_ratio"]
            except (ValueError, KeyError, TypeError):
                fail(f"{r / 'eval500.json'}: not the JSON of `slicc eval --json` (no success_ratio)")
            for f, columns in [("metrics.csv", METRICS), ("eval.csv", ["episode", "success_ratio"])]:
                if not (r / f).is_file():
                    fail(f"{r / f}: missing; expected a run directory written by `slicc train`")
                missing = [c for c in columns if c not in header(r / f)]
                if missing:
                    fail(f"{r / f}: no column {', '.join(missing)}; expected a run of the transport task by `slicc train`")
                if not rows(r / f):
                    fail(f"{r / f}: no rows yet; expected a finished run")
            if rows(r / "metrics.csv")[0]["success"] == "":
                fail(f"{r / 'metrics.csv'}: no success column values; expected a run of the transport task")


def main():
    if len(sys.argv) < 4:
        fail(f"{USAGE}\nSTUDY holds {LAYOUT}")
    study, out = Path(sys.argv[1]), Path(sys.argv[2])
    variants = [v.split("=", 1) if "=" in v else (v, v) for v in sys.argv[3:]]
    check(study, variants)
    out.mkdir(parents=True, exist_ok=True)

    # Table: greedy success of the final weights, training success over the last 200 episodes.
    table = ["| variant | seeds | greedy success (500 episodes), per seed | mean | min | training success, last 200 |", "|---|---|---|---|---|---|"]
    for name, label in variants:
        greedy, train = [], []
        for r in runs_of(study, name):
            e = r / "eval500.json"
            if not e.exists():
                continue
            greedy.append(json.load(open(e))["success_ratio"])
            m = rows(r / "metrics.csv")
            train.append(np.mean([float(x["success"]) for x in m[-200:]]))
        if greedy:
            table.append(
                f"| {label} | {len(greedy)} | {', '.join(f'{g:.2f}' for g in greedy)} | "
                f"{np.mean(greedy):.3f} | {min(greedy):.2f} | {np.mean(train):.3f} |"
            )
    (out / "table.md").write_text("\n".join(table) + "\n")
    print("\n".join(table))

    # Greedy success during training (eval.csv: 20 episodes every 50), mean over seeds.
    fig, ax = plt.subplots(figsize=(8, 4.2))
    for name, label in variants:
        curves = []
        for r in runs_of(study, name):
            ev = rows(r / "eval.csv")
            curves.append([float(x["success_ratio"]) for x in ev])
            ep = [int(x["episode"]) for x in ev]
        n = min(len(c) for c in curves)
        mean = np.mean([c[:n] for c in curves], axis=0)
        ax.plot(ep[:n], mean, label=f"{label} ({len(curves)} seeds)")
    ax.set_xlabel("training episode")
    ax.set_ylabel("greedy success (20 episodes), mean over seeds")
    ax.set_ylim(0, 1)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "greedy-success.png", dpi=110)

    # One seed's greedy success, every evaluation: how much the final weights can swing.
    fig, ax = plt.subplots(figsize=(8, 3.6))
    for name, label in variants:
        rs = runs_of(study, name)
        if not rs:
            continue
        ev = rows(rs[0] / "eval.csv")
        ax.plot([int(x["episode"]) for x in ev], [float(x["success_ratio"]) for x in ev], label=f"{label}, {rs[0].name}", lw=1)
    ax.set_xlabel("training episode")
    ax.set_ylabel("greedy success (20 episodes)")
    ax.set_ylim(0, 1)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "greedy-success-one-seed.png", dpi=110)

    # Which success condition fails, over training (100-episode windows, mean over seeds).
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6), sharey=True)
    conds = [("kept_formation", "formation left ±0.1 m"), ("reached_target", "not at (v*, θ*) at the end"), ("terminated", "object dropped")]
    for ax, (col, title) in zip(axes, conds):
        for name, label in variants:
            curves = []
            for r in runs_of(study, name):
                m = rows(r / "metrics.csv")
                v = [float(x[col]) for x in m]
                curves.append(rolling(v if col == "terminated" else [1 - a for a in v]))
            n = min(len(c) for c in curves)
            ax.plot(np.arange(1, n + 1), np.mean([c[:n] for c in curves], axis=0), label=label)
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("training episode")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("share of training episodes")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "failures.png", dpi=110)

    # TD losses over training.
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.4))
    for ax, col in zip(axes, ["td_loss_p", "td_loss_i"]):
        for name, label in variants:
            rs = runs_of(study, name)
            m = rows(rs[0] / "metrics.csv")
            v = [float(x[col]) if x[col] not in ("", "NaN", "nan") else np.nan for x in m]
            ax.semilogy(np.arange(1, len(v) + 1), rolling(np.nan_to_num(v)), label=label, lw=1)
        ax.set_title(f"{col} ({rs[0].name}, 100-episode mean)", fontsize=10)
        ax.set_xlabel("training episode")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "td-loss.png", dpi=110)


if __name__ == "__main__":
    main()
