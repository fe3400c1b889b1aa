"""rosbag2 import: synthetic F1TENTH bags (stamp jitter, 2 % dropped scans) and the round trip
f1ope dataset -> rosbag2 (sqlite3, MCAP) -> import, with every estimator on both datasets."""
import json
import os

import h5py
import numpy as np
import pytest

from test_io_support import MAP, estimates, real_dataset, run_cli, run_module

from f1ope.io import export_rosbag2, import_rosbag2, ros_types
from f1ope.io.h5dataset import read_dataset
from f1ope.io.synthetic import write_synthetic_bag

TARGET = "pure_pursuit2_0.6_1.0_raceline2_0.3_0.5"


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_synthetic_bag_with_jitter_and_drops(tmp_path, storage):
    bag = str(tmp_path / "bag")
    w = write_synthetic_bag(bag, MAP, storage, steps=300, drop_fraction=0.02, jitter_s=0.002, latency_s=0.03)
    out = str(tmp_path / "out")
    p = run_module("rosbag2", bag, "--map", MAP, "--out", out)
    assert p.returncode == 0, p.stderr
    ds = read_dataset(os.path.join(out, "train.h5"))
    r, tr = ds["rows"], ds["trajectories"]
    n = len(r["trajectory_id"])
    assert n == 250 and tr["terminal"].tolist() == [0] and r["timeouts"][-1] == 1  # truncated at 250 steps
    # Timestamps: the command stamps, the latest pose / scan at or before each command.
    cmd = w["cmd_t"][:n]
    np.testing.assert_allclose(r["timestamps/action"], cmd, rtol=0, atol=1e-9)
    jp = np.searchsorted(w["pose_t"], cmd, side="right") - 1
    js = np.searchsorted(w["scan_t"], cmd, side="right") - 1
    np.testing.assert_allclose(r["timestamps/state"], w["pose_t"][jp], rtol=0, atol=1e-9)
    np.testing.assert_allclose(r["timestamps/scan"], w["scan_t"][js], rtol=0, atol=1e-9)
    np.testing.assert_allclose(r["timestamps/latency"], cmd - w["pose_t"][jp], rtol=0, atol=2e-9)
    assert (r["timestamps/latency"] >= 0).all() and (r["timestamps/latency"] <= 0.02 + 2 * 0.002).all()  # 50 Hz poses, jitter
    # Dropped scans between the first and the last scan used: each one counted once.
    grid = w["scan_all_t"]
    lo, hi = w["scan_t"][js[0]], w["scan_t"][js[-1]]
    missing = (~w["scan_kept"]) & (grid > lo) & (grid < hi)
    assert missing.sum() >= 3
    assert int(r["message_drops/scan"][1:].sum()) == int(missing.sum())
    assert int(r["message_drops/pose"].sum()) == 0 and int(r["message_drops/command"].sum()) == 0
    # Commands: absolute [steer, speed] as sent (float32 in the message), deltas = command - previous.
    np.testing.assert_array_equal(r["actions_absolute"][:, 0], w["steer"][:n].astype(np.float32))
    np.testing.assert_array_equal(r["observations/previous_action_speed"][1:], r["actions_absolute"][:-1, 1])
    assert r["observations/previous_action_steer"][0] == 0.0 and r["observations/previous_action_speed"][0] == 0.5
    np.testing.assert_allclose(r["actions"], r["actions_absolute"] - np.stack(
        [r["observations/previous_action_steer"], r["observations/previous_action_speed"]], 1), rtol=0, atol=0)
    # No log-prob topic: marked absent.
    assert ds["attrs"]["behaviour_log_probs"] == "absent" and np.isnan(r["log_probs"]).all()
    info = run_cli("dataset", "info", os.path.join(out, "train.h5"), "--no-agents").stdout
    assert "Nr. Transitions" in info and "250" in info


def test_pose_stamped_localisation_and_time_gaps(tmp_path):
    """geometry_msgs/PoseStamped as the localised pose (velocities from /odom); a 3 s pause in the
    commands starts a new episode (episodes.split: gap)."""
    bag = str(tmp_path / "bag")
    t = np.concatenate([50.13 + 0.05 * np.arange(40), 55.13 + 0.05 * np.arange(30)])
    w = write_synthetic_bag(bag, MAP, steps=70, cmd_times=t, pose_type=ros_types.POSE_STAMPED)
    ds = read_dataset(import_rosbag2([bag], None, MAP, str(tmp_path / "out"))["train"])
    r = ds["rows"]
    assert ds["trajectories"]["length"].tolist() == [40, 30]
    assert r["observations/previous_action_speed"][40] == 0.5  # the second episode starts afresh
    jp = np.searchsorted(w["pose_t"], t, side="right") - 1
    np.testing.assert_allclose(r["observations/poses_x"], w["x"][jp], rtol=0, atol=0)
    np.testing.assert_allclose(r["observations/theta"], np.mod(w["theta"][jp], 2 * np.pi), rtol=0, atol=1e-12)
    assert (r["observations/linear_vels_y"] == 0.01).all()  # from /odom, not the pose


def test_episodes_one_bag_each(tmp_path):
    bags = []
    for k in range(2):
        b = str(tmp_path / f"bag{k}")
        write_synthetic_bag(b, MAP, steps=60, seed=k)
        bags.append(b)
    cfg = tmp_path / "import.yaml"
    cfg.write_text("episodes:\n  split: bag\nagent:\n  name: my_ftg\n  role: eval\n")
    out = str(tmp_path / "out")
    res = import_rosbag2(bags, str(cfg), MAP, out)
    assert set(res) == {"eval"} and os.path.exists(os.path.join(out, "ground_truth.json"))
    ds = read_dataset(res["eval"])
    assert ds["trajectories"]["length"].tolist() == [60, 60]
    assert [a["name"] for a in ds["agents"]] == ["my_ftg"] and ds["agents"][0]["role"] == "eval"
    assert ds["trajectories"]["end_reason"].tolist() == [3, 3]  # the logs stop early: intervention


def _roundtrip(tmp_path, storage):
    """Both splits exported to one bag each, then imported together (one collection)."""
    src = real_dataset()
    bags = []
    for split in ("train", "eval"):
        bag = str(tmp_path / f"{split}_bag")
        p = run_module("export", os.path.join(src, f"{split}.h5"), "--format", "rosbag2", "--storage", storage,
                       "--out", bag)
        assert p.returncode == 0, p.stderr
        assert os.path.exists(os.path.join(bag, "metadata.yaml")) and os.path.exists(os.path.join(bag, "import.yaml"))
        bags.append(bag)
    p = run_module("rosbag2", *bags, "--config", os.path.join(bags[0], "import.yaml"), "--map", MAP,
                   "--out", str(tmp_path / "imp"))
    assert p.returncode == 0, p.stderr
    return src, {split: str(tmp_path / "imp" / f"{split}.h5") for split in ("train", "eval")}


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_roundtrip_arrays(tmp_path, storage):
    src, imp = _roundtrip(tmp_path, storage)
    for split in ("train", "eval"):
        a = read_dataset(os.path.join(src, f"{split}.h5"))
        b = read_dataset(imp[split])
        ra, rb = a["rows"], b["rows"]
        exact = ["observations/poses_x", "observations/poses_y", "observations/linear_vels_x",
                 "observations/linear_vels_y", "observations/ang_vels_z", "observations/previous_action_steer",
                 "observations/previous_action_speed", "observations/timestep", "observations/lidar", "actions",
                 "actions_absolute", "log_probs", "terminals", "timeouts", "trajectory_id", "agent_id",
                 "start_index", "rewards/lifetime", "rewards/checkpoint"]
        for k in exact:
            assert np.array_equal(ra[k], rb[k]), k
        for k in ("observations/theta", "observations/theta_sin", "observations/theta_cos", "rewards/progress",
                  "rewards/min_action"):
            np.testing.assert_allclose(rb[k], ra[k], rtol=0, atol=1e-12, err_msg=k)
        np.testing.assert_allclose(rb["timestamps/state"], ra["timestamps/state"], rtol=0, atol=1e-9)
        # Emission times survive where the emulated car emitted the commands in order.
        ta, tb = ra["timestamps/action"], rb["timestamps/action"]
        ordered = np.concatenate([[True], np.diff(ta) > 1e-8])
        np.testing.assert_allclose(tb[ordered], ta[ordered], rtol=0, atol=1e-8)
        for k in a["trajectories"]:
            assert np.array_equal(a["trajectories"][k], b["trajectories"][k]), k
        assert a["agents"] == b["agents"]
        # The final observation of every trajectory (when the original stores it).
        for k, v in a["final"].items():
            if k.endswith(("theta", "theta_sin", "theta_cos")):
                np.testing.assert_allclose(b["final"][k], v, rtol=0, atol=1e-12, err_msg=k)
            else:
                assert np.array_equal(b["final"][k], v), k
        assert b["attrs"]["map_hash"] == a["attrs"]["map_hash"] and b["attrs"]["world"] == a["attrs"]["world"]


IS_METHODS = ["is", "pdis", "wis", "pdwis-c", "pdwis-mean", "pdwis-zero", "phwis", "hphwis", "tpdwis"]


def _all_estimates(tmp_path, tag, train, eval_):
    """Every f1ope_cli estimate method on (train, eval); small models trained on `train`."""
    res = {}
    for m in IS_METHODS:
        for reward in ("progress", "min_action"):  # poses and commands
            f = str(tmp_path / f"{tag}_{m}_{reward}.json")
            run_cli("estimate", "--method", m, "--data", train, "--eval", eval_, "--all-eval", "--reward", reward,
                    "--map", MAP, "--out", f)
            res[(m, reward)] = estimates(f)
    dyn = str(tmp_path / f"{tag}_dm.bin")
    run_cli("train-dynamics", "--model", "dm-mse", "--data", train, "--out", dyn, "--steps", "30", "--hidden", "16,16",
            "--quiet")
    fqe = str(tmp_path / f"{tag}_fqe.bin")
    run_cli("train-fqe", "--variant", "l2", "--target", TARGET, "--reward", "progress", "--data", train, "--steps",
            "30", "--out", fqe, "--map", MAP, "--quiet")
    fqe_dd = str(tmp_path / f"{tag}_fqe_dd.bin")  # the DR methods take the FQE-DD model (Eq. 4.26)
    run_cli("train-fqe", "--variant", "dd", "--target", TARGET, "--reward", "progress", "--data", train, "--steps",
            "30", "--out", fqe_dd, "--map", MAP, "--quiet")
    runs = [("mb", ["--model", dyn, "--all-eval"]), ("simulation", ["--all-eval"]),
            ("fqe", ["--model", fqe, "--target", TARGET])]
    runs += [(m, ["--model", fqe_dd, "--target", TARGET, "--data", train]) for m in ("dr-is", "dr-pdis", "dr-wis",
                                                                                       "dr-tpdwis")]
    for m, extra in runs:
        f = str(tmp_path / f"{tag}_{m}.json")
        run_cli("estimate", "--method", m, "--eval", eval_, "--reward", "progress", "--map", MAP, "--out", f, *extra)
        res[(m, "progress")] = estimates(f)
    return res


def test_roundtrip_every_estimator_agrees(tmp_path):
    src, imp = _roundtrip(tmp_path, "mcap")
    a = _all_estimates(tmp_path, "orig", os.path.join(src, "train.h5"), os.path.join(src, "eval.h5"))
    b = _all_estimates(tmp_path, "back", imp["train"], imp["eval"])
    assert a.keys() == b.keys() and len(a) == 2 * len(IS_METHODS) + 7
    for k in a:
        assert a[k].keys() == b[k].keys(), k
        for agent, v in a[k].items():
            assert np.isfinite(v), (k, agent)
            assert b[k][agent] == pytest.approx(v, rel=1e-6, abs=1e-9), (k, agent)


def test_exported_bag_without_log_probs_imports_as_absent(tmp_path):
    """A set without behaviour log-probs: exported, re-imported as absent; MB/FQE/Simulation run,
    IS and DR refuse with the library's error."""
    import shutil
    from f1ope.io.h5dataset import SCHEMA_VERSION, write_dataset
    src = real_dataset()
    bags = []
    for split in ("train", "eval"):
        f = str(tmp_path / f"{split}.h5")
        shutil.copy(os.path.join(src, f"{split}.h5"), f)
        ds = read_dataset(f)
        ds["rows"]["log_probs"][:] = np.nan
        ds["attrs"]["behaviour_log_probs"] = "absent"
        write_dataset(f, ds)
        bag = str(tmp_path / f"{split}_bag")
        export_rosbag2(f, bag, "sqlite3")
        bags.append(bag)
    cfg = json.loads(open(os.path.join(bags[0], "import.yaml")).read())
    assert cfg["topics"]["behaviour"] is None and cfg["behaviour"]["log_probs"] == "absent"
    res = import_rosbag2(bags, os.path.join(bags[0], "import.yaml"), MAP, str(tmp_path / "imp"))
    for f in res.values():
        with h5py.File(f, "r") as h:
            assert h.attrs["behaviour_log_probs"] in ("absent", b"absent")
            assert ("log_probs" not in h) if SCHEMA_VERSION >= 2 else np.isnan(h["log_probs"][()]).all()
    p = run_cli("estimate", "--method", "simulation", "--eval", res["eval"], "--all-eval", "--reward", "lifetime",
                "--map", MAP)
    assert "pure_pursuit2" in p.stdout
    if SCHEMA_VERSION >= 2:  # the reader knows "no log-probs" (schema 2): IS refuses clearly
        p = run_cli("estimate", "--method", "tpdwis", "--data", res["train"], "--eval", res["eval"], "--all-eval",
                    "--reward", "lifetime", "--map", MAP, check=False)
        assert p.returncode != 0 and "log-probs" in p.stderr, p.stderr


def _have_agents() -> bool:
    try:
        from f1ope import Agent  # noqa: F401 - the compiled extension
        return True
    except Exception:  # noqa: BLE001
        return False


def test_log_probs_recomputed_from_the_agent_spec(tmp_path):
    """Recomputed from each episode's agent spec (the library's agents) they equal the logged ones
    to 1e-12, the tolerance between the library's sampler and its log_prob (most rows bit for
    bit); without the extension's agents the import stops with io.E1214 and writes nothing."""
    src = real_dataset()
    bag = str(tmp_path / "bag")
    export_rosbag2(os.path.join(src, "eval.h5"), bag, "mcap")
    cfg = json.loads(open(os.path.join(bag, "import.yaml")).read())
    cfg["behaviour"]["log_probs"] = "spec"
    cfg["agent"]["spec"] = "episode"
    (tmp_path / "spec.yaml").write_text(json.dumps(cfg))
    out = str(tmp_path / "imp")
    p = run_module("rosbag2", bag, "--config", str(tmp_path / "spec.yaml"), "--map", MAP, "--out", out)
    if not _have_agents():
        assert p.returncode == 3 and "[f1ope.io.E1214]" in p.stderr and not os.path.exists(out)
        pytest.skip("the f1ope extension (f1ope.Agent) is not built: checked the io.E1214 path only")
    assert p.returncode == 0, p.stderr
    a = read_dataset(os.path.join(src, "eval.h5"))["rows"]["log_probs"]
    b = read_dataset(os.path.join(out, "eval.h5"))["rows"]["log_probs"]
    np.testing.assert_allclose(b, a, rtol=0, atol=1e-12)
    assert (a == b).mean() > 0.5
    assert read_dataset(os.path.join(out, "eval.h5"))["attrs"]["behaviour_log_probs"].startswith("recomputed")
