"""Thesis zarr import on a synthetic archive in exactly the thesis layout ((N, 1, 54) scans,
(N, 1, 2) log-probs [speed, steer]): 40/15 agents after the registration's removals, f1ope's
log-prob order, and TPDWIS running on the result."""
import json
import os

import numpy as np
import pytest
import zarr

from test_io_support import MAP, estimates, run_cli, run_module

from f1ope.io.h5dataset import read_dataset
from f1ope.io.synthetic import write_thesis_zarr
from f1ope.io.zarr_import import BAD_AGENTS, BAD_TRAJECTORIES, EVAL_AGENTS


@pytest.fixture(scope="module")
def imported(tmp_path_factory):
    d = tmp_path_factory.mktemp("zarr")
    arch = str(d / "f110-real-stoch-v2.zip")
    expect = write_thesis_zarr(arch, MAP)
    out = str(d / "out")
    p = run_module("zarr", arch, "--out", out)
    assert p.returncode == 0, p.stderr
    return arch, out, expect


def test_archive_has_the_thesis_layout(imported):
    arch, _, expect = imported
    root = zarr.open_group(zarr.ZipStore(arch, mode="r"), mode="r")
    n = expect["rows"]
    assert root["observations/lidar_occupancy"].shape == (n, 1, 54)
    assert root["log_prob"].shape == (n, 1, 2)
    assert root["actions"].dtype == np.float32 and root["compute_termination"].dtype == bool
    assert "Blosc" in repr(root["actions"].compressor)
    assert n > max(BAD_TRAJECTORIES)


def test_registration_split_and_removals(imported):
    _, out, expect = imported
    train, ev = read_dataset(os.path.join(out, "train.h5")), read_dataset(os.path.join(out, "eval.h5"))
    names_t = [a["name"] for a in train["agents"] if a["role"] == "train"]
    names_e = [a["name"] for a in ev["agents"] if a["role"] == "eval"]
    assert len(set(train["agents"][a]["name"] for a in train["trajectories"]["agent_id"])) == 40
    assert len(set(ev["agents"][a]["name"] for a in ev["trajectories"]["agent_id"])) == 15
    assert sorted(names_e) == sorted(EVAL_AGENTS) and sorted(names_t) == sorted(expect["train_agents"])
    assert not set(BAD_AGENTS) & set(names_t + names_e)
    assert len(train["trajectories"]["start"]) == expect["trajectories"]["train"]
    assert len(ev["trajectories"]["start"]) == expect["trajectories"]["eval"]
    raw_rows = np.concatenate([train["rows"]["raw_row"], ev["rows"]["raw_row"]])
    assert not set(BAD_TRAJECTORIES) & set(raw_rows.tolist())  # every bad trajectory is gone
    rep = json.loads(train["attrs"]["import_report"])
    assert rep["removed_bad_trajectories"] == 9
    # Cuts: trajectories end at the archive's first compute_termination row or at 250 steps.
    tr = train["trajectories"]
    assert tr["length"].max() == 250 and ((tr["length"] == 250) == (tr["terminal"] == 0)).all()
    term = sum(int(d["trajectories"]["terminal"].sum()) for d in (train, ev))
    assert term == expect["cone"] + expect["stop"]
    assert (tr["end_reason"][tr["terminal"] == 1] != 0).all()


def test_log_probs_in_f1opes_order(imported):
    arch, out, _ = imported
    root = zarr.open_group(zarr.ZipStore(arch, mode="r"), mode="r")
    lp = root["log_prob"][...]
    ds = read_dataset(os.path.join(out, "eval.h5"))
    rows = ds["rows"]["raw_row"]
    np.testing.assert_array_equal(ds["rows"]["log_probs"][:, 0], lp[rows, 0, 1].astype(np.float64))  # steer
    np.testing.assert_array_equal(ds["rows"]["log_probs"][:, 1], lp[rows, 0, 0].astype(np.float64))  # speed
    np.testing.assert_array_equal(ds["rows"]["observations/lidar"], root["observations/lidar_occupancy"][...][rows, 0])
    np.testing.assert_array_equal(ds["rows"]["rewards/lifetime"],
                                  root["new_rewards/reward_lifetime.json"][...][rows])


def test_tpdwis_runs_on_the_import(imported, tmp_path):
    _, out, _ = imported
    f = str(tmp_path / "tpdwis.json")
    run_cli("estimate", "--method", "tpdwis", "--data", os.path.join(out, "train.h5"), "--eval",
            os.path.join(out, "eval.h5"), "--all-eval", "--reward", "lifetime", "--map", MAP, "--out", f)
    est = estimates(f)
    assert sorted(est) == sorted(EVAL_AGENTS)
    assert all(np.isfinite(v) for v in est.values())
    info = run_cli("dataset", "info", os.path.join(out, "train.h5"), os.path.join(out, "eval.h5"), "--no-agents").stdout
    assert "Nr. Agents                     40             15             55" in info


def test_directory_archive_flat_variant_and_bad_archive(tmp_path):
    """A directory archive of the older writer's shapes ((N, 2) log-probs, separate previous
    actions, (N, 54) scans) imports the same way; without compute_termination it is refused."""
    arch = str(tmp_path / "dir.zarr")
    expect = write_thesis_zarr(arch, MAP, per_agent=1, flat=True)
    ok = str(tmp_path / "ok")
    p = run_module("zarr", arch, "--out", ok)
    assert p.returncode == 0, p.stderr
    ev = read_dataset(os.path.join(ok, "eval.h5"))
    assert len(ev["trajectories"]["start"]) == expect["trajectories"]["eval"]
    root = zarr.open_group(arch, mode="r")
    np.testing.assert_array_equal(ev["rows"]["log_probs"][:, 0], root["log_prob"][...][ev["rows"]["raw_row"], 1])
    np.testing.assert_array_equal(ev["rows"]["observations/previous_action_speed"],
                                  root["observations/previous_action_speed"][...][ev["rows"]["raw_row"]])
    root = zarr.open_group(arch, mode="a")
    del root["compute_termination"]
    out = str(tmp_path / "out")
    p = run_module("zarr", arch, "--out", out)
    assert p.returncode == 3 and "[f1ope.io.E1211]" in p.stderr and "compute_termination" in p.stderr
    assert not os.path.exists(out)


def test_rewards_recomputed_on_a_map(tmp_path):
    arch = str(tmp_path / "a.zarr")
    write_thesis_zarr(arch, MAP, per_agent=1)
    out = str(tmp_path / "out")
    p = run_module("zarr", arch, "--out", out, "--map", MAP)
    assert p.returncode == 0, p.stderr
    ds = read_dataset(os.path.join(out, "eval.h5"))
    from f1ope.io import offline
    assert ds["attrs"]["map_hash"] == offline.load_map(MAP).hash
    r, tr = ds["rows"], ds["trajectories"]
    proj = offline.load_map(MAP).track.projection_track()
    for s, n in zip(tr["start"], tr["length"]):
        want = offline.trajectory_rewards(proj, r["observations/poses_x"][s:s + n], r["observations/poses_y"][s:s + n],
                                          r["actions_absolute"][s:s + n, 0], n - 1)
        for k, v in want.items():
            np.testing.assert_array_equal(r["rewards/" + k][s:s + n], v)
        assert r["rewards/lifetime"][s + n - 1] == 0.0 and (r["rewards/lifetime"][s:s + n - 1] == 1.0).all()
