"""The thesis's real-world dataset (`f110-real-stoch-v2`, zarr v2 with Blosc) -> f1ope datasets.

Reads the archive layout of the thesis's data-collection code (one row per 20 Hz step, keys listed
in docs/importing.md) from a directory or a .zip, applies the dataset registration of the thesis
benchmark (the 9 bad trajectories and the 2 bad agents are removed), cuts every trajectory at its
first offline termination (`compute_termination`, the Eq. 3.5 cone OR the on-car stop) and at 250
steps (as the thesis benchmark's loader), splits it into the 40 behaviour agents (train.h5) and the 15 evaluation agents of
Table 3.4 (eval.h5), and writes the behaviour log-probs in f1ope's column order [steer, speed]
(the archive stores [speed, steer]). The stored offline rewards are kept verbatim unless a map is
given (then f1ope recomputes the four rewards from the poses with its own conventions).
"""
from __future__ import annotations

import json
import math
import os

import numpy as np

from . import offline
from .errors import fail
from .h5dataset import END_CONE, END_INTERVENTION, END_TRUNCATED, assemble, family_of, split_by_role, write_split
from .output import OutputDir

# Registration of f110-real-stoch-v2 (thesis benchmark).
BAD_TRAJECTORIES = (161444, 283691, 82322, 202835, 152551, 268314, 155685, 161312, 278488)
BAD_AGENTS = ("pure_pursuit2_0.8_1.25_raceline8_0.3_0.5",
              "StochasticContinousFTGAgent_0.4_5_0.5_0.03_0.1_5.0_0.3_0.5")
# The 15 evaluation agents (Table 3.4: 11 Pure Pursuit, 4 Follow-the-Gap).
EVAL_AGENTS = (
    "pure_pursuit2_0.6_1.0_raceline2_0.3_0.5", "pure_pursuit2_0.7_0.9_raceline8_0.3_0.5",
    "pure_pursuit2_0.8_0.95_raceline3_0.3_0.5", "pure_pursuit2_0.44_0.85_raceline1_0.3_0.5",
    "pure_pursuit2_0.52_0.9_raceline4_0.3_0.5", "pure_pursuit2_0.65_1.2_centerline_0.3_0.5",
    "pure_pursuit2_0.68_1.1_raceline8_0.3_0.5", "pure_pursuit2_0.73_0.95_centerline_0.3_0.5",
    "pure_pursuit2_0.73_0.95_raceline4_0.3_0.5",
    "StochasticContinousFTGAgent_0.5_2_0.7_0.03_0.1_5.0_0.3_0.5",
    "StochasticContinousFTGAgent_0.6_2_0.8_0.03_0.1_5.0_0.3_0.5",
    "StochasticContinousFTGAgent_0.8_2_0.7_0.03_0.1_5.0_0.3_0.5",
    "StochasticContinousFTGAgent_1.0_1_0.2_0.03_0.1_5.0_0.3_0.5",
    "pure_pursuit2_0.4_0.3_raceline4_0.3_0.5", "pure_pursuit2_0.44_0.3_raceline1_0.3_0.5",
)
REWARD_KEYS = {"progress": "reward_progress.json", "checkpoint": "reward_checkpoint.json",
               "lifetime": "reward_lifetime.json", "min_action": "reward_min_act.json"}
STATE_KEYS = ("poses_x", "poses_y", "theta_sin", "theta_cos", "ang_vels_z", "linear_vels_x", "linear_vels_y")


def _open(path: str):
    import zarr
    if not os.path.exists(path):
        fail("io.E1211", f"zarr archive {path} does not exist")
    try:
        if path.endswith(".zip"):
            store = zarr.ZipStore(path, mode="r")
        else:
            store = zarr.DirectoryStore(path)
        root = zarr.open_group(store, mode="r")
    except Exception as e:  # noqa: BLE001
        fail("io.E1211", f"zarr archive {path}: cannot open as a zarr v2 group: {e}")
    return root


class _Archive:
    def __init__(self, path: str):
        self.path = path
        self.root = _open(path)
        self.n = None

    def has(self, key: str) -> bool:
        try:
            self.root[key]
            return True
        except KeyError:
            return False

    def get(self, key: str, shape_tail=None, required=True):
        if not self.has(key):
            if required:
                fail("io.E1211", f"zarr archive {self.path}: missing array '{key}'")
            return None
        a = self.root[key][...]
        if self.n is None:
            self.n = a.shape[0]
        if a.shape[0] != self.n:
            fail("io.E1211", f"zarr archive {self.path}: '{key}' has {a.shape[0]} rows, expected {self.n}")
        if shape_tail is not None and tuple(a.shape[1:]) not in shape_tail:
            fail("io.E1211", f"zarr archive {self.path}: '{key}' has shape {a.shape}, expected (N, "
                             f"{' or '.join(str(t) for t in shape_tail)})")
        return a


def _strings(a: np.ndarray) -> np.ndarray:
    return np.array([x.decode() if isinstance(x, bytes) else str(x) for x in a], dtype=object)


def _raw_trajectories(timestep: np.ndarray, ended: np.ndarray):
    """[start, end) of every recorded trajectory: a new one starts where the step counter restarts
    or after a row that ended the previous one (on-car stop or truncation)."""
    n = len(timestep)
    new = np.zeros(n, dtype=bool)
    new[0] = True
    new[1:] = (timestep[1:] <= timestep[:-1]) | ended[:-1]
    starts = np.where(new)[0]
    ends = np.append(starts[1:], n)
    return list(zip(starts.tolist(), ends.tolist()))


def read_thesis_zarr(path: str, map_info=None) -> tuple:
    """Archive -> (episodes, agents, report) after the registration and the loader's cuts."""
    z = _Archive(path)
    actions = z.get("actions", [(2,)]).astype(np.float64)
    n = z.n
    raw_actions = z.get("raw_actions", [(2,)]).astype(np.float64)
    lp = z.get("log_prob", [(1, 2), (2,)]).reshape(n, 2).astype(np.float64)
    done = z.get("done").astype(bool)
    truncated = z.get("truncated").astype(bool)
    ct = z.get("compute_termination").astype(bool)
    timestep = z.get("timestep").astype(np.int64)
    names = _strings(z.get("model_name"))
    obs = {k: z.get("observations/" + k).astype(np.float64) for k in STATE_KEYS}
    if z.has("observations/previous_action"):
        prev = z.get("observations/previous_action", [(2,)]).astype(np.float64)
    else:
        prev = np.stack([z.get("observations/previous_action_steer"), z.get("observations/previous_action_speed")],
                        axis=1).astype(np.float64)
    scans = z.get("observations/lidar_occupancy", [(1, 54), (54,)]).reshape(n, 54).astype(np.float32)
    rewards = {k: z.get("new_rewards/" + v).astype(np.float64) for k, v in REWARD_KEYS.items()}
    t_pose = z.get("infos/pose_timestamp", required=False)
    t_action = z.get("infos/action_timestamp", required=False)
    t_lidar = z.get("infos/lidar_timestamp", required=False)
    faults = z.get("vesc_faults", required=False)
    prog = None
    if z.has("observations/progress_sin") and z.has("observations/progress_cos"):
        prog = np.mod(np.arctan2(z.get("observations/progress_sin"), z.get("observations/progress_cos")) / (2 * np.pi), 1.0)

    report = {"rows": int(n), "removed_bad_trajectories": 0, "removed_bad_agent_trajectories": 0,
              "removed_fault_trajectories": 0}
    bad_rows = np.zeros(n, dtype=bool)
    raw = _raw_trajectories(timestep, done | truncated)
    starts = np.array([s for s, _ in raw])
    for idx in BAD_TRAJECTORIES:
        if idx < n:
            k = int(np.searchsorted(starts, idx, side="right")) - 1
            bad_rows[idx:raw[k][1]] = True  # the listed start through the end of its trajectory
            report["removed_bad_trajectories"] += 1
    agent_names = []
    for name in names[[s for s, _ in raw]]:
        if name not in agent_names and name not in BAD_AGENTS:
            agent_names.append(name)
    # f1ope order: evaluation agents in the thesis's list order, then the behaviour agents.
    ordered = [a for a in EVAL_AGENTS if a in agent_names] + [a for a in agent_names if a not in EVAL_AGENTS]
    agents = [{"name": a, "family": family_of(a), "parameters": "{}",
               "role": "eval" if a in EVAL_AGENTS else "train"} for a in ordered]
    index = {a: i for i, a in enumerate(ordered)}
    episodes = []
    for s, e in raw:
        keep = np.where(~bad_rows[s:e])[0] + s
        if len(keep) == 0 or keep[0] != s:
            continue
        keep = keep[np.concatenate([[True], np.diff(keep) == 1])]  # contiguous head only
        if names[s] in BAD_AGENTS:
            report["removed_bad_agent_trajectories"] += 1
            continue
        if faults is not None and np.asarray(faults[s:e]).astype(bool).any():
            report["removed_fault_trajectories"] += 1
            continue
        rows = keep
        flags = ct[rows]
        first = int(np.argmax(flags)) if flags.any() else -1
        if first >= 0 and first < offline.MAX_EPISODE_STEPS:
            rows = rows[:first + 1]
            cone = offline.cone_terminated(scans[rows[-1:]])[0]
            end = END_CONE if cone else END_INTERVENTION
        elif len(rows) >= offline.MAX_EPISODE_STEPS or truncated[rows[-1]]:
            rows = rows[:offline.MAX_EPISODE_STEPS]
            end = END_TRUNCATED
        else:
            end = END_INTERVENTION
        cmd = raw_actions[rows].copy()
        zeroed = (cmd == 0.0).all(axis=1)  # the on-car stop zeroes the command of its last step
        cmd[zeroed] = prev[rows][zeroed] + actions[rows][zeroed]
        theta = np.arctan2(obs["theta_sin"][rows], obs["theta_cos"][rows])
        # Final observation: the recorded row after the cut (e.g. row 250 of a 251-row recording).
        nrow = np.minimum(rows + 1, e - 1)
        nrow = np.where(bad_rows[nrow], rows, nrow)
        nxt = {"x": obs["poses_x"][nrow], "y": obs["poses_y"][nrow],
               "theta": np.arctan2(obs["theta_sin"][nrow], obs["theta_cos"][nrow]),
               "vx": obs["linear_vels_x"][nrow], "vy": obs["linear_vels_y"][nrow], "omega": obs["ang_vels_z"][nrow],
               "scans": scans[nrow]}
        ep = {"x": obs["poses_x"][rows], "y": obs["poses_y"][rows], "theta": theta,
              "vx": obs["linear_vels_x"][rows], "vy": obs["linear_vels_y"][rows], "omega": obs["ang_vels_z"][rows],
              "scans": scans[rows], "command": cmd, "delta": actions[rows], "prev": prev[rows], "next": nxt,
              "log_probs": lp[rows][:, ::-1],  # [speed, steer] -> f1ope's [steer, speed]
              "t_state": t_pose[rows] if t_pose is not None else np.zeros(len(rows)),
              "t_action": t_action[rows] if t_action is not None else np.zeros(len(rows)),
              "rewards": {k: v[rows] for k, v in rewards.items()},
              "agent_id": index[names[s]], "end_hint": end,
              "start_index": int(math.floor(prog[s] * 10 + 0.5)) % 10 if prog is not None else 0,
              "raw_start": s}
        ex = {"raw_row": rows.astype(np.int64)}
        if t_lidar is not None:
            ex["timestamps/scan"] = t_lidar[rows].astype(np.float64)
        if t_pose is not None and t_action is not None:
            ex["timestamps/latency"] = (t_action[rows] - t_pose[rows]).astype(np.float64)
        ep["extras"] = ex
        episodes.append(ep)
    return episodes, agents, report


def import_thesis_zarr(path: str, out: str, map_path: str | None = None, overwrite: bool = False) -> dict:
    """Writes out/train.h5, out/eval.h5, out/ground_truth.json; returns {split: path}."""
    mp = offline.load_map(map_path) if map_path else None
    episodes, agents, report = read_thesis_zarr(path, mp)
    attrs = {"world": "", "map": map_path or "", "map_hash": mp.hash if mp else "", "seed": 0,
             "f1ope_version": "", "created_by": f"f1ope-import zarr {path}",
             "source": "thesis zarr f110-real-stoch-v2 layout", "import_report": json.dumps(report)}
    out_files = {}
    with OutputDir(out, overwrite) as tmp:
        for role in ("train", "eval"):
            eps, role_agents = split_by_role(episodes, agents, role)
            if not eps:
                fail("io.E1211", f"zarr archive {path}: no {role} trajectories after the registration")
            ds = assemble(eps, role_agents, mp.track if mp else None, dict(attrs, split=role), cone_cut=False)
            out_files[role] = write_split(tmp, out, role, ds)
    return out_files
