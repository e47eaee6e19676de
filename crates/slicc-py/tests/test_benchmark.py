"""The benchmark (``python -m slicc.benchmark``): rliable's statistics on hand-computed cases,
a small grid planned, run, skipped when finished and reported, one cell as a Slurm array
task runs it, and the marl-eval export's layout."""

from __future__ import annotations

import json

import numpy as np
import pytest

from slicc import _core, benchmark, benchmark_report as br


def test_iqm_and_optimality_gap_on_scores_worked_by_hand():
    # 8 scores: the middle half (cut 2 from each end) is 3, 4, 5, 6.
    scores = np.array([[1.0, 2.0, 3.0, 4.0], [5.0, 6.0, 7.0, 100.0]])
    assert br.iqm(scores) == pytest.approx(4.5)
    # Scores above 1 count as 1: the gap of [0.5, 1.5, 0.0, 1.0] is 1 - (0.5 + 1 + 0 + 1) / 4.
    assert br.optimality_gap(np.array([[0.5, 1.5], [0.0, 1.0]])) == pytest.approx(0.375)


def test_probability_of_improvement_counts_pairs_and_halves_ties_per_task():
    # Task 0: x = [1, 3] against y = [2, 2]: pairs (1>2 no, 1>2 no, 3>2, 3>2): 2 of 4.
    # Task 1: x = [5, 5] against y = [5, 4]: (tie, 5>4, tie, 5>4): (0.5 + 1 + 0.5 + 1) / 4.
    x = np.array([[1.0, 5.0], [3.0, 5.0]])
    y = np.array([[2.0, 5.0], [2.0, 4.0]])
    assert br.probability_of_improvement(x, y) == pytest.approx((0.5 + 0.75) / 2)
    assert br.probability_of_improvement(x, x) == pytest.approx(0.5)


def test_the_performance_profile_and_the_stratified_bootstrap():
    scores = np.array([[0.0, 0.5], [1.0, 0.25]])
    taus = np.array([-1.0, 0.0, 0.3, 0.9, 1.0])
    assert br.performance_profile(scores, taus).tolist() == [1.0, 0.75, 0.5, 0.25, 0.0]
    # Resampling within a task never mixes tasks: a constant task column stays constant, so
    # the mean of task 1 alone has a zero-width interval; the same seed, the same interval.
    s = np.array([[0.0, 2.0], [1.0, 2.0], [0.5, 2.0]])
    assert br.stratified_bootstrap(lambda a: a[:, 1].mean(), [s], 200) == (2.0, 2.0)
    lo, hi = br.stratified_bootstrap(lambda a: a[:, 0].mean(), [s], 500)
    assert 0.0 <= lo < 0.5 < hi <= 1.0
    assert br.stratified_bootstrap(lambda a: a[:, 0].mean(), [s], 500) == (lo, hi)
    assert br.ci95([1.0, 2.0, 3.0]) == pytest.approx(4.303 * 1.0 / np.sqrt(3))


def test_a_grid_is_planned_run_skipped_when_finished_and_reported(tmp_path):
    out = tmp_path / "bench"
    tasks = ["matrix-climbing", "mpe-speaker-listener"]
    grid = benchmark.plan(out, tasks, ["slicc", "qmix"], seeds=2, steps=300, eval_every=100, eval_episodes=3)
    listed = benchmark.cells(out)
    assert [(n, s) for _, n, s, _ in listed] == [
        (f"{t}__{lr}", seed) for t in tasks for lr in ("slicc", "qmix") for seed in (0, 1)
    ]
    # A Slurm array task runs one cell; the grid then runs the rest and skips it.
    assert benchmark.main(["run", str(out), "--index", "1"]) == 0
    assert _core.run_complete(str(listed[1][3]))
    assert benchmark.run(out, jobs=1) == []
    assert _core.sweep_run(str(grid), 1) == "already complete"
    for _, _, _, path in listed:
        evals = (path / "eval.csv").read_text().splitlines()
        steps = [int(line.split(",")[-1]) for line in evals[1:]]
        assert steps == [0, 100, 200, 300], path  # 25-step episodes: exact multiples
    # The same plan again changes nothing; another plan over these runs is refused.
    benchmark.plan(out, tasks, ["slicc", "qmix"], seeds=2, steps=300, eval_every=100, eval_episodes=3)
    with pytest.raises(ValueError, match="other settings"):
        benchmark.plan(out, tasks, ["slicc", "qmix"], seeds=2, steps=400, eval_every=100, eval_episodes=3)

    readme = br.write(out, resamples=50)
    text = readme.read_text()
    assert "## matrix-climbing" in text and "## mpe-speaker-listener" in text
    assert "IQM" in text and "slicc > qmix" in text
    rows = (out / "report" / "summary.csv").read_text().splitlines()
    assert len(rows) == 1 + 4  # 2 tasks x 2 learners
    # Every return a climbing evaluation can show is a sum of 2 x 25 payoffs.
    table = {(r["task"], r["learner"]): r for r in br.epymarl_table(br.load(out)[1])}
    climbing = table[("matrix-climbing", "slicc")]
    assert -1500.0 <= climbing["max_return"] <= 550.0
    assert climbing["max_return"] >= climbing["average_return"] - 1e-9

    data = json.loads((out / "report" / "marl-eval.json").read_text())
    run = data["matrix"]["matrix-climbing"]["qmix"]["seed_1"]
    assert [run[f"step_{k}"]["step_count"] for k in range(4)] == [0, 100, 200, 300]
    assert run["absolute_metrics"]["return"] == run["step_3"]["return"]
    assert set(data["mpe"]["mpe-speaker-listener"]) == {"slicc", "qmix"}


def test_learners_that_refuse_a_shape_are_left_out_of_its_cells(tmp_path):
    benchmark.plan(tmp_path, ["mpe-spread-3"], ["slicc", "bi-dqn", "nash-dqn"], seeds=1, steps=100)
    assert [n for _, n, _, _ in benchmark.cells(tmp_path)] == ["mpe-spread-3__slicc"]
    with pytest.raises(ValueError, match="the tasks are"):
        benchmark.plan(tmp_path, ["mpe-spread-4"], ["slicc"])
    with pytest.raises(ValueError, match="the learners are"):
        benchmark.plan(tmp_path, ["matrix-climbing"], ["sarsa"])


def test_the_rust_command_plans_the_same_runs_of_the_matrix_games(tmp_path, cli):
    import subprocess

    args = ["--seeds", "2", "--steps", "500", "--eval-every", "250", "--eval-episodes", "3"]
    subprocess.run(
        [cli, "experiment", "benchmark", "--out", str(tmp_path / "rust"), "--plan-only", "--learners", "slicc,qmix,bi-dqn", *args],
        check=True,
        capture_output=True,
    )
    tasks = ["matrix-climbing", "matrix-penalty-100"]
    benchmark.plan(tmp_path / "py", tasks, ["slicc", "qmix", "bi-dqn"], seeds=2, steps=500, eval_every=250, eval_episodes=3)
    rust = benchmark.cells(tmp_path / "rust")
    assert [(n, s) for _, n, s, _ in rust] == [(n, s) for _, n, s, _ in benchmark.cells(tmp_path / "py")]
    for _, name, _, _ in rust[::2]:
        ours = _core.resolve_config(str(tmp_path / "py" / "configs" / f"{name}.toml"), [])
        theirs = _core.resolve_config(str(tmp_path / "rust" / "configs" / f"{name}.toml"), [])
        assert ours == theirs, name


def test_planning_again_keeps_the_recorded_settings_and_one_spelling_per_learner(tmp_path):
    # The old spelling is an alias: cells and benchmark.json use the one spelling.
    benchmark.main(["plan", str(tmp_path), "--tasks", "matrix-climbing", "--learners", "slicc", "nash_dqn",
                    "--seeds", "1", "--steps", "100"])
    assert [n for _, n, _, _ in benchmark.cells(tmp_path)] == ["matrix-climbing__slicc", "matrix-climbing__nash-dqn"]
    # Planning (or running) again with one option changed keeps the others as recorded.
    benchmark.main(["plan", str(tmp_path), "--steps", "200"])
    saved = json.loads((tmp_path / "benchmark.json").read_text())
    assert (list(saved["tasks"]), saved["learners"], saved["seeds"], saved["steps"]) == (
        ["matrix-climbing"], ["slicc", "nash-dqn"], 1, 200)
    assert "steps = 200" in (tmp_path / "configs" / "matrix-climbing__nash-dqn.toml").read_text()


def test_bad_grid_options_are_one_line_errors_and_write_nothing(tmp_path, capsys):
    for args, says in [
        (["--steps", "0"], "--steps 0: give a whole number, 1 or more"),
        (["--seeds", "0"], "--seeds 0"),
        (["--eval-episodes", "0"], "--eval-episodes 0"),
        (["--tasks", "nope"], "task 'nope': the tasks are"),
        (["--learners", "sarsa"], "the learners are"),
    ]:
        assert benchmark.main(["plan", str(tmp_path / "g"), *args]) == 2
        err = capsys.readouterr().err
        assert err.startswith("error: ") and says in err and "Traceback" not in err, err
        assert not (tmp_path / "g").exists()
    afile = tmp_path / "afile"
    afile.write_text("")
    assert benchmark.main(["plan", str(afile)]) == 2
    assert "is a file" in capsys.readouterr().err
    assert benchmark.main(["report", str(tmp_path / "nodir")]) == 2
    assert "not a benchmark directory" in capsys.readouterr().err
    assert benchmark.main(["speed", "--tasks", "nope"]) == 2
    assert "task 'nope'" in capsys.readouterr().err


def _spawned_workers(parent: int) -> list[int]:
    import os

    found = []
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            stat = open(f"/proc/{pid}/stat").read()
            cmd = open(f"/proc/{pid}/cmdline", "rb").read()
        except OSError:
            continue
        if int(stat.rsplit(")", 1)[1].split()[1]) == parent and b"spawn_main" in cmd:
            found.append(int(pid))
    return found


def _alive(pid: int) -> bool:
    try:
        return open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


@pytest.mark.skipif(not __import__("os").path.isdir("/proc"), reason="reads /proc (Linux)")
def test_the_workers_stop_when_the_benchmark_is_killed(tmp_path):
    import signal
    import subprocess
    import sys
    import time

    # Cells long enough to be running when the parent is killed (a step budget of 10M).
    cmd = [sys.executable, "-m", "slicc.benchmark", "run", str(tmp_path), "--tasks", "matrix-climbing",
           "--learners", "slicc", "--seeds", "2", "--steps", "10000000", "--eval-every", "5000000", "--jobs", "2"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    workers: list[int] = []
    deadline = time.monotonic() + 120
    while len(workers) < 2 and time.monotonic() < deadline:
        time.sleep(0.2)
        workers = _spawned_workers(proc.pid)
    assert len(workers) == 2, "the pool's two workers did not start"
    # Wait until both cells are training (their run folders exist), then kill the parent as
    # SIGKILL would: no handler of its own runs.
    while len(list(tmp_path.glob("runs/*/seed*/config.toml"))) < 2 and time.monotonic() < deadline:
        time.sleep(0.2)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    deadline = time.monotonic() + 60
    while any(map(_alive, workers)) and time.monotonic() < deadline:
        time.sleep(0.2)
    left = [w for w in workers if _alive(w)]
    for w in left:
        __import__("os").kill(w, signal.SIGKILL)
    assert not left, f"workers {left} outlived their benchmark (they waited for cells forever)"
