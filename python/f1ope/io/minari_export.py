"""f1ope dataset -> Minari dataset (one episode per trajectory), readable by ``minari.load_dataset``.

Episode i = trajectory i. Observations are a Dict space: ``state`` (the 9-dim state vector of the
dataset's Python example: x, y, sin, cos of the heading, yaw rate, vx, vy, previous steer, previous
speed), ``lidar`` (the 54 rays) and ``timestep``; there are n + 1 observations for n steps, the last
one the final observation (stored by datasets that keep it, else the last row repeated: the
thesis loader's self-loop). Actions are the delta actions [d steer, d speed]. ``rewards`` holds the
chosen reward (default progress); ``terminations`` is 1 on the last step of a crash / safety stop,
``truncations`` on the last step of a trajectory cut at 250 steps. The behaviour log-probs and all
four rewards travel in ``infos`` (n + 1 entries, the first one at reset = 0).
"""
from __future__ import annotations

import os
import shutil
import warnings

import numpy as np

from . import offline
from .errors import IoFormatError, fail, fail_config
from .h5dataset import read_dataset

STATE_KEYS = ("poses_x", "poses_y", "theta_sin", "theta_cos", "ang_vels_z", "linear_vels_x", "linear_vels_y",
              "previous_action_steer", "previous_action_speed")
FINAL_KEYS = ("final_observations", "final_observation")  # group of datasets that store it


def _final_row(ds: dict, e: int):
    """(state, lidar) of trajectory e's final observation when the file stores it, else None."""
    for g in FINAL_KEYS:
        keys = [f"{g}/{k}" for k in STATE_KEYS]
        if all(k in ds.get("final", {}) for k in keys):
            f = ds["final"]
            return (np.array([f[k][e] for k in keys]), f[f"{g}/lidar"][e])
    return None


def _read_final(path: str) -> dict:
    import h5py
    out = {}
    with h5py.File(path, "r") as f:
        for g in FINAL_KEYS:
            if g in f:
                for k, v in f[g].items():
                    out[f"{g}/{k}"] = v[()]
    return out


def episodes(ds: dict, reward: str = "progress"):
    """EpisodeBuffers of every trajectory."""
    from minari.data_collector import EpisodeBuffer

    if reward not in offline.REWARD_NAMES:
        fail_config("io.E1220", f"unknown reward '{reward}' (expected {', '.join(offline.REWARD_NAMES)})")
    r, tr = ds["rows"], ds["trajectories"]
    state = np.stack([r["observations/" + k] for k in STATE_KEYS], axis=1)
    lidar = r["observations/lidar"].astype(np.float32)
    out = []
    for e in range(len(tr["start"])):
        s, n = int(tr["start"][e]), int(tr["length"][e])
        fin = _final_row(ds, e)
        fs, fl = fin if fin is not None else (state[s + n - 1], lidar[s + n - 1])
        obs = {"state": np.vstack([state[s:s + n], fs[None]]),
               "lidar": np.vstack([lidar[s:s + n], np.asarray(fl, np.float32)[None]]),
               "timestep": np.arange(n + 1, dtype=np.int32)[:, None]}
        term = np.zeros(n, bool)
        trunc = np.zeros(n, bool)
        (term if tr["terminal"][e] else trunc)[-1] = True
        infos = {f"reward_{k}": np.concatenate([[0.0], r["rewards/" + k][s:s + n]]) for k in offline.REWARD_NAMES}
        infos["log_prob_steer"] = np.concatenate([[0.0], r["log_probs"][s:s + n, 0]])
        infos["log_prob_speed"] = np.concatenate([[0.0], r["log_probs"][s:s + n, 1]])
        infos["agent_id"] = np.full(n + 1, int(tr["agent_id"][e]), np.int32)
        out.append(EpisodeBuffer(id=e, observations=obs, actions=r["actions"][s:s + n].astype(np.float64),
                                 rewards=list(r["rewards/" + reward][s:s + n]), terminations=list(term),
                                 truncations=list(trunc), infos=infos))
    return out


def export_minari(dataset: str, out_root: str, dataset_id: str | None = None, reward: str = "progress",
                  overwrite: bool = False) -> str:
    """Writes the Minari dataset ``dataset_id`` (default f1ope/<file stem>-v0) under ``out_root``
    (a Minari datasets root: load it with MINARI_DATASETS_PATH=out_root). Returns the id."""
    import gymnasium as gym
    import minari

    ds = read_dataset(dataset)
    ds["final"] = _read_final(dataset)
    stem = os.path.splitext(os.path.basename(dataset))[0]
    dataset_id = dataset_id or f"f1ope/{stem}-v0"
    root = os.path.abspath(out_root)
    os.makedirs(root, exist_ok=True)
    final_dir = os.path.join(root, *dataset_id.split("/"))
    if os.path.exists(final_dir) and not overwrite:
        fail("io.E1221", f"Minari dataset {dataset_id} already exists under {root} (pass --overwrite)")
    tmp_root = os.path.join(root, f".tmp.{os.getpid()}")
    shutil.rmtree(tmp_root, ignore_errors=True)
    os.makedirs(tmp_root)
    old = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = tmp_root
    try:
        space = gym.spaces.Dict({
            "state": gym.spaces.Box(-np.inf, np.inf, (len(STATE_KEYS),), np.float64),
            "lidar": gym.spaces.Box(0.0, 1.0, (offline.NUM_RAYS,), np.float32),
            "timestep": gym.spaces.Box(0, np.iinfo(np.int32).max, (1,), np.int32)})
        with warnings.catch_warnings():  # minari's reminders about env specs and permalinks
            warnings.simplefilter("ignore", UserWarning)
            minari.create_dataset_from_buffers(
                dataset_id, episodes(ds, reward), observation_space=space,
                action_space=gym.spaces.Box(-np.inf, np.inf, (2,), np.float64),
                algorithm_name="f1ope logged behaviour agents", author="f1ope",
                description=f"f1ope dataset {os.path.basename(dataset)} (split {ds['attrs'].get('split', '')}), "
                            f"reward {reward}; gamma 0.99 returns equal f1ope's ground truth")
        if os.path.exists(final_dir):
            shutil.rmtree(final_dir)
        os.makedirs(os.path.dirname(final_dir), exist_ok=True)
        os.replace(os.path.join(tmp_root, *dataset_id.split("/")), final_dir)
    except IoFormatError:
        raise
    except Exception as e:  # noqa: BLE001 - minari/h5py errors of any kind
        fail("io.E1217", f"Minari export of {dataset} failed: {e}")
    finally:
        if old is None:
            os.environ.pop("MINARI_DATASETS_PATH", None)
        else:
            os.environ["MINARI_DATASETS_PATH"] = old
        shutil.rmtree(tmp_root, ignore_errors=True)
    return dataset_id
