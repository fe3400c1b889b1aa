"""ROS 2 bag (sqlite3 or MCAP storage) -> f1ope dataset, with the rosbags library.

One drive command (ackermann_msgs/AckermannDriveStamped) is one agent step (20 Hz). Its
observation is the latest scan, localised pose and wheel odometry at or before the command
(header stamps, or bag receive times with ``align: receive``). The 54 rays are made from the
scan as the library's preprocessing does, choosing for each ray angle (5k - 135) deg the beam
nearest to it from the message's own angle_min / angle_increment. Previous action = the previous
command ((0, 0.5) at t = 0), delta action = command - previous (or the logged delta). Termination
(Eq. 3.5 cone on the imported scans), truncation at 250 steps and the rewards come from
``h5dataset.assemble``. Sensor stamps, latency (command stamp - pose stamp) and message drops are
kept as extra per-row fields.
"""
from __future__ import annotations

import json
import math

import numpy as np

from . import offline, ros_types
from .config import load_config
from .errors import IoFormatError, fail
from .h5dataset import END_INTERVENTION, assemble, family_of, split_by_role, write_split
from .output import OutputDir

NS = 1_000_000_000


def _t(ns: int) -> str:
    return f"t = {ns / NS:.9f} s"


class Topic:
    """The messages of one topic in bag order: receive time, header stamp, parsed fields."""

    def __init__(self, name: str, msgtype: str):
        self.name, self.msgtype = name, msgtype
        self.log, self.stamp, self.data = [], [], []

    def keys(self, align: str) -> np.ndarray:
        return np.asarray(self.log if align == "receive" else self.stamp, dtype=np.int64)


def _parse(role: str, msgtype: str, msg):
    if role == "scan":
        return (float(msg.angle_min), float(msg.angle_increment), np.asarray(msg.ranges, dtype=np.float32))
    if role in ("pose", "odom"):
        if msgtype == ros_types.POSE_STAMPED:
            p, tw = msg.pose, None
        else:
            p, tw = msg.pose.pose, msg.twist.twist
        vel = (tw.linear.x, tw.linear.y, tw.angular.z) if tw is not None else None
        return (p.position.x, p.position.y, ros_types.yaw_of(p.orientation), vel)
    if role == "drive":
        return (float(msg.drive.steering_angle), float(msg.drive.speed))
    if role == "behaviour":
        return np.asarray(msg.data, dtype=np.float64)
    return str(msg.data)


def read_bag(path: str, cfg: dict, typestore) -> dict:
    """Reads the configured topics of one bag; checks presence, types and stamp order."""
    from rosbags.rosbag2 import Reader

    roles = {r: t for r, t in cfg["topics"].items() if t}
    topics: dict = {}
    try:
        reader = Reader(path)
        reader.open()
    except Exception as e:  # noqa: BLE001 - rosbags raises several error types for bad bags
        fail("io.E1201", f"bag {path}: cannot open (corrupt, truncated or not a rosbag2 bag): {e}")
    try:
        present = {c.topic: c for c in reader.connections}
        for role, name in roles.items():
            if name not in present:
                if role == "odom" and cfg["topics"]["pose"] in present and \
                        ros_types.normalise_type(present[cfg["topics"]["pose"]].msgtype) == ros_types.ODOMETRY:
                    continue  # velocities from the localised pose's twist
                fail("io.E1202", f"bag {path}: topic {name} ({role}) not found; the bag has "
                                 f"{', '.join(sorted(present)) or 'no topics'}")
            mt = ros_types.normalise_type(present[name].msgtype)
            if mt not in ros_types.ROLE_TYPES[role]:
                fail("io.E1205", f"bag {path}: topic {name} ({role}) has message type {mt}; expected "
                                 f"{' or '.join(ros_types.ROLE_TYPES[role])}")
            topics[role] = Topic(name, mt)
        by_topic = {t.name: (r, t) for r, t in topics.items()}
        conns = [present[t.name] for t in topics.values()]
        try:
            for conn, log_ns, raw in reader.messages(connections=conns):
                role, topic = by_topic[conn.topic]
                try:
                    msg = typestore.deserialize_cdr(raw, topic.msgtype)
                except Exception as e:  # noqa: BLE001
                    fail("io.E1201", f"bag {path}: topic {topic.name}: cannot decode the message received at "
                                     f"{_t(log_ns)}: {e}")
                stamp = ros_types.stamp_ns(msg.header) if hasattr(msg, "header") else int(log_ns)
                topic.log.append(int(log_ns))
                topic.stamp.append(stamp)
                topic.data.append(_parse(role, topic.msgtype, msg))
        except IoFormatError:
            raise
        except Exception as e:  # noqa: BLE001
            fail("io.E1201", f"bag {path}: cannot read the messages (corrupt or truncated bag): {e}")
    finally:
        try:
            reader.close()
        except Exception:  # noqa: BLE001
            pass
    for role, t in topics.items():
        _check_order(path, t, cfg["align"])
    if "scan" in topics:
        _check_beams(path, topics["scan"], cfg)
    return topics


def _check_order(path: str, t: Topic, align: str) -> None:
    """Header stamps must increase strictly in bag order (io.E1203 / io.E1204)."""
    if t.msgtype in (ros_types.FLOAT64_ARRAY, ros_types.STRING):
        return
    s = np.asarray(t.stamp, dtype=np.int64)
    d = np.diff(s)
    if (d == 0).any():
        i = int(np.argmax(d == 0)) + 1
        fail("io.E1204", f"bag {path}: topic {t.name}: duplicated header stamp {_t(int(s[i]))} "
                         f"(messages {i - 1} and {i})")
    if (d < 0).any():
        i = int(np.argmax(d < 0)) + 1
        fail("io.E1203", f"bag {path}: topic {t.name}: non-monotonic header stamps: message {i} has "
                         f"{_t(int(s[i]))}, before the previous {_t(int(s[i - 1]))}")


def _check_beams(path: str, t: Topic, cfg: dict) -> None:
    want = cfg["scan"]["beams"] or (len(t.data[0][2]) if t.data else 0)
    for i, (_, _, r) in enumerate(t.data):
        if len(r) != want:
            fail("io.E1206", f"bag {path}: topic {t.name}: scan at {_t(t.stamp[i])} has {len(r)} beams, expected "
                             f"{want} (the {'configured' if cfg['scan']['beams'] else 'first scan'}'s count)")


def _drops(stamps: np.ndarray) -> np.ndarray:
    """Per message: how many messages were missing right before it (gap / median period - 1)."""
    out = np.zeros(len(stamps), dtype=np.int32)
    if len(stamps) < 3:
        return out
    d = np.diff(stamps).astype(np.float64)
    period = float(np.median(d))
    if period <= 0:
        return out
    out[1:] = np.maximum(np.rint(d / period) - 1, 0).astype(np.int32)
    return out


def _rays(path: str, scan: Topic, idx: np.ndarray, cfg: dict) -> np.ndarray:
    """54 normalised rays per selected scan message, beams chosen from each message's fan."""
    tol = math.radians(float(cfg["scan"]["angle_tolerance_deg"]))
    target = offline.ray_angles_rad()
    out = np.empty((len(idx), offline.NUM_RAYS), dtype=np.float32)
    cache: dict = {}
    for row, j in enumerate(idx):
        amin, inc, ranges = scan.data[j]
        key = (amin, inc, len(ranges))
        if key not in cache:
            beams = offline.select_beams(amin, inc, len(ranges), target, tol)
            if (beams < 0).any():
                k = int(np.argmax(beams < 0))
                fail("io.E1212", f"bag {path}: topic {scan.name}: scan at {_t(scan.stamp[j])} covers "
                                 f"{math.degrees(amin):.3f}..{math.degrees(amin + inc * (len(ranges) - 1)):.3f} deg; "
                                 f"ray {k} at {5 * k - 135} deg has no beam within "
                                 f"{cfg['scan']['angle_tolerance_deg']} deg")
            cache[key] = beams
        out[row] = offline.normalise_ranges(ranges[cache[key]])
    return out


def _observe(path: str, topics: dict, cfg: dict, idx: dict) -> dict:
    """Observation fields from the messages idx[role] (one index per step) of each sensor."""
    pose = [topics["pose"].data[j] for j in idx["pose"]]
    vel = [topics["odom"].data[j][3] for j in idx["odom"]] if "odom" in idx else [p[3] for p in pose]
    return {"x": np.array([p[0] for p in pose]), "y": np.array([p[1] for p in pose]),
            "theta": np.array([p[2] for p in pose]),
            "vx": np.array([v[0] for v in vel]), "vy": np.array([v[1] for v in vel]),
            "omega": np.array([v[2] for v in vel]), "scans": _rays(path, topics["scan"], idx["scan"], cfg)}


def _episode_info(text: str) -> dict:
    try:
        v = json.loads(text)
        if isinstance(v, dict):
            return v
    except ValueError:
        pass
    return {"agent": text}


def bag_episodes(path: str, topics: dict, cfg: dict) -> list:
    """Per-episode step arrays (for h5dataset.assemble) of one bag."""
    align = cfg["align"]
    drive = topics["drive"]
    if not drive.data:
        fail("io.E1216", f"bag {path}: topic {drive.name} has no drive commands")
    ck = drive.keys(align)
    # Episode boundaries over the commands.
    mode = cfg["episodes"]["split"]
    infos = [{}]
    if mode == "topic":
        ep = topics["episode"]
        ek = ep.keys("receive" if align == "receive" else "stamp")
        which = np.searchsorted(ek, ck, side="right") - 1
        infos = [_episode_info(s) for s in ep.data]
    elif mode == "gap":
        gap = np.diff(ck) > float(cfg["episodes"]["gap_s"]) * NS
        which = np.concatenate([[0], np.cumsum(gap)])
        infos = [{} for _ in range(int(which[-1]) + 1)]
    else:
        which = np.zeros(len(ck), dtype=np.int64)
    # Observation of each command: the latest message at or before it.
    obs_roles = ["scan", "pose"] + (["odom"] if "odom" in topics else [])
    latest = {}
    for role in obs_roles:
        t = topics[role]
        j = np.searchsorted(t.keys(align), ck, side="right") - 1
        used = which >= 0
        if (j[used] < 0).any():
            i = int(np.argmax((j < 0) & used))
            fail("io.E1207", f"bag {path}: topic {drive.name}: drive command at {_t(drive.stamp[i])} has no "
                             f"{role} message ({t.name}) at or before it")
        latest[role] = j
    drops = {r: _drops(np.asarray(topics[r].stamp, dtype=np.int64)) for r in obs_roles + ["drive"]}
    cum = {r: np.concatenate([[0], np.cumsum(d)]) for r, d in drops.items()}
    beh = topics.get("behaviour")  # log-probs (mode topic), and the exact logged delta / command
    if beh is not None:
        bl = np.asarray(beh.log, dtype=np.int64)
        tol = float(cfg["behaviour"]["tolerance_s"]) * NS
    episodes = []
    for e in range(len(infos)):
        rows = np.where(which == e)[0]
        if len(rows) == 0:
            continue
        info = infos[e]
        off = int(info.get("time_offset_ns", 0))
        js, jp = latest["scan"][rows], latest["pose"][rows]
        cmd = np.array([drive.data[i] for i in rows], dtype=np.float64)
        st = lambda t, j: (np.asarray(t.stamp, dtype=np.int64)[j] - off) / NS  # noqa: E731
        ep = _observe(path, topics, cfg, {r: latest[r][rows] for r in obs_roles})
        # The observation after each step: the next command's; after the last one, the latest
        # messages one control period (50 ms) later (the final observation s_{T+1}).
        nk = np.append(ck[rows][1:], ck[rows][-1] + NS // 20)
        ep["next"] = _observe(path, topics, cfg, {r: np.maximum(np.searchsorted(
            topics[r].keys(align), nk, side="right") - 1, latest[r][rows]) for r in obs_roles})
        ep.update({"command": cmd, "t_state": st(topics["pose"], jp), "t_action": st(drive, rows),
                   "agent": info.get("agent", cfg["agent"]["name"]), "info": info,
                   "end_hint": int(info.get("end_reason", END_INTERVENTION))})
        ex = {"timestamps/scan": st(topics["scan"], js), "timestamps/pose": ep["t_state"],
              "timestamps/latency": ep["t_action"] - ep["t_state"]}
        if "odom" in latest:
            ex["timestamps/odom"] = st(topics["odom"], latest["odom"][rows])
        # Messages missing since the previous step's observation (per sensor) / command.
        for role in obs_roles:
            j = latest[role][rows]
            prev = np.concatenate([[j[0]], j[:-1]])
            ex[f"message_drops/{role}"] = (cum[role][j + 1] - cum[role][prev + 1]).astype(np.int32)
            ex[f"message_drops/{role}"][0] = drops[role][j[0]]
        ex["message_drops/command"] = drops["drive"][rows]
        ep["extras"] = ex
        if beh is not None:
            k = np.searchsorted(bl, np.asarray(drive.log, dtype=np.int64)[rows])
            lp = np.empty((len(rows), 2))
            delta = np.empty((len(rows), 2))
            has_delta = True
            for r, (i, kk) in enumerate(zip(rows, k)):
                cand = [c for c in (kk - 1, kk) if 0 <= c < len(bl)]
                c = min(cand, key=lambda c: abs(bl[c] - drive.log[i])) if cand else -1
                if c < 0 or abs(bl[c] - drive.log[i]) > tol:
                    fail("io.E1215", f"bag {path}: topic {beh.name}: no behaviour log-prob message within "
                                     f"{cfg['behaviour']['tolerance_s']} s of the drive command at {_t(drive.stamp[i])}")
                d = beh.data[c]
                if len(d) < 2:
                    fail("io.E1215", f"bag {path}: topic {beh.name}: message at {_t(beh.log[c])} has {len(d)} "
                                     "values, expected [log p steer, log p speed(, d steer, d speed)]")
                lp[r] = d[:2]
                if len(d) >= 4:
                    delta[r] = d[2:4]
                else:
                    has_delta = False
                if len(d) >= 6:  # the exact float64 command (the drive message holds float32)
                    cmd[r] = d[4:6]
            if cfg["behaviour"]["log_probs"] == "topic":
                ep["log_probs"] = lp
            if has_delta:
                ep["delta"] = delta
            ep["command"] = cmd
        episodes.append(ep)
    return episodes


def recompute_log_probs(ds: dict, spec: str, map_path: str) -> None:
    """Behaviour log-probs of every row from an f1ope agent spec (a thesis name string or a YAML
    spec), with the library's own agents through the Python extension (exact: the collection's
    formula). ``spec = "episode"``: each trajectory's agent name is its spec."""
    try:
        from f1ope import Agent  # the compiled extension's agents
    except Exception as e:  # noqa: BLE001
        fail("io.E1214", f"agent.spec = '{spec}': recomputing behaviour log-probs needs the f1ope Python "
                         f"extension with its agents (f1ope.Agent), which is not available here ({e}); use a "
                         "log-prob topic (topics.behaviour) or behaviour.log_probs: absent")
    r, tr = ds["rows"], ds["trajectories"]
    o = "observations/"
    obs = {"scans": r[o + "lidar"], "x": r[o + "poses_x"], "y": r[o + "poses_y"], "theta": r[o + "theta"],
           "vx": r[o + "linear_vels_x"], "vy": r[o + "linear_vels_y"], "omega": r[o + "ang_vels_z"],
           "prev_steer": r[o + "previous_action_steer"], "prev_speed": r[o + "previous_action_speed"],
           "timestep": r[o + "timestep"]}
    specs = [ds["agents"][a]["name"] if spec == "episode" else spec for a in tr["agent_id"]]
    lp = np.empty((len(r["trajectory_id"]), 2))
    for sp in sorted(set(specs)):
        rows = np.concatenate([np.arange(s, s + n) for s, n, q in zip(tr["start"], tr["length"], specs) if q == sp])
        try:
            agent = Agent(sp, map=map_path)
            sub = {k: np.ascontiguousarray(v[rows]) for k, v in obs.items()}
            lp[rows] = agent.log_prob(sub, None, np.ascontiguousarray(r["actions"][rows]))
        except Exception as e:  # noqa: BLE001 - the library's error carries its own id
            fail("io.E1214", f"agent spec '{sp}': cannot recompute the behaviour log-probs: {e}")
    r["log_probs"] = lp
    ds["attrs"]["behaviour_log_probs"] = f"recomputed from the agent spec ({spec})"


def import_rosbag2(bags: list, config: str | None, map_path: str, out: str, overwrite: bool = False,
                   config_text: str | None = None) -> dict:
    """Imports bags into ``out``/<split>.h5 (+ ground_truth.json for evaluation agents).
    Returns {split: path}. Nothing is written under ``out`` unless every step succeeds."""
    cfg = load_config(config, config_text)
    mp = offline.load_map(map_path)
    ts = ros_types.typestore()
    episodes = []
    for b in bags:
        topics = read_bag(b, cfg, ts)
        eps = bag_episodes(b, topics, cfg)
        if cfg["episodes"]["split"] == "bag" and len(eps) != 1:
            fail("io.E1216", f"bag {b}: no drive commands")
        episodes.extend(eps)
    # Agents table: one row per distinct agent name, in order of appearance.
    agents, index = [], {}
    for ep in episodes:
        info, name = ep["info"], str(ep["agent"])
        if name not in index:
            params = info.get("parameters", cfg["agent"]["parameters"])
            index[name] = len(agents)
            agents.append({"name": name, "family": info.get("family", family_of(name)),
                           "parameters": params if isinstance(params, str) else json.dumps(params, sort_keys=True),
                           "role": info.get("role", cfg["agent"]["role"])})
        ep["agent_id"] = index[name]
        if "start_index" in info:
            ep["start_index"] = int(info["start_index"])
        else:  # start point 0..9 of the first pose (thesis §3.3)
            _, p = mp.track.project(float(ep["x"][0]), float(ep["y"][0]))
            ep["start_index"] = int(math.floor(p * 10 + 0.5)) % 10
    world = ""
    if cfg["world"]:
        with open(cfg["world"], encoding="utf-8") as f:
            world = f.read()
    meta = episodes[0]["info"].get("dataset", {}) if episodes else {}
    attrs = {"world": meta.get("world", world), "map": map_path, "map_hash": mp.hash,
             "seed": int(meta.get("seed", 0)), "f1ope_version": meta.get("f1ope_version", ""),
             "created_by": "f1ope-import rosbag2 " + " ".join(bags)}
    results = {}
    with OutputDir(out, overwrite) as tmp:
        for role in ("train", "eval"):
            eps, role_agents = split_by_role(episodes, agents, role)
            if not eps:
                continue
            split = cfg["split"] or role
            ds = assemble(eps, role_agents, mp.track, dict(attrs, split=split), cfg["termination"]["cone"],
                          float(cfg["termination"]["threshold_m"]), float(cfg["termination"]["half_angle_deg"]))
            if cfg["behaviour"]["log_probs"] == "spec":
                recompute_log_probs(ds, str(cfg["agent"]["spec"]), map_path)
            ds["attrs"]["import_report"] = json.dumps(import_report(ds, bags))
            results[split] = write_split(tmp, out, split, ds)
    return results


def import_report(ds: dict, bags: list) -> dict:
    r = ds["rows"]
    rep = {"bags": bags, "steps": int(len(r["trajectory_id"])), "trajectories": int(len(ds["trajectories"]["start"]))}
    for k in sorted(r):
        if k.startswith("message_drops/"):
            rep[k.replace("/", "_")] = int(np.sum(r[k]))
    if "timestamps/latency" in r:
        lat = r["timestamps/latency"]
        rep["latency_median_s"] = float(np.median(lat))
        rep["latency_max_s"] = float(np.max(lat))
    return rep
