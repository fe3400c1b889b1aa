"""Datasets: the logged OPE data of thesis §3.4 (``train.h5`` / ``eval.h5``), columns as numpy views."""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from . import _core


class Dataset:
    """A loaded f1ope dataset. Every per-row column is a read-only numpy *view* of the library's
    storage (no copy; the view keeps the dataset alive). Rows are 20 Hz steps stored trajectory
    after trajectory; :attr:`trajectories` says where each one starts.
    """

    def __init__(self, handle: Any) -> None:
        self._h = handle

    @classmethod
    def load(cls, path: str | os.PathLike) -> "Dataset":
        """Reads an f1ope HDF5 dataset; a missing or corrupt file raises :class:`f1ope.IoError` whose
        ``.id`` is the reader's documented id (docs/errors.md, module ``data``)."""
        return cls(_core.data.Dataset.load(os.fspath(path)))

    def save(self, path: str | os.PathLike, compression_level: int = 4) -> None:
        """Writes the dataset atomically (the same bytes as the CLI writes)."""
        self._h.save(os.fspath(path), compression_level)

    # --- columns (views) ---
    @property
    def path(self) -> str:
        return self._h.path

    @property
    def num_rows(self) -> int:
        return self._h.num_rows

    def __len__(self) -> int:
        return self._h.num_rows

    @property
    def num_trajectories(self) -> int:
        return self._h.num_trajectories

    @property
    def observations(self) -> dict[str, np.ndarray]:
        """Table 3.1 observation: ``scans`` (N x 54 float32, range / 10 m), ``x``, ``y``, ``theta``,
        ``vx``, ``vy``, ``omega``, ``prev_steer``, ``prev_speed`` (float64), ``timestep`` (int32)."""
        return self._h.observations

    @property
    def actions(self) -> np.ndarray:
        """N x 2 delta actions [d_steer rad, d_speed m/s] (what the agents' densities are over)."""
        return self._h.actions

    @property
    def actions_absolute(self) -> np.ndarray:
        """N x 2 absolute commands [steer rad, speed m/s] sent to the car."""
        return self._h.actions_absolute

    @property
    def log_probs(self) -> np.ndarray:
        """N x 2 behaviour log-densities per action dimension [steer, speed]."""
        return self._h.log_probs

    @property
    def terminals(self) -> np.ndarray:
        """uint8, 1 on the last row of a crashed / safety-stopped trajectory (``.view(bool)`` is free)."""
        return self._h.terminals

    @property
    def timeouts(self) -> np.ndarray:
        """uint8, 1 on the last row of a trajectory truncated at the step limit."""
        return self._h.timeouts

    @property
    def rewards(self) -> dict[str, np.ndarray]:
        """Per-row rewards of §3.1.2: ``progress``, ``checkpoint``, ``lifetime``, ``min_action``."""
        return self._h.rewards

    @property
    def poses(self) -> np.ndarray:
        """N x 3 ground-truth poses (x, y, theta); the observed (localised) pose is in :attr:`observations`."""
        return self._h.true_pose

    @property
    def trajectory_id(self) -> np.ndarray:
        return self._h.trajectory_id

    @property
    def agent_id(self) -> np.ndarray:
        return self._h.agent_id

    @property
    def start_index(self) -> np.ndarray:
        return self._h.start_index

    @property
    def timestamps(self) -> dict[str, np.ndarray]:
        """``t_state`` (state estimate used at t) and ``t_action`` (action emitted), seconds."""
        return {"t_state": self._h.t_state, "t_action": self._h.t_action}

    # --- tables (small copies) ---
    @property
    def agents(self) -> list[dict[str, str]]:
        """Agents table: ``name``, ``family`` (FTG/PP), ``parameters_json``, ``role`` (train/eval)."""
        return self._h.agents

    @property
    def agent_table(self) -> np.ndarray:
        """The agents table as a numpy record array (fields name, family, role, parameters_json)."""
        rows = [(a["name"], a["family"], a["role"], a["parameters_json"]) for a in self._h.agents]
        return np.array(rows, dtype=[("name", object), ("family", object), ("role", object),
                                     ("parameters_json", object)]).view(np.recarray)

    @property
    def trajectories(self) -> dict[str, np.ndarray]:
        """Per trajectory: ``start`` row, ``length``, ``terminal``, ``end`` (0 truncated, 1 cone safety,
        2 collision, 3 intervention), ``agent_id``, ``start_index``."""
        return self._h.trajectory_table

    @property
    def metadata(self) -> dict[str, Any]:
        return self._h.metadata

    def agent_names(self, role: str) -> list[str]:
        """Names of the agents with role ``"train"`` or ``"eval"``, table order."""
        return self._h.agent_names(role)

    def agent_trajectories(self, name: str) -> np.ndarray:
        """Trajectory numbers of an agent."""
        return self._h.agent_trajectories(name)

    def start_positions(self, trajectories: Any = None) -> np.ndarray:
        """(x, y) of the first row of each trajectory (all, or the given trajectory numbers): the
        start states that §4.3.6 groups by."""
        start = self.trajectories["start"]
        if trajectories is not None:
            start = start[np.asarray(trajectories, dtype=np.int64)]
        obs = self.observations
        return np.stack([obs["x"][start], obs["y"][start]], axis=1)

    def __repr__(self) -> str:
        return (f"f1ope.Dataset({self.path!r}: {self.num_trajectories} trajectories, {self.num_rows} rows, "
                f"{len(self.agents)} agents)")


__all__ = ["Dataset"]
