"""Offline quantities of an imported dataset, computed the way the C++ library computes them.

The Python extension does not expose the library's reward, termination and lidar routines yet, so
this module holds numpy versions of exactly those routines (same formulas, same operation order,
same tie rules). ``python/tests/test_io_offline.py`` checks each of them against the C++ library
on the same input (a dataset written by ``f1ope_cli dataset build``):

* lidar preprocessing (Table 3.1): clip at 10 m, divide by 10, in float32;
* the Eq. 3.5 safety cone (both cone rules of the library);
* the centerline progress and the four rewards of thesis §3.1.2 (Eq. 3.1-3.4) with the
  termination masking of the library (reward 0 from the termination index on);
* the map content hash stored in datasets (FNV-1a 64 of the map YAML, its image, the centerline
  and raceline CSVs).
"""
from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass

import numpy as np

from .errors import fail, fail_config

NUM_RAYS = 54
RAY_RANGE_MAX = 10.0
MAX_EPISODE_STEPS = 250  # Eq. 3.5 truncation: t = 0..249 (12.5 s at 20 Hz)
INITIAL_PREV_ACTION = (0.0, 0.5)  # (steer [rad], speed [m/s]) at t = 0 (Table 3.1)
GAMMA = 0.99
REWARD_NAMES = ("progress", "checkpoint", "lifetime", "min_action")


def ray_angles_rad() -> np.ndarray:
    """Car-frame angles of the 54 observation rays: (5k - 135) deg."""
    return np.deg2rad(5.0 * np.arange(NUM_RAYS) - 135.0)


# --- lidar preprocessing (Table 3.1) --------------------------------------------------------

def select_beams(angle_min: float, angle_increment: float, num_beams: int, target_rad: np.ndarray,
                 tolerance_rad: float) -> np.ndarray:
    """Index of the beam nearest to each target angle, given the scan's own beam fan.

    For the car's Hokuyo fan (-135 deg, 0.25 deg, 1080/1081 beams) this is beam 20k for ray k, the
    library's preprocessing. Returns -1 for a target farther than ``tolerance_rad`` from any beam.
    """
    idx = np.rint((target_rad - angle_min) / angle_increment).astype(np.int64)
    idx = np.clip(idx, 0, num_beams - 1)
    err = np.abs(angle_min + idx * angle_increment - target_rad)
    idx[err > tolerance_rad] = -1
    return idx


def normalise_ranges(ranges: np.ndarray) -> np.ndarray:
    """Raw ranges [m] (float32) -> normalised rays clip(r, 0, 10) / 10 in float32, as the library.

    Non-finite ROS values: +inf and NaN (no return) count as the 10 m cap, -inf (too close) as 0.
    """
    r = np.asarray(ranges, dtype=np.float32).copy()
    r[np.isnan(r)] = np.float32(RAY_RANGE_MAX)
    r = np.clip(r, np.float32(0.0), np.float32(RAY_RANGE_MAX))
    return (r / np.float32(RAY_RANGE_MAX)).astype(np.float32)


def ranges_for_rays(rays: np.ndarray) -> np.ndarray:
    """Inverse of normalise_ranges: float32 ranges whose normalisation gives back ``rays`` exactly.

    Starts from rays * 10 and moves by float32 ulps until normalise_ranges reproduces the value
    (used by the rosbag2 exporter so a round trip is exact for rays made by the preprocessing;
    any other ray comes back within float32 rounding).
    """
    s = np.asarray(rays, dtype=np.float32)
    r = (s * np.float32(RAY_RANGE_MAX)).astype(np.float32)
    for _ in range(8):
        back = normalise_ranges(r)
        bad = back != s
        if not bad.any():
            return r
        r = np.where(bad, np.nextafter(r, np.where(back < s, np.float32(np.inf), np.float32(-np.inf))), r)
    # Rays that no float32 range produces (not made by this preprocessing) stay at the nearest
    # range: they come back within float32 rounding.
    return r


# --- Eq. 3.5 safety cone --------------------------------------------------------------------

def cone_rays(rule: str = "thesis", half_angle_deg: float = 50.0):
    """(first ray, float32 weights) of the cone: 'thesis' = Eq. 3.5 as written (|angle| <= 50 deg,
    cos of the true angle), 'thesis-code' = the benchmark code (rays 17..35, cos(|j - 9| 5 deg))."""
    if rule == "thesis-code":
        j = np.arange(19)
        return 17, np.cos(np.deg2rad(np.abs(j - 9) * 5.0)).astype(np.float32)
    if rule != "thesis":
        fail_config("io.E1218", f"unknown cone rule '{rule}' (expected 'thesis' or 'thesis-code')")
    a = 5.0 * np.arange(NUM_RAYS) - 135.0
    k = np.where(np.abs(a) <= half_angle_deg + 1e-9)[0]
    return int(k[0]), np.cos(np.deg2rad(5.0 * k - 135.0)).astype(np.float32)


def cone_terminated(scans: np.ndarray, rule: str = "thesis", threshold_m: float = 0.3,
                    half_angle_deg: float = 50.0) -> np.ndarray:
    """Eq. 3.5 per row of N x 54 normalised scans: any weight * 10 * ray < threshold."""
    first, w = cone_rays(rule, half_angle_deg)
    d = np.asarray(scans, dtype=np.float32)[:, first:first + len(w)].astype(np.float64) * RAY_RANGE_MAX
    return (w.astype(np.float64) * d < threshold_m).any(axis=1)


# --- map: centerline track, content hash ----------------------------------------------------

def _split_csv(line: str):
    fields = [f.strip() for f in re.split(r"[,;]", line)]
    while fields and fields[-1] == "":
        fields.pop()
    return fields


def _is_number(s: str) -> bool:
    try:
        float(s)
        return s != ""
    except ValueError:
        return False


def read_centerline_csv(path: str):
    """x, y of a centerline CSV as the library reads it (header by names or a '#' comment line)."""
    header, rows, last_comment = [], [], ""
    with open(path, encoding="utf-8") as f:
        for line in f:
            s = line.strip()
            if not s:
                continue
            if s.startswith("#"):
                last_comment = s[1:]
                continue
            fields = _split_csv(s)
            if not rows and not header and fields and not any(_is_number(x) for x in fields):
                header = [x.lower() for x in fields]
                continue
            if not rows and not header and last_comment:
                hf = _split_csv(last_comment.strip())
                if hf and not any(_is_number(x) for x in hf) and len(hf) == len(fields):
                    header = [x.lower() for x in hf]
            rows.append([float(x) for x in fields])

    def col(names, default):
        for n in names:
            if n in header:
                return header.index(n)
        return default

    cx, cy = col(("x_m", "x"), 0), col(("y_m", "y"), 1)
    x = np.array([r[cx] for r in rows], dtype=np.float64)
    y = np.array([r[cy] for r in rows], dtype=np.float64)
    return x, y


class Track:
    """Closed centerline polyline (the library's map::Track, projection part only)."""

    def __init__(self, x: np.ndarray, y: np.ndarray):
        keep = []
        for i in range(len(x)):
            if keep and math.hypot(x[i] - x[keep[-1]], y[i] - y[keep[-1]]) < 1e-9:
                continue
            keep.append(i)
        while len(keep) > 1 and math.hypot(x[keep[-1]] - x[keep[0]], y[keep[-1]] - y[keep[0]]) < 1e-9:
            keep.pop()
        if len(keep) < 3:
            fail("io.E1210", f"a track needs at least 3 distinct points, got {len(keep)}")
        self.x = np.asarray(x, dtype=np.float64)[keep]
        self.y = np.asarray(y, dtype=np.float64)[keep]
        n = len(self.x)
        j = (np.arange(n) + 1) % n
        self.dx = self.x[j] - self.x
        self.dy = self.y[j] - self.y
        self.seg_len = np.hypot(self.dx, self.dy)
        self.inv_len2 = 1.0 / (self.dx * self.dx + self.dy * self.dy)
        s = np.zeros(n)
        acc = 0.0
        for i in range(n):  # sequential sum, as the library
            s[i] = acc
            acc += self.seg_len[i]
        self.s = s
        self.length = acc

    @property
    def size(self) -> int:
        return len(self.x)

    def _dist2(self, px: float, py: float, idx: np.ndarray):
        ex = px - self.x[idx]
        ey = py - self.y[idx]
        t = np.clip((ex * self.dx[idx] + ey * self.dy[idx]) * self.inv_len2[idx], 0.0, 1.0)
        fx = ex - t * self.dx[idx]
        fy = ey - t * self.dy[idx]
        return fx * fx + fy * fy, t

    def _finish(self, i: int, t: float):
        s = self.s[i] + t * self.seg_len[i]
        if s >= self.length:
            s -= self.length
        p = s / self.length
        return 0.0 if p >= 1.0 else p

    def project(self, px: float, py: float, hint: int | None = None, window: int = 0):
        """(segment, progress) of the nearest segment: global (ties: lowest index) or in the
        forward window hint, hint+1, ..., hint+window (first minimum)."""
        n = self.size
        if hint is None:
            idx = np.arange(n)
        else:
            w = min(max(window, 0), n - 1)
            idx = (hint % n + np.arange(w + 1)) % n
        d2, t = self._dist2(px, py, idx)
        k = int(np.argmin(d2))  # first minimum: lowest index globally / first in window order
        return int(idx[k]), self._finish(int(idx[k]), float(t[k]))

    def pose_at_s(self, s: float):
        s = math.fmod(s, self.length)
        if s < 0:
            s += self.length
        i = int(np.searchsorted(self.s, s, side="right")) - 1
        i = min(max(i, 0), self.size - 1)
        t = min(max((s - self.s[i]) / self.seg_len[i], 0.0), 1.0)
        return self.x[i] + t * self.dx[i], self.y[i] + t * self.dy[i]

    def resampled(self, spacing_m: float) -> "Track":
        m = max(3, int(math.floor(self.length / spacing_m + 0.5)))
        pts = [self.pose_at_s((k / m) * self.length) for k in range(m)]
        return Track(np.array([p[0] for p in pts]), np.array([p[1] for p in pts]))

    def projection_track(self, spacing_m: float = 0.1) -> "Track":
        """The track the rewards project onto: resampled at 0.1 m when denser (as the thesis code)."""
        if spacing_m > 0.0 and self.length / self.size < spacing_m:
            return self.resampled(spacing_m)
        return self


@dataclass
class MapInfo:
    yaml: str
    image: str
    centerline_csv: str
    track: Track
    hash: str


FNV_OFFSET = 14695981039346656037


def fnv1a64(data: bytes, h: int = FNV_OFFSET) -> int:
    """FNV-1a 64 of bytes, continuing from h (the library's core hash)."""
    prime, mask = 1099511628211, (1 << 64) - 1
    for b in data:
        h = ((h ^ b) * prime) & mask
    return h


def _image_path(yaml_path: str) -> str:
    with open(yaml_path, encoding="utf-8") as f:
        for line in f:
            m = re.match(r"\s*image\s*:\s*(.+?)\s*$", line)
            if m:
                v = m.group(1).strip().strip("'\"")
                return v if os.path.isabs(v) else os.path.join(os.path.dirname(yaml_path), v)
    fail("io.E1210", f"map YAML {yaml_path}: missing required key 'image'")


def find_centerline_csv(yaml_path: str) -> str:
    d, stem = os.path.dirname(yaml_path), os.path.splitext(os.path.basename(yaml_path))[0]
    a = os.path.join(d, stem + "_centerline.csv")
    if os.path.exists(a):
        return a
    if stem.endswith("_map") and len(stem) > 4:
        b = os.path.join(d, stem[:-4] + "_centerline.csv")
        if os.path.exists(b):
            return b
    fail("io.E1210", f"no centerline CSV next to map {yaml_path} (looked for {a} and the same name "
                     "with \"_map\" stripped)")


def map_hash(yaml_path: str, image: str, centerline_csv: str) -> str:
    """The library's map content hash (datasets' `map_hash` attribute)."""
    def part(h, name):
        return fnv1a64(f"{len(name)}:{name}".encode(), h)

    def file(h, path):
        with open(path, "rb") as f:
            return fnv1a64(f.read(), h)

    h = file(part(FNV_OFFSET, "yaml"), yaml_path)
    h = file(part(h, "image"), image)
    h = file(part(h, "centerline_csv"), centerline_csv)
    d = os.path.dirname(yaml_path)
    for name in ["centerline"] + [f"raceline{k}" for k in range(1, 9)]:
        csv = os.path.join(d, name + ".csv")
        h = file(part(h, name), csv) if os.path.exists(csv) else part(h, "generated:" + name)
    return f"{h:016x}"


def load_map(yaml_path: str) -> MapInfo:
    """Map YAML -> centerline track and content hash (io.E1210 when a file is missing)."""
    if not os.path.isfile(yaml_path):
        fail("io.E1210", f"map YAML {yaml_path} does not exist")
    image = _image_path(yaml_path)
    if not os.path.isfile(image):
        fail("io.E1210", f"map image {image} (from {yaml_path}) does not exist")
    csv = find_centerline_csv(yaml_path)
    x, y = read_centerline_csv(csv)
    return MapInfo(yaml_path, image, csv, Track(x, y), map_hash(yaml_path, image, csv))


# --- rewards (thesis §3.1.2) ----------------------------------------------------------------

WINDOW_FORWARD_M, WINDOW_BACK_M, SEAM = 20.0, 1.0, 0.5
STEER_MAX = 0.4189  # [rad] Eq. 3.4


def trajectory_progress(proj: Track, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Sequential centerline progress (Eq. 3.1): global projection at t = 0, then a window from 1 m behind
    to 20 m ahead of the previous foot segment."""
    n = len(x)
    p = np.zeros(n)
    if n == 0:
        return p
    mean_seg = proj.length / proj.size
    back = int(math.ceil(WINDOW_BACK_M / mean_seg))
    window = back + int(math.ceil(WINDOW_FORWARD_M / mean_seg))
    seg, p[0] = proj.project(float(x[0]), float(y[0]))
    for t in range(1, n):
        hint = ((seg - back) % proj.size + proj.size) % proj.size
        seg, p[t] = proj.project(float(x[t]), float(y[t]), hint, window)
    return p


def _unwrap(p: np.ndarray) -> np.ndarray:
    u = np.zeros(len(p))
    laps = 0.0
    for t in range(len(p)):
        if t > 0:
            d = p[t] - p[t - 1]
            if d < -SEAM:
                laps += 1.0
            if d > SEAM:
                laps -= 1.0
        u[t] = p[t] + laps
    return u


def progress_reward(p: np.ndarray) -> np.ndarray:
    r = np.zeros(len(p))
    for t in range(len(p) - 1):  # Eq. 3.1, unwrapped across the start/finish line
        d = p[t + 1] - p[t]
        if d < -SEAM:
            d += 1.0
        if d > SEAM:
            d -= 1.0
        r[t] = 100.0 * d
    return r


def checkpoint_reward(p: np.ndarray, num: int = 10, reward: float = 10.0) -> np.ndarray:
    """Eq. 3.2: 10 per checkpoint first exceeded (per lap), checkpoints behind the start reached."""
    n = len(p)
    r = np.zeros(n)
    if n == 0:
        return r
    u = _unwrap(p)
    pos = lambda k: float(k) / num  # noqa: E731
    nxt = int(math.floor(u[0] * num))
    while pos(nxt) <= u[0]:
        nxt += 1
    while pos(nxt - 1) > u[0]:
        nxt -= 1
    for t in range(1, n):
        while pos(nxt) < u[t]:
            r[t] += reward
            nxt += 1
    return r


def trajectory_rewards(proj: Track, x, y, steer_abs, termination: int) -> dict:
    """The four rewards of one trajectory, zero from the termination index on."""
    p = trajectory_progress(proj, x, y)
    out = {
        "progress": progress_reward(p),
        "checkpoint": checkpoint_reward(p),
        "lifetime": np.ones(len(x)),
        "min_action": 1.0 - np.square(np.abs(np.asarray(steer_abs, dtype=np.float64)) / STEER_MAX),
    }
    for r in out.values():
        r[max(termination, 0):] = 0.0
    return out


def discounted_returns(rewards: np.ndarray, start: np.ndarray, length: np.ndarray, gamma: float = GAMMA):
    out = np.zeros(len(start))
    for i, (s, n) in enumerate(zip(start, length)):
        g, acc = 1.0, 0.0
        for v in rewards[s:s + n]:  # sequential, as the library
            acc += g * v
            g *= gamma
        out[i] = acc
    return out
