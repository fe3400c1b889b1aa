"""f1ope.Map and f1ope.World: scans, renders and batched steps equal the CLI / library rules."""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np
import pytest

import f1ope
from f1ope.worlds import World, absolute_command, cone_terminated

from conftest import MAP, REAL_WORLD, REPO, run_cli


@pytest.fixture(scope="module")
def track() -> f1ope.Map:
    return f1ope.Map.load(MAP)


def test_map_tables(track: f1ope.Map) -> None:
    starts = track.start_points()
    assert starts.shape == (10, 3)
    p = track.progress(starts[:, :2])
    np.testing.assert_allclose(p, np.arange(10) / 10, atol=1e-9)
    assert "raceline2" in track.raceline_names
    r = track.raceline("raceline2")
    assert r["x"].shape == r["y"].shape == r["v"].shape
    assert track.occupancy.shape == (track.geometry["height"], track.geometry["width"])
    assert len(track.hash) == 16


def test_scan_equals_the_cli_map_scan(track: f1ope.Map, cli: Path) -> None:
    out = run_cli(cli, "map", "scan", "--map", MAP, "--start", "3")
    rows = [r for r in csv.reader(io.StringIO(out)) if r and r[0].lstrip("-").replace(".", "").isdigit()]
    cli_ranges = np.array([float(r[-1]) for r in rows], dtype=np.float32)
    ranges = track.scan(track.start_points()[3])
    assert ranges.shape == (1, 1080)
    np.testing.assert_allclose(ranges[0], cli_ranges, rtol=1e-6, atol=1e-6)
    pre = track.scan(track.start_points()[3], preprocess=True)
    assert pre.shape == (1, 54) and np.all((pre >= 0) & (pre <= 1))


def test_render_is_an_rgb_image(track: f1ope.Map) -> None:
    img = track.render(scale=1)
    assert img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] == 3
    assert img.shape[0] > 0 and img.shape[1] > 0
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 3  # walls, free space, racelines


def _drive(n_cars: int, threads: int, track: f1ope.Map) -> tuple[np.ndarray, np.ndarray]:
    f1ope.set_num_threads(threads)
    world = World(REAL_WORLD, track, n_cars)
    agent = f1ope.Agent(f1ope.agents.thesis_eval_agent_names()[0], map=track)
    obs = world.reset(np.repeat(track.start_points()[:1], n_cars, axis=0), 0.0, np.arange(n_cars))
    xs = []
    for t in range(30):
        delta = agent.mean(obs)
        cmd = absolute_command(np.stack([obs["prev_steer"], obs["prev_speed"]], 1), delta)
        obs, info = world.step(cmd)
        xs.append(info["true_pose"].copy())
    return np.stack(xs), obs["scans"]


def test_world_batch_is_independent_of_threads(track: f1ope.Map) -> None:
    n = f1ope.get_num_threads()
    try:
        a, sa = _drive(4, 1, track)
        b, sb = _drive(4, 2, track)
    finally:
        f1ope.set_num_threads(n)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(sa, sb)
    assert not np.array_equal(a[:, 0], a[:, 1])  # different seeds: different noise in `real`
    assert np.linalg.norm(a[-1, 0, :2] - a[0, 0, :2]) > 0.5  # the cars moved


def test_absolute_command_and_cone() -> None:
    out = absolute_command([[0.1, 4.9], [0.0, 0.6], [0.0, 6.9]], [[0.05, 0.3], [0.1, -0.3], [0.0, 0.3]])
    np.testing.assert_allclose(out, [[0.15, 5.2], [0.1, 0.5], [0.0, 7.0]])  # speed clipped to [0.5, 7]
    free = np.ones((1, 54), dtype=np.float32)
    wall = free.copy()
    wall[0, 27] = 0.01  # a ray straight ahead at 0.1 m
    np.testing.assert_array_equal(cone_terminated(np.vstack([free, wall])), [False, True])


def test_world_errors(track: f1ope.Map) -> None:
    with pytest.raises(f1ope.ConfigError) as e:
        World(REAL_WORLD, track, 0)
    assert e.value.id == "python.E1111"
    w = World(REAL_WORLD, track, 2)
    with pytest.raises(f1ope.ShapeError) as e:
        w.reset(track.start_points()[:1], 0.0, 0)
    assert e.value.id == "python.E1112"
    with pytest.raises(f1ope.IoError):
        World(REPO / "worlds" / "missing.yaml", track, 1)


def test_gymnasium_env(track: f1ope.Map) -> None:
    gym = pytest.importorskip("gymnasium")
    env = f1ope.worlds.make_env(str(REAL_WORLD), track)
    obs, _ = env.reset(seed=3)
    assert env.observation_space.contains(obs) or obs["scans"].shape == (54,)
    total = 0.0
    for _ in range(20):
        obs, r, term, trunc, info = env.step(np.array([0.0, 0.3]))
        total += r
        if term or trunc:
            break
    assert total > 0  # driving forward gains progress
    assert isinstance(env, gym.Env)
