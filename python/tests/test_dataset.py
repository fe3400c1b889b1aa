"""f1ope.Dataset: columns are numpy views of the library's storage (no copy) and equal the file."""

from __future__ import annotations

import gc
from pathlib import Path

import h5py
import numpy as np
import pytest

import f1ope


@pytest.fixture(scope="module")
def train(data_dir: Path) -> f1ope.Dataset:
    return f1ope.Dataset.load(data_dir / "train.h5")


def _columns(ds: f1ope.Dataset) -> dict[str, np.ndarray]:
    cols = {f"obs/{k}": v for k, v in ds.observations.items()}
    cols.update({f"rewards/{k}": v for k, v in ds.rewards.items()})
    cols.update({"actions": ds.actions, "actions_absolute": ds.actions_absolute, "log_probs": ds.log_probs,
                 "terminals": ds.terminals, "timeouts": ds.timeouts, "poses": ds.poses,
                 "trajectory_id": ds.trajectory_id, "agent_id": ds.agent_id, "start_index": ds.start_index,
                 **{f"timestamps/{k}": v for k, v in ds.timestamps.items()}})
    return cols


def test_columns_are_views_not_copies(train: f1ope.Dataset) -> None:
    first, second = _columns(train), _columns(train)
    for name, a in first.items():
        b = second[name]
        assert not a.flags.owndata, name          # the memory belongs to the C++ dataset
        assert a.base is not None, name
        assert not a.flags.writeable, name        # the dataset is immutable
        assert a.__array_interface__["data"][0] == b.__array_interface__["data"][0], name  # same buffer
        assert np.shares_memory(a, b), name
        assert a.shape[0] == train.num_rows, name


def test_views_keep_the_dataset_alive(data_dir: Path) -> None:
    ds = f1ope.Dataset.load(data_dir / "train.h5")
    x = ds.observations["x"].copy()
    view = ds.observations["x"]
    del ds
    gc.collect()
    np.testing.assert_array_equal(view, x)


def test_columns_equal_the_hdf5_file(train: f1ope.Dataset, data_dir: Path) -> None:
    with h5py.File(data_dir / "train.h5", "r") as f:
        obs = train.observations
        np.testing.assert_array_equal(obs["scans"], f["observations/lidar"][...])
        np.testing.assert_array_equal(obs["x"], f["observations/poses_x"][...])
        np.testing.assert_array_equal(obs["prev_speed"], f["observations/previous_action_speed"][...])
        np.testing.assert_array_equal(obs["timestep"], f["observations/timestep"][...])
        np.testing.assert_array_equal(train.actions, f["actions"][...])
        np.testing.assert_array_equal(train.log_probs, f["log_probs"][...])
        np.testing.assert_array_equal(train.terminals, f["terminals"][...])
        np.testing.assert_array_equal(train.poses, f["true_pose"][...])
        for r in ["progress", "checkpoint", "lifetime", "min_action"]:
            np.testing.assert_array_equal(train.rewards[r], f[f"rewards/{r}"][...])
        names = [n.decode() if isinstance(n, bytes) else n for n in f["agents/name"][...]]
        assert [a["name"] for a in train.agents] == names
        np.testing.assert_array_equal(train.trajectories["start"], f["trajectories/start"][...])
        np.testing.assert_array_equal(train.trajectories["length"], f["trajectories/length"][...])


def test_dtypes_and_shapes(train: f1ope.Dataset) -> None:
    n = train.num_rows
    assert train.observations["scans"].dtype == np.float32 and train.observations["scans"].shape == (n, 54)
    assert train.actions.dtype == np.float64 and train.actions.shape == (n, 2)
    assert train.terminals.dtype == np.uint8
    assert train.trajectory_id.dtype == np.int32
    assert train.observations["scans"].flags.c_contiguous


def test_tables(train: f1ope.Dataset) -> None:
    t = train.trajectories
    assert len(t["start"]) == train.num_trajectories
    assert int(t["length"].sum()) == train.num_rows
    np.testing.assert_array_equal(t["start"][1:], np.cumsum(t["length"])[:-1])
    table = train.agent_table
    assert set(table.role) == {"train"}
    assert set(table.family) <= {"FTG", "PP"}
    assert train.agent_names("train") == list(table.name)
    # terminals mark exactly the last rows of terminal trajectories
    last = t["start"] + t["length"] - 1
    np.testing.assert_array_equal(train.terminals[last].astype(bool), t["terminal"])
    assert train.terminals.sum() == t["terminal"].sum()


def test_save_round_trip_is_byte_identical(train: f1ope.Dataset, data_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "copy.h5"
    train.save(out)
    assert out.read_bytes() == (data_dir / "train.h5").read_bytes()
