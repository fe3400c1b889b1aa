"""f1ope.io.offline (numpy versions of the library's rewards, cone, preprocessing, map hash) against
the C++ library on the same input: a dataset built by f1ope_cli and `f1ope_cli map scan`."""
import json
import os

import numpy as np
import pytest

from test_io_support import MAP, real_dataset, run_cli

from f1ope.io import offline
from f1ope.io.h5dataset import ground_truth, read_dataset


@pytest.fixture(scope="module")
def data():
    return real_dataset()


def test_map_hash_equals_the_libraries(data):
    assert offline.load_map(MAP).hash == read_dataset(os.path.join(data, "eval.h5"))["attrs"]["map_hash"]


def test_rewards_equal_the_libraries(data):
    m = offline.load_map(MAP)
    proj = m.track.projection_track()
    for split in ("train", "eval"):
        ds = read_dataset(os.path.join(data, f"{split}.h5"))
        r, tr = ds["rows"], ds["trajectories"]
        for s, n in zip(tr["start"], tr["length"]):
            sl = slice(s, s + n)
            mine = offline.trajectory_rewards(proj, r["observations/poses_x"][sl], r["observations/poses_y"][sl],
                                              r["actions_absolute"][sl, 0], n - 1)
            for k in offline.REWARD_NAMES:
                np.testing.assert_allclose(mine[k], r["rewards/" + k][sl], rtol=0, atol=1e-12, err_msg=k)


def test_cone_matches_the_collections_terminations(data):
    # worlds/real.yaml uses the thesis cone; every cone stop (end reason 1) is the first flagged row.
    ds = read_dataset(os.path.join(data, "train.h5"))
    flags = offline.cone_terminated(ds["rows"]["observations/lidar"], "thesis")
    tr = ds["trajectories"]
    assert (tr["end_reason"] == 1).sum() > 0
    for s, n, e in zip(tr["start"], tr["length"], tr["end_reason"]):
        f = flags[s:s + n]
        assert (np.argmax(f) == n - 1) if e == 1 else not f.any()


def test_thesis_code_cone_rays():
    first, w = offline.cone_rays("thesis-code")
    assert first == 17 and len(w) == 19 and w[9] == 1.0 and abs(w[0] - np.cos(np.deg2rad(45))) < 1e-7
    scan = np.ones((2, 54), np.float32)
    scan[0, 36] = 0.0  # +45 deg: inside the thesis cone (rays 17..37), outside the code's (17..35)
    assert offline.cone_terminated(scan, "thesis").tolist() == [True, False]
    assert offline.cone_terminated(scan, "thesis-code").tolist() == [False, False]


def test_preprocessing_equals_map_scan(tmp_path):
    pose = "3.0,2.0,0.7"
    raw = run_cli("map", "scan", "--map", MAP, "--pose", pose).stdout.strip().splitlines()
    rows = [line.split(",") for line in raw if line and line[0].isdigit()]
    ranges = np.array([float(r[2]) for r in rows], np.float32)
    angles = np.array([float(r[1]) for r in rows])
    assert len(ranges) == 1080
    pre = run_cli("map", "scan", "--map", MAP, "--pose", pose, "--preprocess").stdout.strip().splitlines()
    rays = np.array([float(line.split(",")[-1]) for line in pre if line and line[0].isdigit()], np.float32)
    beams = offline.select_beams(float(angles[0]), float(angles[1] - angles[0]), 1080, offline.ray_angles_rad(),
                                 np.deg2rad(1.0))
    assert beams.tolist() == list(range(0, 1061, 20))
    np.testing.assert_allclose(offline.normalise_ranges(ranges[beams]), rays, rtol=0, atol=1e-6)


def test_ranges_for_rays_invert_the_preprocessing_exactly():
    rng = np.random.default_rng(1)
    # Rays as the preprocessing makes them (from float32 ranges) come back bit for bit.
    rays = offline.normalise_ranges(np.concatenate([rng.uniform(0, 12, 20000), [0.0, 10.0, 1e-7]]).astype(np.float32))
    r = offline.ranges_for_rays(rays)
    assert np.array_equal(offline.normalise_ranges(r), rays)
    assert np.abs(r - rays * 10).max() < 1e-5
    # Any other float32 ray comes back within float32 rounding.
    other = rng.random(20000).astype(np.float32)
    back = offline.normalise_ranges(offline.ranges_for_rays(other))
    assert np.abs(back - other).max() <= 2 * np.finfo(np.float32).eps
    assert np.array_equal(offline.normalise_ranges(np.float32([np.inf, -np.inf, np.nan, 12.0])),
                          np.float32([1.0, 0.0, 1.0, 1.0]))


def test_ground_truth_equals_the_cli(data, tmp_path):
    out = tmp_path / "gt.json"
    run_cli("ground-truth", "--data", os.path.join(data, "eval.h5"), "--out", str(out))
    cxx = json.loads(out.read_text())
    mine = ground_truth(read_dataset(os.path.join(data, "eval.h5")))
    for k in offline.REWARD_NAMES:
        assert set(mine[k]) == set(cxx[k])
        for a, v in cxx[k].items():
            assert mine[k][a]["n"] == v["n"]
            assert mine[k][a]["mean"] == pytest.approx(v["mean"], rel=1e-12, abs=1e-12)
            assert mine[k][a]["std"] == pytest.approx(v["std"], rel=1e-9, abs=1e-12)
