"""Worlds (thesis §3.1.2, §4.1.1): ``sim`` (idealised f1tenth_gym) and ``real`` (the emulated car),
over a batch of independent cars, plus a gymnasium-style single-car environment."""

from __future__ import annotations

import os
from typing import Any, Optional

import numpy as np

from . import _core
from ._paths import resolve_data_path
from .maps import Map


class World:
    """``n_cars`` independent cars in one world on one map. :meth:`reset` and :meth:`step` return
    the Table 3.1 observations of every car as a dict of arrays (what :class:`f1ope.Agent` reads).
    Car ``i``'s noise streams come from its own seed, so results never depend on the thread count."""

    def __init__(self, yaml: str | os.PathLike, map: Map | str | os.PathLike, n_cars: int = 1) -> None:
        if not isinstance(map, Map):
            map = Map.load(map)
        self.map = map
        self._w = _core.sim.World(resolve_data_path(yaml), map._h, int(n_cars))

    @property
    def n_cars(self) -> int:
        return self._w.n_cars

    @property
    def type(self) -> str:
        """``"sim"`` or ``"real"``."""
        return self._w.type

    @property
    def max_steps(self) -> int:
        """Truncation limit of an episode (250 steps, §3.3)."""
        return self._w.max_steps

    def reset(self, poses: Any, v0: Any = 0.0, seeds: Any = 0) -> dict[str, np.ndarray]:
        """Places every car at ``poses`` (n_cars x 3: x, y, theta) with speed ``v0`` and seeds ``seeds``
        (scalars broadcast); returns the first observations."""
        n = self.n_cars
        p = np.atleast_2d(np.asarray(poses, dtype=np.float64))
        v = np.broadcast_to(np.asarray(v0, dtype=np.float64), (n,)).copy()
        s = np.broadcast_to(np.asarray(seeds, dtype=np.uint64), (n,)).copy()
        return self._w.reset(p, v, s)

    def step(self, targets: Any) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
        """Sends absolute targets (n_cars x 2: steer rad, speed m/s) and advances one 20 Hz period.
        Returns (observations, info) with ``collision``, ``cone_terminated`` (Eq. 3.5 on the new scans),
        ``t_emit``, ``t_end`` and ``true_pose`` per car."""
        return self._w.step(np.atleast_2d(np.asarray(targets, dtype=np.float64)))


def cone_terminated(scans: Any) -> np.ndarray:
    """Eq. 3.5 safety cone on N normalised 54-ray scans -> N flags."""
    return _core.sim.cone_terminated(np.atleast_2d(np.asarray(scans, dtype=np.float32)))


def absolute_command(prev_action: Any, delta: Any) -> np.ndarray:
    """The absolute command (N x 2) a delta action produces (§4.1.3): steer = prev + delta, speed =
    clip(prev + delta) to the command range (the library's rule, as in the collection)."""
    return _core.agents.absolute_command(np.atleast_2d(np.asarray(prev_action, dtype=np.float64)),
                                         np.atleast_2d(np.asarray(delta, dtype=np.float64)))


def make_env(world: str = "worlds/real.yaml", map: Map | str = "maps/lab_circuit/lab_circuit.yaml",
             start: int = 0, v0: float = 0.0) -> Any:
    """A gymnasium ``Env`` of one car (needs the ``gymnasium`` package): Dict observation of Table 3.1,
    Box action of delta actions [d_steer, d_speed] in [-0.3, 0.3], reward = track progress gained in
    the step (fraction of a lap), terminated on a collision or the Eq. 3.5 cone, truncated at 250 steps.
    ``reset(seed=...)`` seeds the world's noise streams."""
    import gymnasium as gym
    from gymnasium import spaces

    m = map if isinstance(map, Map) else Map.load(map)

    class F1opeEnv(gym.Env):
        metadata = {"render_modes": ["rgb_array"]}

        def __init__(self) -> None:
            self.world = World(world, m, 1)
            self.start_pose = m.start_points()[start]
            self.action_space = spaces.Box(-0.3, 0.3, shape=(2,), dtype=np.float64)
            self.observation_space = spaces.Dict({
                "scans": spaces.Box(0.0, 1.0, shape=(54,), dtype=np.float32),
                "pose": spaces.Box(-np.inf, np.inf, shape=(3,), dtype=np.float64),
                "velocity": spaces.Box(-np.inf, np.inf, shape=(3,), dtype=np.float64),
                "prev_action": spaces.Box(-np.inf, np.inf, shape=(2,), dtype=np.float64),
            })
            self._obs: dict[str, np.ndarray] = {}
            self._progress = 0.0

        def _single(self, o: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
            return {"scans": o["scans"][0], "pose": np.array([o["x"][0], o["y"][0], o["theta"][0]]),
                    "velocity": np.array([o["vx"][0], o["vy"][0], o["omega"][0]]),
                    "prev_action": np.array([o["prev_steer"][0], o["prev_speed"][0]])}

        def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
            super().reset(seed=seed)
            self._obs = self.world.reset(self.start_pose[None, :], v0, 0 if seed is None else seed)
            self._progress = float(m.progress([[self._obs["x"][0], self._obs["y"][0]]])[0])
            return self._single(self._obs), {}

        def step(self, action: Any):
            prev = np.array([[self._obs["prev_steer"][0], self._obs["prev_speed"][0]]])
            cmd = absolute_command(prev, np.asarray(action, dtype=np.float64).reshape(1, 2))
            self._obs, info = self.world.step(cmd)
            p = float(m.progress([[info["true_pose"][0, 0], info["true_pose"][0, 1]]])[0])
            reward = (p - self._progress + 0.5) % 1.0 - 0.5  # progress gained, wrapped at the lap line
            self._progress = p
            terminated = bool(info["collision"][0] or info["cone_terminated"][0])
            truncated = bool(self._obs["timestep"][0] >= self.world.max_steps)
            return self._single(self._obs), reward, terminated, truncated, {k: v[0] for k, v in info.items()}

        def render(self):
            return m.render()

    return F1opeEnv()


__all__ = ["World", "cone_terminated", "absolute_command", "make_env"]
