"""Minari export: minari.load_dataset reads it, one episode per trajectory with terminations,
truncations and the final observation, and its discounted returns equal f1ope's ground truth."""
import json
import os

import numpy as np
import pytest

from test_io_support import real_dataset, run_cli, run_module

from f1ope.io.h5dataset import read_dataset


@pytest.mark.parametrize("reward", ["progress", "checkpoint"])
def test_minari_export_loads_and_returns_equal_f1opes(tmp_path, monkeypatch, reward):
    src = os.path.join(real_dataset(), "eval.h5")
    root = str(tmp_path / "minari")
    p = run_module("export", src, "--format", "minari", "--out", root, "--reward", reward, "--id", "f1ope/eval-v0")
    assert p.returncode == 0, p.stderr
    monkeypatch.setenv("MINARI_DATASETS_PATH", root)
    import minari
    d = minari.load_dataset("f1ope/eval-v0")
    ds = read_dataset(src)
    tr = ds["trajectories"]
    assert d.total_episodes == len(tr["start"]) and d.total_steps == int(tr["length"].sum())
    gt_file = tmp_path / "gt.json"
    run_cli("ground-truth", "--data", src, "--out", str(gt_file))
    gt = json.loads(gt_file.read_text())[reward]
    per_agent = {}
    for e, ep in enumerate(d.iterate_episodes()):
        n = int(tr["length"][e])
        assert len(ep.rewards) == n and ep.observations["state"].shape == (n + 1, 9)
        assert ep.observations["lidar"].shape == (n + 1, 54)
        assert bool(ep.terminations[-1]) == bool(tr["terminal"][e]) and bool(ep.truncations[-1]) != bool(tr["terminal"][e])
        assert not ep.terminations[:-1].any() and not ep.truncations[:-1].any()
        s = int(tr["start"][e])
        np.testing.assert_array_equal(ep.actions, ds["rows"]["actions"][s:s + n])
        ret = float(np.sum(np.asarray(ep.rewards) * 0.99 ** np.arange(n)))
        per_agent.setdefault(ds["agents"][int(tr["agent_id"][e])]["name"], []).append(ret)
    assert set(per_agent) == set(gt)
    for a, v in gt.items():
        assert np.mean(per_agent[a]) == pytest.approx(v["mean"], rel=1e-12, abs=1e-12)
        assert np.std(per_agent[a]) == pytest.approx(v["std"], rel=1e-9, abs=1e-12)


def test_minari_export_refuses_an_existing_id(tmp_path):
    src = os.path.join(real_dataset(), "eval.h5")
    root = str(tmp_path / "minari")
    assert run_module("export", src, "--format", "minari", "--out", root).returncode == 0
    p = run_module("export", src, "--format", "minari", "--out", root)
    assert p.returncode == 3 and "[f1ope.io.E1221]" in p.stderr
