"""f1ope's dataset file (docs/dataset.md, schema version 1) from Python, with h5py.

``write_dataset`` writes exactly the layout the C++ reader (``f1ope::data::read_dataset``) accepts:
the same dataset paths, dtypes, shapes, root attributes, chunking, byte shuffle, deflate level 4
and Fletcher-32 checksums; ``python/tests/test_io_rosbag.py`` checks it with ``f1ope_cli``. Extra
per-row fields of imported logs (sensor stamps, latency, message drops) are written beside them;
the C++ reader ignores them. Files are written to a temporary name and renamed (atomic).

``assemble`` turns logged episodes into that dataset: previous and delta actions as the dataset
defines them, termination by the Eq. 3.5 cone on the logged scans, truncation at 250 steps, the
§3.1.2 rewards from the poses on the map's track.
"""
from __future__ import annotations

import json
import os

import h5py
import numpy as np

from . import offline
from .errors import fail

FORMAT = "f1ope.dataset"
SCHEMA_VERSION = 2
END_TRUNCATED, END_CONE, END_COLLISION, END_INTERVENTION = 0, 1, 2, 3

# (path, dtype, columns, units) of every per-row field of the schema, in the C++ writer's order.
ROW_FIELDS = [
    ("observations/poses_x", "f8", 0, "m"), ("observations/poses_y", "f8", 0, "m"),
    ("observations/theta_sin", "f8", 0, None), ("observations/theta_cos", "f8", 0, None),
    ("observations/theta", "f8", 0, "rad"), ("observations/linear_vels_x", "f8", 0, "m/s"),
    ("observations/linear_vels_y", "f8", 0, "m/s"), ("observations/ang_vels_z", "f8", 0, "rad/s"),
    ("observations/previous_action_steer", "f8", 0, "rad"),
    ("observations/previous_action_speed", "f8", 0, "m/s"),
    ("observations/timestep", "i4", 0, "step"),
    ("observations/lidar", "f4", 54, "range / 10 m, clipped to [0, 1]"),
    ("actions", "f8", 2, "[rad, m/s] delta"), ("actions_absolute", "f8", 2, "[rad, m/s]"),
    ("log_probs", "f8", 2, "log density [steer, speed]"),
    ("terminals", "u1", 0, None), ("timeouts", "u1", 0, None),
    ("rewards/progress", "f8", 0, None), ("rewards/checkpoint", "f8", 0, None),
    ("rewards/lifetime", "f8", 0, None), ("rewards/min_action", "f8", 0, None),
    ("timestep", "i4", 0, "step"), ("trajectory_id", "i4", 0, None), ("agent_id", "i4", 0, None),
    ("start_index", "i4", 0, None),
    ("timestamps/state", "f8", 0, "s"), ("timestamps/action", "f8", 0, "s"),
    ("true_pose", "f8", 3, "[m, m, rad]"),
]
TRAJ_FIELDS = [("start", "i8"), ("length", "i8"), ("agent_id", "i4"), ("start_index", "i4"),
               ("terminal", "u1"), ("end_reason", "i4")]
FINAL_GROUP = "final_observations"  # one row per trajectory: the observation after its last step
OBS_DTYPES = {"timestep": "i4", "lidar": "f4"}
ATTR_ORDER = ["format", "schema_version", "split", "world", "map", "map_hash", "seed",
              "f1ope_version", "created_by", "composition"]


def family_of(name: str) -> str:
    if name.startswith("StochasticContinousFTGAgent") or name.lower().startswith("ftg"):
        return "FTG"
    if name.startswith("pure_pursuit"):
        return "PP"
    return "unknown"


def composition(ds: dict) -> dict:
    agents = ds["agents"]
    used = sorted(set(int(a) for a in ds["trajectories"]["agent_id"]))
    fam = [agents[a]["family"] for a in used]
    tr = ds["trajectories"]
    return {"agents": len(used), "ftg": fam.count("FTG"), "pp": fam.count("PP"),
            "trajectories": int(len(tr["start"])), "terminations": int(np.sum(tr["terminal"])),
            "transitions": int(np.sum(tr["length"]))}


def _array(f, path, data, dtype, cols, units, compression=4):
    data = np.ascontiguousarray(data, dtype=dtype)
    n = data.shape[0]
    kw = {}
    if n > 0:
        row_bytes = np.dtype(dtype).itemsize * max(cols, 1)
        chunk = list(data.shape)
        chunk[0] = int(min(max(262144 // row_bytes, 1), n))
        kw = dict(chunks=tuple(chunk), shuffle=True, compression="gzip", compression_opts=compression,
                  fletcher32=True)
    d = f.create_dataset(path, data=data, track_times=False, **kw)
    if units:
        d.attrs["units"] = units


def _text(v: str, schema: int):
    """A string attribute: fixed-length UTF-8 bytes in schema 2 (checksummed), else h5py's default."""
    return np.bytes_(v.encode("utf-8")) if schema >= 2 else v


def _strings(f, path, values, schema: int):
    if schema >= 2:  # fixed-length UTF-8, chunked and checksummed like every other dataset
        enc = [v.encode("utf-8") for v in values]
        width = max([len(b) for b in enc] + [1])
        data = np.array(enc, dtype=f"S{width}")
        kw = dict(chunks=(max(len(enc), 1),), fletcher32=True) if enc else {}
        d = f.create_dataset(path, shape=data.shape, dtype=h5py.string_dtype("utf-8", length=width),
                             track_times=False, **kw)
        if enc:
            d.id.write(h5py.h5s.ALL, h5py.h5s.ALL, data, mtype=d.id.get_type())
        return
    f.create_dataset(path, data=np.array(values, dtype=object), dtype=h5py.string_dtype("utf-8"),
                     track_times=False)


def collection_id_of(attrs: dict) -> str:
    """The library's collection id: FNV-1a 64 of the seed, world text, map hash, map path and
    created_by (length-prefixed), so both splits of one import share it."""
    h = offline.fnv1a64(b"f1ope.collection.v1", offline.FNV_OFFSET)
    for part in (str(int(attrs.get("seed", 0) or 0)), attrs.get("world", ""), attrs.get("map_hash", ""),
                 attrs.get("map", ""), attrs.get("created_by", "")):
        b = str(part).encode("utf-8")
        h = offline.fnv1a64(f"{len(b)}:".encode(), h)
        h = offline.fnv1a64(b, h)
    return f"{h:016x}"


def write_dataset(path: str, ds: dict, schema: int = SCHEMA_VERSION) -> None:
    """Writes ``ds`` (the dict ``assemble`` returns) to ``path`` atomically, in the layout of
    schema version ``schema``: 1 always has /log_probs (NaN when absent) and /true_pose (NaN);
    2 leaves out what is unknown (no /log_probs without behaviour log-probs, no /true_pose)."""
    rows = dict(ds["rows"])
    n = len(rows["trajectory_id"])
    skip = set()
    if schema >= 2:
        if np.isnan(rows["log_probs"]).all():
            skip.add("log_probs")
        if np.isnan(rows["true_pose"]).all():
            skip.add("true_pose")
    for p, dt, cols, _ in ROW_FIELDS:
        if p in skip:
            continue
        a = rows.get(p)
        if a is None:
            fail("io.E1213", f"writing {path}: field {p} missing")
        want = (n,) if cols == 0 else (n, cols)
        if a.shape != want:
            fail("io.E1213", f"writing {path}: field {p} has shape {a.shape}, expected {want}")
    tmp = f"{path}.tmp.{os.getpid()}"
    try:
        with h5py.File(tmp, "w", track_order=False, **({"libver": ("v110", "v110")} if schema >= 2 else {})) as f:
            attrs = dict(ds["attrs"])
            attrs.setdefault("composition", json.dumps(composition(ds)))
            attrs.setdefault("collection_id", collection_id_of(attrs))
            for k in ATTR_ORDER:
                v = attrs.get(k, "") if k != "format" else FORMAT
                if k == "schema_version":
                    f.attrs.create(k, np.int32(schema))
                elif k == "seed":
                    f.attrs.create(k, np.uint64(int(v or 0)))
                else:
                    f.attrs[k] = _text(str(v), schema)
            for k, v in attrs.items():
                if k not in ATTR_ORDER:
                    f.attrs[k] = _text(str(v), schema)
            for p, dt, cols, units in ROW_FIELDS:
                if p not in skip:
                    _array(f, p, rows[p], dt, cols, units)
            for p, a in rows.items():
                if p not in {q for q, *_ in ROW_FIELDS}:
                    _array(f, p, a, a.dtype, a.shape[1] if a.ndim == 2 else 0, None)
            for p, a in ds.get("final", {}).items():
                _array(f, p, a, a.dtype, a.shape[1] if a.ndim == 2 else 0, None)
            ag = ds["agents"]
            _strings(f, "agents/name", [a["name"] for a in ag], schema)
            _strings(f, "agents/family", [a["family"] for a in ag], schema)
            _strings(f, "agents/parameters", [a.get("parameters", "{}") for a in ag], schema)
            _strings(f, "agents/role", [a["role"] for a in ag], schema)
            for k, dt in TRAJ_FIELDS:
                _array(f, "trajectories/" + k, ds["trajectories"][k], dt, 0, None)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


def read_dataset(path: str) -> dict:
    """Reads an f1ope dataset (any extra per-row fields too) into the dict of ``assemble``."""
    try:
        f = h5py.File(path, "r")
    except OSError as e:
        fail("io.E1213", f"cannot open dataset {path}: {e}")
    with f:
        attrs = {}
        for k, v in f.attrs.items():
            v = v.item() if hasattr(v, "item") else v
            attrs[k] = v.decode("utf-8") if isinstance(v, bytes) else v
        if attrs.get("format") != FORMAT:
            fail("io.E1213", f"{path} is not an f1ope dataset (root attribute 'format')")
        n = f["trajectory_id"].shape[0]
        rows = {}

        def visit(name, obj):
            if isinstance(obj, h5py.Dataset) and not name.startswith(("agents/", "trajectories/", FINAL_GROUP + "/")) \
                    and obj.shape[:1] == (n,):
                rows[name] = obj[()]
        f.visititems(visit)
        agents = [{"name": a, "family": b, "parameters": c, "role": d} for a, b, c, d in zip(
            f["agents/name"].asstr()[()], f["agents/family"].asstr()[()],
            f["agents/parameters"].asstr()[()], f["agents/role"].asstr()[()])]
        traj = {k: f["trajectories/" + k][()] for k, _ in TRAJ_FIELDS}
        if "log_probs" not in rows:  # schema 2 without behaviour log-probs
            rows["log_probs"] = np.full((n, 2), np.nan)
            attrs["behaviour_log_probs"] = "absent"
        if "true_pose" not in rows:
            rows["true_pose"] = np.full((n, 3), np.nan)
        final = {f"{FINAL_GROUP}/{k}": v[()] for k, v in f[FINAL_GROUP].items()} if FINAL_GROUP in f else {}
    return {"attrs": attrs, "rows": rows, "agents": agents, "trajectories": traj, "final": final}


def assemble(episodes: list, agents: list, track, attrs: dict, cone_rule: str = "thesis",
             cone_threshold_m: float = 0.3, half_angle_deg: float = 50.0, keep_extras=True,
             cone_cut: bool = True) -> dict:
    """Logged episodes -> dataset dict.

    Each episode is a dict of per-step arrays: x, y, theta, vx, vy, omega, scans (n x 54 float32),
    command (n x 2 absolute [steer, speed]), optionally prev (n x 2, else the previous command) and
    delta (n x 2, else command - previous), log_probs (n x 2 or None),
    t_state, t_action, extras {path: array}, and agent_id, start_index, end_hint (the end reason
    when the log ends before 250 steps without a cone stop). Termination: the episode ends at the
    first step whose scan violates the Eq. 3.5 cone (terminal); truncation at 250 steps. With
    ``cone_cut=False`` the episodes are already cut and ``end_hint`` is their end reason.
    """
    proj = track.projection_track() if track is not None else None
    cols = {p: [] for p, *_ in ROW_FIELDS}
    extras: dict = {}
    final: dict = {}
    traj = {k: [] for k, _ in TRAJ_FIELDS}
    row = 0
    for e in episodes:
        n = len(e["x"])
        if n == 0:
            continue
        if cone_cut:
            cone = offline.cone_terminated(e["scans"], cone_rule, cone_threshold_m, half_angle_deg)
            first = int(np.argmax(cone)) if cone.any() else -1
        else:
            first = -1
        if not cone_cut:
            length = min(n, offline.MAX_EPISODE_STEPS)
            end = int(e["end_hint"])
            terminal = 0 if end == END_TRUNCATED else 1
        elif 0 <= first < offline.MAX_EPISODE_STEPS:
            length, terminal, end = first + 1, 1, END_CONE
        elif n >= offline.MAX_EPISODE_STEPS:
            length, terminal, end = offline.MAX_EPISODE_STEPS, 0, END_TRUNCATED
        else:
            length, terminal, end = n, 1, int(e.get("end_hint", END_INTERVENTION))
            if end == END_TRUNCATED:
                terminal = 0
        sl = slice(0, length)
        cmd = np.asarray(e["command"], dtype=np.float64)[sl]
        if e.get("prev") is not None:  # the logged previous action (the observation the agent saw)
            prev = np.asarray(e["prev"], dtype=np.float64)[sl]
        else:
            prev = np.empty_like(cmd)
            prev[0] = offline.INITIAL_PREV_ACTION
            prev[1:] = cmd[:-1]
        delta = np.asarray(e["delta"], dtype=np.float64)[sl] if e.get("delta") is not None else cmd - prev
        theta = np.mod(np.asarray(e["theta"], dtype=np.float64)[sl], 2.0 * np.pi)
        lp = e.get("log_probs")
        lp = np.full((length, 2), np.nan) if lp is None else np.asarray(lp, dtype=np.float64)[sl]
        x = np.asarray(e["x"], dtype=np.float64)[sl]
        y = np.asarray(e["y"], dtype=np.float64)[sl]
        if proj is not None:
            rw = offline.trajectory_rewards(proj, x, y, cmd[:, 0], length - 1)
        else:
            rw = {k: np.asarray(e["rewards"][k], dtype=np.float64)[sl] for k in offline.REWARD_NAMES}
        ts = np.arange(length, dtype=np.int32)
        tid = len(traj["start"])
        flags_t = np.zeros(length, np.uint8)
        flags_o = np.zeros(length, np.uint8)
        (flags_t if terminal else flags_o)[-1] = 1
        values = {
            "observations/poses_x": x, "observations/poses_y": y,
            "observations/theta_sin": np.sin(theta), "observations/theta_cos": np.cos(theta),
            "observations/theta": theta,
            "observations/linear_vels_x": np.asarray(e["vx"], dtype=np.float64)[sl],
            "observations/linear_vels_y": np.asarray(e["vy"], dtype=np.float64)[sl],
            "observations/ang_vels_z": np.asarray(e["omega"], dtype=np.float64)[sl],
            "observations/previous_action_steer": prev[:, 0], "observations/previous_action_speed": prev[:, 1],
            "observations/timestep": ts, "observations/lidar": np.asarray(e["scans"], dtype=np.float32)[sl],
            "actions": delta, "actions_absolute": cmd, "log_probs": lp,
            "terminals": flags_t, "timeouts": flags_o,
            "timestep": ts, "trajectory_id": np.full(length, tid, np.int32),
            "agent_id": np.full(length, e["agent_id"], np.int32),
            "start_index": np.full(length, e.get("start_index", 0), np.int32),
            "timestamps/state": np.asarray(e["t_state"], dtype=np.float64)[sl],
            "timestamps/action": np.asarray(e["t_action"], dtype=np.float64)[sl],
            "true_pose": np.full((length, 3), np.nan),  # unknown for logged data
        }
        for k in offline.REWARD_NAMES:
            values["rewards/" + k] = rw[k]
        # Final observation s_{T+1}: the observation after the last kept step when logged, else the
        # last row again (the thesis loader's self-loop).
        nxt = e.get("next")
        src, i = (nxt, length - 1) if nxt is not None else (e, length - 1)
        fth = float(np.mod(src["theta"][i], 2.0 * np.pi))
        fin = {"poses_x": src["x"][i], "poses_y": src["y"][i], "theta": fth, "theta_sin": np.sin(fth),
               "theta_cos": np.cos(fth), "linear_vels_x": src["vx"][i], "linear_vels_y": src["vy"][i],
               "ang_vels_z": src["omega"][i], "previous_action_steer": cmd[-1, 0],
               "previous_action_speed": cmd[-1, 1], "timestep": length, "lidar": np.asarray(src["scans"][i], np.float32)}
        for k, v in fin.items():
            final.setdefault(k, []).append(v)
        for p in cols:
            cols[p].append(values[p])
        if keep_extras:
            for p, a in e.get("extras", {}).items():
                extras.setdefault(p, []).append(np.asarray(a)[sl])
        for k, v in (("start", row), ("length", length), ("agent_id", e["agent_id"]),
                     ("start_index", e.get("start_index", 0)), ("terminal", terminal), ("end_reason", end)):
            traj[k].append(v)
        row += length
    if row == 0:
        fail("io.E1222", "no steps to import (no drive commands in any episode)")
    rows = {p: np.concatenate(v) for p, v in cols.items()}
    for p, v in extras.items():
        if len(v) != len(traj["start"]):
            fail("io.E1213", f"extra field {p} is missing in some episodes")
        rows[p] = np.concatenate(v)
    ds = {"attrs": dict(attrs), "rows": rows, "agents": agents,
          "trajectories": {k: np.asarray(v, dtype=dt) for (k, dt), v in zip(TRAJ_FIELDS, traj.values())},
          "final": {f"{FINAL_GROUP}/{k}": np.asarray(v, dtype=OBS_DTYPES.get(k, "f8")) for k, v in final.items()}}
    absent = bool(np.isnan(rows["log_probs"]).any())
    ds["attrs"]["behaviour_log_probs"] = "absent" if absent else ds["attrs"].get("behaviour_log_probs", "logged")
    return ds


def ground_truth(ds: dict, gamma: float = offline.GAMMA, roles=("eval",)) -> dict:
    """Mean and population std of the discounted returns per agent and reward (as
    ``f1ope_cli ground-truth``): {reward: {agent: {mean, std, n}}}."""
    tr = ds["trajectories"]
    out = {}
    for k in sorted(offline.REWARD_NAMES):
        ret = offline.discounted_returns(ds["rows"]["rewards/" + k], tr["start"], tr["length"], gamma)
        per = {}
        for a, rec in enumerate(ds["agents"]):
            sel = tr["agent_id"] == a
            if rec["role"] in roles and sel.any():
                v = ret[sel]
                per[rec["name"]] = {"mean": float(np.mean(v)), "std": float(np.std(v)), "n": int(sel.sum())}
        out[k] = dict(sorted(per.items()))
    out["gamma"] = gamma
    out["collection_id"] = ds["attrs"].get("collection_id") or collection_id_of(ds["attrs"])
    return out


def write_split(tmp_dir: str, out_dir: str, name: str, ds: dict) -> str:
    """Writes ``ds`` as tmp_dir/<name>.h5, plus tmp_dir/ground_truth.json when it holds evaluation
    agents; returns the final path out_dir/<name>.h5."""
    write_dataset(os.path.join(tmp_dir, f"{name}.h5"), ds)
    if any(a["role"] == "eval" for a in ds["agents"]) and \
            any(ds["agents"][a]["role"] == "eval" for a in ds["trajectories"]["agent_id"]):
        with open(os.path.join(tmp_dir, "ground_truth.json"), "w", encoding="utf-8") as f:
            json.dump(ground_truth(ds), f, indent=2, sort_keys=True)
    return os.path.join(out_dir, f"{name}.h5")


def split_by_role(episodes: list, agents: list, role: str):
    """(episodes, agents) of the agents with ``role`` only, agent ids renumbered in table order
    (each split file has its own agents table, as `dataset build` writes)."""
    keep = [i for i, a in enumerate(agents) if a["role"] == role]
    new = {old: k for k, old in enumerate(keep)}
    eps = [dict(e, agent_id=new[e["agent_id"]]) for e in episodes if e["agent_id"] in new]
    return eps, [agents[i] for i in keep]
