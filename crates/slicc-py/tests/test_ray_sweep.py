"""A sweep on a local Ray: every index a task, then the report."""

from __future__ import annotations

import pytest

from slicc import _core, ray_sweep

ray = pytest.importorskip("ray", reason="ray is an optional dependency (pip install ray)")


def test_a_sweep_runs_as_ray_tasks_and_ends_with_its_report(tmp_path, monkeypatch):
    repo = __import__("conftest").REPO
    monkeypatch.chdir(tmp_path)
    sweep = tmp_path / "sweep.toml"
    sweep.write_text(
        'out = "runs/tiny"\n'
        f'configs = ["{repo}/configs/paper/slicc-rp-alpha.toml", '
        f'"{repo}/configs/paper/centralized.toml"]\n'
        "seeds = [0, 1]\nepisodes = 3\n"
        'set = ["learn.hidden=16", "learn.batch_size=8", "learn.replay_capacity=1000"]\n'
    )
    ray.init(num_cpus=2, include_dashboard=False)
    try:
        report = ray_sweep.run_sweep(sweep)
        runs = _core.sweep_runs(str(sweep))
        assert len(runs) == 4
        for _, _, _, out in runs:
            assert (tmp_path / out / "weights.safetensors").is_file()
        text = report.read_text()
        assert "slicc-rp-alpha" in text and "centralized" in text
        # Every index again: each is found complete, nothing is trained twice.
        assert all(_core.sweep_run(str(sweep), i) == "already complete" for i, *_ in runs)
    finally:
        ray.shutdown()
