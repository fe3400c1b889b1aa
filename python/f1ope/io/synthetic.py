"""Synthetic inputs in exactly the formats the importers read (for tests and for trying the tools):

* ``write_thesis_zarr``: an archive in the layout of the thesis's real-world dataset (zarr v2,
  Blosc; scans (N, 1, 54), log-probs (N, 1, 2) ordered [speed, steer]) with the registration's
  bad trajectories at their raw row indices and rows of both bad agents;
* ``write_synthetic_bag``: a rosbag2 of the F1TENTH stack's topics, built by rosbags from
  synthetic messages with stamp jitter and dropped scans.

Cars follow the map's centerline at about 1 m/s; every ray reads 8 m unless a cone stop is staged.
"""
from __future__ import annotations

import math

import numpy as np

from . import offline, ros_types
from .zarr_import import BAD_AGENTS, BAD_TRAJECTORIES, EVAL_AGENTS

NS = 1_000_000_000


def train_agent_names(n: int = 40) -> list:
    """n behaviour agents: 8 FTG, the rest Pure Pursuit, thesis name strings."""
    names = [f"StochasticContinousFTGAgent_{0.4 + 0.1 * k:.1f}_{k % 5 + 1}_0.{k % 6 + 2}_0.03_0.1_5.0_0.3_0.5"
             for k in range(8)]
    lines = ["raceline1", "raceline2", "raceline3", "raceline4", "raceline5", "raceline6", "raceline7",
             "raceline8", "centerline"]
    k = 0
    while len(names) < n:
        name = f"pure_pursuit2_{0.3 + 0.02 * k:.2f}_{0.5 + 0.03 * k:.2f}_{lines[k % len(lines)]}_0.3_0.5"
        if name not in EVAL_AGENTS:
            names.append(name)
        k += 1
    return names


def _drive_along(track: offline.Track, start_progress: float, n: int, speed: float, rng):
    s0 = start_progress * track.length
    s = s0 + speed * 0.05 * np.arange(n) + rng.normal(0, 0.002, n).cumsum()
    pts = np.array([track.pose_at_s(v) for v in s])
    ahead = np.array([track.pose_at_s(v + 0.05) for v in s])
    theta = np.mod(np.arctan2(ahead[:, 1] - pts[:, 1], ahead[:, 0] - pts[:, 0]), 2 * np.pi)
    return pts[:, 0], pts[:, 1], theta


def write_thesis_zarr(path: str, map_yaml: str, seed: int = 0, per_agent: int = 2, flat: bool = False) -> dict:
    """Writes the archive; returns what the import must find (agents, trajectories, removals).
    ``flat``: the older writer's variant, log_prob (N, 2), previous_action_steer/_speed, lidar (N, 54)."""
    import zarr

    rng = np.random.default_rng(seed)
    track = offline.load_map(map_yaml).track
    train = train_agent_names()
    good = list(EVAL_AGENTS) + train
    # (start row, raw length, agent, kind); kinds: full, cone (staged cone stop), stop (on-car stop).
    plan, cur = [], 0
    for rep in range(per_agent):
        for a in good + list(BAD_AGENTS):
            kind = ("full", "cone", "stop")[(len(plan)) % 3]
            length = 251 if kind != "stop" else 60 + len(plan) % 50
            plan.append((cur, length, a, kind))
            cur += length
    bad = sorted(BAD_TRAJECTORIES)
    for i, idx in enumerate(bad):
        if idx > cur:  # filler recording of a bad agent up to the listed row
            plan.append((cur, idx - cur, BAD_AGENTS[1], "filler"))
            cur = idx
        nxt = bad[i + 1] if i + 1 < len(bad) else idx + 251
        length = min(251, nxt - idx)
        plan.append((cur, length, good[(7 * i) % len(good)], "bad"))
        cur += length
        if nxt - cur > 0 and i + 1 < len(bad):
            plan.append((cur, nxt - cur, BAD_AGENTS[1], "filler"))
            cur = nxt
    n = cur
    f32 = np.float32
    cols = {k: np.zeros(n, f32) for k in ("poses_x", "poses_y", "theta_sin", "theta_cos", "ang_vels_z",
                                          "linear_vels_x", "linear_vels_y", "progress_sin", "progress_cos")}
    prev = np.zeros((n, 2), f32)
    actions = np.zeros((n, 2), f32)
    raw_actions = np.zeros((n, 2), f32)
    lp = np.zeros((n, 1, 2), f32)
    lidar = np.full((n, 1, 54), 0.8, f32)
    done = np.zeros(n, bool)
    truncated = np.zeros(n, bool)
    ct = np.zeros(n, bool)
    timestep = np.zeros(n, np.int64)
    names = np.empty(n, dtype=object)
    t_pose = np.zeros(n)
    t_action = np.zeros(n)
    t_lidar = np.zeros(n)
    expect = {"trajectories": {"train": 0, "eval": 0}, "bad_starts": bad, "cone": 0, "stop": 0}
    for k, (s, length, agent, kind) in enumerate(plan):
        sl = slice(s, s + length)
        start_idx = k % 10
        m = min(length, 400)  # long filler recordings: the tail repeats the last pose
        x, y, th = _drive_along(track, start_idx / 10, m, 1.0 + 0.5 * rng.random(), rng)
        pad = lambda v: np.concatenate([v, np.full(length - m, v[-1])])  # noqa: E731
        cols["poses_x"][sl], cols["poses_y"][sl] = pad(x), pad(y)
        cols["theta_sin"][sl], cols["theta_cos"][sl] = np.sin(pad(th)), np.cos(pad(th))
        cols["linear_vels_x"][sl] = 1.0
        cols["ang_vels_z"][sl] = rng.normal(0, 0.1, length)
        p0 = np.mod(start_idx / 10 + rng.normal(0, 0.005), 1.0)
        cols["progress_sin"][sl], cols["progress_cos"][sl] = math.sin(2 * math.pi * p0), math.cos(2 * math.pi * p0)
        d = rng.normal(0, 0.03, (length, 2)).astype(f32)
        absu = np.zeros((length, 2), f32)
        pv = np.zeros((length, 2), f32)
        c = np.array([0.0, 0.5], f32)
        for t in range(length):
            pv[t] = c
            c = np.array([c[0] + d[t, 0], np.clip(c[1] + d[t, 1], 0.5, 7.0)], f32)
            absu[t] = c
        prev[sl], actions[sl], raw_actions[sl] = pv, d, absu
        lp[sl, 0, 0] = rng.uniform(-3, 1, length)  # log p(d speed)
        lp[sl, 0, 1] = rng.uniform(-3, 2, length)  # log p(d steer)
        lidar[sl] += rng.uniform(-0.05, 0.05, (length, 1, 54)).astype(f32)
        timestep[sl] = np.arange(length)
        names[sl] = agent
        t0 = 100.0 * k
        t_pose[sl] = t0 + 0.05 * np.arange(length)
        t_lidar[sl] = t_pose[sl] - 0.01
        t_action[sl] = t_pose[sl] + 0.04
        if kind == "full" or kind == "bad":
            if length == 251:
                truncated[s + 250] = True
        elif kind == "cone":
            stop = 90 + k % 100
            lidar[s + stop, 0, 20:30] = 0.02  # a wall 0.2 m ahead: Eq. 3.5
            ct[s + stop:s + length] = True
            truncated[s + 250] = True
        elif kind == "stop":
            done[s + length - 1] = True
            ct[s + length - 1] = True
            raw_actions[s + length - 1] = 0.0  # the on-car stop zeroes the command
        if agent not in BAD_AGENTS and kind != "bad":
            expect["trajectories"]["eval" if agent in EVAL_AGENTS else "train"] += 1
            if kind in ("cone", "stop"):
                expect[kind] += 1
    rewards = {
        "reward_progress.json": rng.uniform(0, 1, n), "reward_checkpoint.json": (rng.random(n) < 0.05) * 10.0,
        "reward_lifetime.json": np.ones(n), "reward_min_act.json": rng.uniform(0, 1, n)}
    store = zarr.ZipStore(path, mode="w") if path.endswith(".zip") else zarr.DirectoryStore(path)
    root = zarr.group(store=store, overwrite=True)
    comp = zarr.Blosc(cname="lz4", clevel=5, shuffle=zarr.Blosc.SHUFFLE)
    put = lambda key, a, **kw: root.create_dataset(key, data=a, compressor=comp, **kw)  # noqa: E731
    put("actions", actions)
    put("raw_actions", raw_actions)
    put("log_prob", lp[:, 0] if flat else lp)
    put("done", done)
    put("truncated", truncated)
    put("collision", done)
    put("compute_termination", ct)
    put("rewards", np.zeros(n))
    for k2, v in rewards.items():
        put("new_rewards/" + k2, v)
    put("model_name", names, dtype=str, object_codec=__import__("numcodecs").VLenUTF8())
    put("timestep", timestep)
    for k2, v in cols.items():
        put("observations/" + k2, v)
    if flat:
        put("observations/previous_action_steer", prev[:, 0])
        put("observations/previous_action_speed", prev[:, 1])
    else:
        put("observations/previous_action", prev)
    put("observations/lidar_occupancy", lidar[:, 0] if flat else lidar)
    put("infos/lidar_timestamp", t_lidar)
    put("infos/pose_timestamp", t_pose)
    put("infos/action_timestamp", t_action)
    if hasattr(store, "close"):
        store.close()
    expect["rows"] = n
    expect["train_agents"] = train
    return expect


def write_synthetic_bag(path: str, map_yaml: str, storage: str = "sqlite3", steps: int = 300, seed: int = 0,
                        scan_hz: float = 40.0, drop_fraction: float = 0.02, jitter_s: float = 0.002,
                        latency_s: float = 0.03, beams: int = 1081, cmd_times=None, odd_beams_at: int = -1,
                        pose_from_s: float = 0.0, drive_type: str = ros_types.DRIVE,
                        pose_type: str = ros_types.ODOMETRY) -> dict:
    """A bag of one run (1081-beam Hokuyo scans at scan_hz with jitter and drops, pose/odom at
    50 Hz, drive at 20 Hz); returns the stamps written for the checks. For the bad-input tests:
    ``cmd_times`` replaces the command stamps, scan number ``odd_beams_at`` gets one beam less,
    poses start ``pose_from_s`` after the run, ``drive_type`` / ``pose_type`` are the message types
    of the drive and localised-pose topics."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    from .rosbag_export import _drive, _odom, _scan

    rng = np.random.default_rng(seed)
    ts = ros_types.typestore()
    track = offline.load_map(map_yaml).track
    dur = steps * 0.05 + 0.2
    t0 = 50.0
    scan_t = t0 + np.arange(0, dur, 1 / scan_hz) + rng.uniform(-jitter_s, jitter_s, int(math.ceil(dur * scan_hz)))[
        : len(np.arange(0, dur, 1 / scan_hz))]
    keep = rng.random(len(scan_t)) >= drop_fraction
    keep[:3] = True
    pose_t = t0 + np.arange(0, dur, 0.02) + rng.uniform(-jitter_s, jitter_s, len(np.arange(0, dur, 0.02)))
    cmd_t = t0 + 0.1 + 0.05 * np.arange(steps) + latency_s + rng.uniform(-jitter_s, jitter_s, steps)
    if cmd_times is not None:
        cmd_t = np.asarray(cmd_times, dtype=np.float64)
        steps = len(cmd_t)
    x, y, th = _drive_along(track, 0.3, len(pose_t), 1.0, rng)
    msgs = []
    amin, inc = math.radians(-135.0), math.radians(0.25)
    for k, t in enumerate(scan_t[keep]):
        ns = int(round(t * NS))
        nb = beams - 1 if k == odd_beams_at else beams
        msgs.append((ns, "/scan", _scan(ts, ns, amin, inc, rng.uniform(3.0, 12.0, nb).astype(np.float32))))
    pose_kept = pose_t >= t0 + pose_from_s if pose_from_s > 0 else np.ones(len(pose_t), bool)
    for i, t in enumerate(pose_t):
        if not pose_kept[i]:
            continue
        ns = int(round(t * NS))
        od = _odom(ts, ns, x[i], y[i], th[i], 1.0, 0.0, 0.1)
        if pose_type == ros_types.POSE_STAMPED:
            od = ts.types[pose_type](header=od.header, pose=od.pose.pose)
        msgs.append((ns, "/pf/pose/odom", od))
        msgs.append((ns, "/odom", _odom(ts, ns, 0.0, 0.0, 0.0, 1.0, 0.01, 0.1, "odom")))
    steer = rng.normal(0, 0.05, steps)
    speed = 1.0 + rng.normal(0, 0.05, steps)
    for i, t in enumerate(cmd_t):
        ns = int(round(t * NS))
        # Received in publishing order: with given stamps the receive times stay on the 20 Hz grid.
        log = ns if cmd_times is None else int(round((t0 + 0.1 + 0.05 * i + latency_s) * NS))
        if drive_type == ros_types.DRIVE:
            msgs.append((log, "/drive", _drive(ts, ns, steer[i], speed[i])))
        else:
            msgs.append((log, "/drive", ts.types[drive_type](data="go")))  # a String
    types = {"/scan": ros_types.SCAN, "/pf/pose/odom": pose_type, "/odom": ros_types.ODOMETRY,
             "/drive": drive_type}
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    with Writer(path, version=9, storage_plugin=plugin) as w:
        conns = {t: w.add_connection(t, mt, typestore=ts) for t, mt in types.items()}
        for ns, topic, msg in sorted(msgs, key=lambda m: m[0]):
            w.write(conns[topic], ns, ts.serialize_cdr(msg, types[topic]))
    return {"x": x[pose_kept], "y": y[pose_kept], "theta": th[pose_kept], "scan_t": scan_t[keep], "scan_all_t": scan_t, "scan_kept": keep, "dropped_scans": int((~keep).sum()),
            "pose_t": pose_t[pose_kept], "cmd_t": cmd_t,
            "steer": steer, "speed": speed}
