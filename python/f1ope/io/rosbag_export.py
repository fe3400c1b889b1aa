"""f1ope dataset -> ROS 2 bag (sqlite3 or MCAP), replayable in ROS tools and re-importable.

Topics (F1TENTH stack names): /scan (sensor_msgs/LaserScan: the 54 observation rays as a 54-beam
scan at the world's beam angles, ranges chosen so the importer's preprocessing gives the stored
rays back exactly), /pf/pose/odom (nav_msgs/Odometry: localised pose and velocities), /odom
(nav_msgs/Odometry: velocities), /drive (ackermann_msgs/AckermannDriveStamped: the command, header
stamp = the time the action was emitted), /f1ope/behaviour (std_msgs/Float64MultiArray:
[log p steer, log p speed, d steer, d speed, steer, speed], the exact float64 values) and
/f1ope/episode (std_msgs/String, JSON: agent, role, start point, end reason, time offset).

Episodes are laid out one after the other with a 5 s gap (each starts at its own clock in the
dataset; the offset is in the episode message). Observation messages carry the state time as
header stamp and are received just before the command that used them, so ``align: receive``
recovers the logged observation even when the latency exceeds a control period. Commands with
equal emission times (queued behind a latency spike) are spread by 2 ns to keep stamps unique.
An ``import.yaml`` written next to the bag re-imports it.
"""
from __future__ import annotations

import json
import math
import os

import numpy as np

from . import offline, ros_types
from .config import dump_config, load_config
from .errors import fail_config
from .h5dataset import read_dataset
from .output import OutputDir

NS = 1_000_000_000
GAP_NS = 5 * NS
BASE_NS = 1000 * NS
TOPICS = {"scan": "/scan", "pose": "/pf/pose/odom", "odom": "/odom", "drive": "/drive",
          "behaviour": "/f1ope/behaviour", "episode": "/f1ope/episode"}


def _fan(world_yaml: str):
    """(angle of ray 0, ray spacing) [rad]: beams 0, 20, ... of the world's lidar fan."""
    amin, inc = -135.0, 0.25
    if world_yaml:
        from ruamel.yaml import YAML
        try:
            w = YAML(typ="safe").load(world_yaml) or {}
            lid = w.get("lidar", {}) or {}
            amin = float(lid.get("angle_min_deg", amin))
            inc = float(lid.get("angle_increment_deg", inc))
        except Exception:  # noqa: BLE001 - a world text we cannot read keeps the car's fan
            pass
    return math.radians(amin), math.radians(inc) * 20


def _time(ts, ns: int):
    return ts.types["builtin_interfaces/msg/Time"](sec=int(ns // NS), nanosec=int(ns % NS))


def _header(ts, ns: int, frame: str):
    return ts.types["std_msgs/msg/Header"](stamp=_time(ts, ns), frame_id=frame)


def _odom(ts, ns, x, y, theta, vx, vy, wz, frame="map"):
    T = ts.types
    q = T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(theta / 2), w=math.cos(theta / 2))
    pose = T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](x=float(x), y=float(y), z=0.0),
                                       orientation=q)
    twist = T["geometry_msgs/msg/Twist"](linear=T["geometry_msgs/msg/Vector3"](x=float(vx), y=float(vy), z=0.0),
                                         angular=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=float(wz)))
    return T[ros_types.ODOMETRY](
        header=_header(ts, ns, frame), child_frame_id="base_link",
        pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
        twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=np.zeros(36)))


def _scan(ts, ns, amin, inc, ranges):
    return ts.types[ros_types.SCAN](
        header=_header(ts, ns, "laser"), angle_min=float(amin), angle_max=float(amin + inc * (len(ranges) - 1)),
        angle_increment=float(inc), time_increment=0.0, scan_time=0.025, range_min=0.0, range_max=30.0,
        ranges=np.asarray(ranges, dtype=np.float32), intensities=np.zeros(0, dtype=np.float32))


def _drive(ts, ns, steer, speed):
    T = ts.types
    d = T["ackermann_msgs/msg/AckermannDrive"](steering_angle=float(steer), steering_angle_velocity=0.0,
                                                speed=float(speed), acceleration=0.0, jerk=0.0)
    return T[ros_types.DRIVE](header=_header(ts, ns, "base_link"), drive=d)


def _multi(ts, values):
    T = ts.types
    layout = T["std_msgs/msg/MultiArrayLayout"](dim=[], data_offset=0)
    return T[ros_types.FLOAT64_ARRAY](layout=layout, data=np.asarray(values, dtype=np.float64))


def export_rosbag2(dataset: str, out: str, storage: str = "sqlite3", overwrite: bool = False) -> str:
    """Writes ``out`` (a rosbag2 directory with an import.yaml) from an f1ope dataset file."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    if storage not in ("sqlite3", "mcap"):
        fail_config("io.E1219", f"unknown bag storage '{storage}' (expected sqlite3 or mcap)")
    ds = read_dataset(dataset)
    ts = ros_types.typestore()
    r, tr, attrs = ds["rows"], ds["trajectories"], ds["attrs"]
    amin, inc = _fan(attrs.get("world", ""))
    absent = attrs.get("behaviour_log_probs") == "absent" or bool(np.isnan(r["log_probs"]).any())
    msgs = []  # (receive time, order, topic, message)
    last_log = BASE_NS - GAP_NS
    stamps = {"pose": -1, "scan": -1}
    for e in range(len(tr["start"])):
        s, n = int(tr["start"][e]), int(tr["length"][e])
        rows = slice(s, s + n)
        t_state = np.rint(r["timestamps/state"][rows] * NS).astype(np.int64)
        t_action = np.rint(r["timestamps/action"][rows] * NS).astype(np.int64)
        off = int(last_log + GAP_NS - min(t_state.min(), t_action.min()))
        agent = ds["agents"][int(tr["agent_id"][e])]
        info = {"agent": agent["name"], "family": agent["family"], "parameters": agent["parameters"],
                "role": agent["role"], "start_index": int(tr["start_index"][e]),
                "end_reason": int(tr["end_reason"][e]), "time_offset_ns": off}
        if e == 0:
            info["dataset"] = {k: attrs.get(k, "") for k in ("world", "seed", "f1ope_version", "map", "map_hash")}
            info["dataset"]["seed"] = int(info["dataset"]["seed"] or 0)
        cmd_log = last_log + GAP_NS
        first = True
        for t in range(n):
            i = s + t
            cmd_log = max(int(t_action[t] + off), cmd_log + 2)
            obs_log = cmd_log - 1
            if first:
                msgs.append((obs_log - 1, TOPICS["episode"], ts.types[ros_types.STRING](data=json.dumps(info))))
                first = False
            st = max(int(t_state[t] + off), stamps["pose"] + 1)
            stamps["pose"] = st
            x, y, th = r["observations/poses_x"][i], r["observations/poses_y"][i], r["observations/theta"][i]
            vx, vy, wz = (r["observations/linear_vels_x"][i], r["observations/linear_vels_y"][i],
                          r["observations/ang_vels_z"][i])
            msgs.append((obs_log, TOPICS["pose"], _odom(ts, st, x, y, th, vx, vy, wz)))
            msgs.append((obs_log, TOPICS["odom"], _odom(ts, st, 0.0, 0.0, 0.0, vx, vy, wz, "odom")))
            msgs.append((obs_log, TOPICS["scan"], _scan(ts, st, amin, inc,
                                                         offline.ranges_for_rays(r["observations/lidar"][i]))))
            cmd = r["actions_absolute"][i]
            msgs.append((cmd_log, TOPICS["drive"], _drive(ts, cmd_log, cmd[0], cmd[1])))
            if not absent:
                lp, d = r["log_probs"][i], r["actions"][i]
                msgs.append((cmd_log, TOPICS["behaviour"], _multi(ts, [lp[0], lp[1], d[0], d[1], cmd[0], cmd[1]])))
        fin = ds.get("final") or {}
        if "final_observations/poses_x" in fin:  # the observation after the last step
            g = lambda k: fin["final_observations/" + k][e]  # noqa: E731
            cmd_log += 1000
            st = max(stamps["pose"] + 1, cmd_log)
            stamps["pose"] = st
            vx, vy, wz = g("linear_vels_x"), g("linear_vels_y"), g("ang_vels_z")
            msgs.append((cmd_log, TOPICS["pose"], _odom(ts, st, g("poses_x"), g("poses_y"), g("theta"), vx, vy, wz)))
            msgs.append((cmd_log, TOPICS["odom"], _odom(ts, st, 0.0, 0.0, 0.0, vx, vy, wz, "odom")))
            msgs.append((cmd_log, TOPICS["scan"], _scan(ts, st, amin, inc, offline.ranges_for_rays(g("lidar")))))
        last_log = cmd_log
    types = {TOPICS["scan"]: ros_types.SCAN, TOPICS["pose"]: ros_types.ODOMETRY, TOPICS["odom"]: ros_types.ODOMETRY,
             TOPICS["drive"]: ros_types.DRIVE, TOPICS["episode"]: ros_types.STRING}
    if not absent:
        types[TOPICS["behaviour"]] = ros_types.FLOAT64_ARRAY
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    with OutputDir(out, overwrite) as tmp:
        bag = os.path.join(tmp, "bag")
        with Writer(bag, version=9, storage_plugin=plugin) as w:
            conns = {t: w.add_connection(t, mt, typestore=ts) for t, mt in types.items()}
            for log, topic, msg in sorted(msgs, key=lambda m: m[0]):
                w.write(conns[topic], log, ts.serialize_cdr(msg, types[topic]))
        # Bag files directly under out/, the import config beside them.
        for name in os.listdir(bag):
            os.replace(os.path.join(bag, name), os.path.join(tmp, name))
        os.rmdir(bag)
        cfg = load_config(text=json.dumps({
            "topics": {k: (None if (k == "behaviour" and absent) else v) for k, v in TOPICS.items()},
            "episodes": {"split": "topic"}, "align": "receive",
            "termination": _termination(attrs.get("world", ""))}))
        with open(os.path.join(tmp, "import.yaml"), "w", encoding="utf-8") as f:
            f.write(dump_config(cfg))
    return out


def _termination(world_yaml: str) -> dict:
    t = {"cone": "thesis", "threshold_m": 0.3, "half_angle_deg": 50.0}
    if world_yaml:
        from ruamel.yaml import YAML
        try:
            w = (YAML(typ="safe").load(world_yaml) or {}).get("termination", {}) or {}
            t = {"cone": str(w.get("cone", t["cone"])), "threshold_m": float(w.get("threshold_m", t["threshold_m"])),
                 "half_angle_deg": float(w.get("half_angle_deg", t["half_angle_deg"]))}
        except Exception:  # noqa: BLE001
            pass
    return t
