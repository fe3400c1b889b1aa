"""The rosbag2 import configuration (``import.yaml``): topics -> roles, F1TENTH stack defaults.

Every key is optional; unknown keys are an error (io.E1208) naming the nearest valid key.
See docs/importing.md for the meaning of each key.
"""
from __future__ import annotations

import copy
import difflib
import io as _io
import json

from .errors import fail_config

DEFAULTS = {
    "topics": {
        "scan": "/scan",            # sensor_msgs/LaserScan
        "pose": "/pf/pose/odom",    # nav_msgs/Odometry or geometry_msgs/PoseStamped (localised pose)
        "odom": "/odom",            # nav_msgs/Odometry (wheel odometry: velocities)
        "drive": "/drive",          # ackermann_msgs/AckermannDriveStamped (one agent step each)
        "behaviour": None,          # std_msgs/Float64MultiArray [log p steer, log p speed, (d steer, d speed)]
        "episode": None,            # std_msgs/String: agent name or JSON, starts an episode
    },
    "episodes": {"split": "gap", "gap_s": 1.0},   # topic | gap | bag
    "align": "stamp",               # stamp (header stamps) | receive (bag receive times)
    "behaviour": {"log_probs": "auto", "tolerance_s": 0.01},  # auto | topic | spec | absent
    "agent": {"name": "logged_agent", "role": "train", "parameters": {}, "spec": None},
    "termination": {"cone": "thesis", "threshold_m": 0.3, "half_angle_deg": 50.0},
    "scan": {"beams": None, "angle_tolerance_deg": 1.0},
    "world": None,                  # world YAML whose text is stored in the dataset
    "split": None,                  # output split name (default: the agents' role)
}


def _merge(base: dict, over: dict, where: str) -> dict:
    out = copy.deepcopy(base)
    for k, v in over.items():
        if k not in base:
            near = difflib.get_close_matches(k, list(base), n=1)
            hint = f"; did you mean '{near[0]}'?" if near else f"; valid keys: {', '.join(base)}"
            fail_config("io.E1208", f"{where}: unknown key '{k}'{hint}")
        if isinstance(base[k], dict) and k not in ("parameters",):
            if not isinstance(v, dict):
                fail_config("io.E1208", f"{where}: key '{k}' must be a mapping")
            out[k] = _merge(base[k], v, f"{where}: {k}")
        else:
            out[k] = v
    return out


def _plain(x):
    if isinstance(x, dict):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_plain(v) for v in x]
    return x


def load_config(path: str | None = None, text: str | None = None) -> dict:
    """import.yaml (or its text) merged over DEFAULTS, validated."""
    data = {}
    where = path or "config"
    if path is not None:
        try:
            with open(path, encoding="utf-8") as f:
                text = f.read()
        except OSError as e:
            fail_config("io.E1208", f"cannot read config {path}: {e}")
    if text:
        from ruamel.yaml import YAML
        try:
            data = _plain(YAML(typ="safe").load(_io.StringIO(text))) or {}
        except Exception as e:  # noqa: BLE001 - any parse error is a config error
            fail_config("io.E1208", f"{where}: not valid YAML: {e}")
        if not isinstance(data, dict):
            fail_config("io.E1208", f"{where}: the top level must be a mapping")
    cfg = _merge(DEFAULTS, data, where)
    ep = cfg["episodes"]
    if ep["split"] not in ("topic", "gap", "bag"):
        fail_config("io.E1208", f"{where}: episodes.split = '{ep['split']}' (expected topic, gap or bag)")
    if ep["split"] == "topic" and not cfg["topics"]["episode"]:
        fail_config("io.E1208", f"{where}: episodes.split = topic needs topics.episode")
    if not (float(ep["gap_s"]) > 0):
        fail_config("io.E1208", f"{where}: episodes.gap_s must be > 0")
    if cfg["align"] not in ("stamp", "receive"):
        fail_config("io.E1208", f"{where}: align = '{cfg['align']}' (expected stamp or receive)")
    lp = cfg["behaviour"]["log_probs"]
    if lp not in ("auto", "topic", "spec", "absent"):
        fail_config("io.E1208", f"{where}: behaviour.log_probs = '{lp}' (expected auto, topic, spec or absent)")
    if lp == "topic" and not cfg["topics"]["behaviour"]:
        fail_config("io.E1208", f"{where}: behaviour.log_probs = topic needs topics.behaviour")
    if lp == "spec" and not cfg["agent"]["spec"]:
        fail_config("io.E1208", f"{where}: behaviour.log_probs = spec needs agent.spec (an f1ope agent spec)")
    if lp == "auto":
        cfg["behaviour"]["log_probs"] = ("topic" if cfg["topics"]["behaviour"] else
                                         "spec" if cfg["agent"]["spec"] else "absent")
    if cfg["agent"]["role"] not in ("train", "eval"):
        fail_config("io.E1208", f"{where}: agent.role = '{cfg['agent']['role']}' (expected train or eval)")
    if cfg["termination"]["cone"] not in ("thesis", "thesis-code"):
        fail_config("io.E1208", f"{where}: termination.cone = '{cfg['termination']['cone']}' "
                         "(expected thesis or thesis-code)")
    if not isinstance(cfg["agent"]["parameters"], (dict, str)):
        fail_config("io.E1208", f"{where}: agent.parameters must be a mapping")
    return cfg


def dump_config(cfg: dict) -> str:
    """YAML text of a config (JSON is valid YAML)."""
    return json.dumps(cfg, indent=2, sort_keys=False) + "\n"
