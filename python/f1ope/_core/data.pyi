"""Datasets"""

from typing import Annotated

import numpy
from numpy.typing import NDArray

import f1ope._core.map


class Dataset:
    """A loaded f1ope dataset (train.h5 / eval.h5); columns are numpy views"""

    @staticmethod
    def load(path: str) -> Dataset:
        """
        Reads an f1ope HDF5 dataset (IoError naming the file and field when it is missing, corrupt or foreign).
        """

    def save(self, path: str, compression_level: int = 4) -> None:
        """Writes the dataset atomically (same bytes as the CLI)."""

    @property
    def path(self) -> str: ...

    @property
    def num_rows(self) -> int: ...

    @property
    def num_trajectories(self) -> int: ...

    @property
    def observations(self) -> dict:
        """Table 3.1 observation columns (views), one row per step"""

    @property
    def actions(self) -> Annotated[NDArray[numpy.float64], dict(writable=False)]:
        """N x 2 delta actions [d_steer rad, d_speed m/s] (view)"""

    @property
    def actions_absolute(self) -> Annotated[NDArray[numpy.float64], dict(writable=False)]:
        """N x 2 absolute commands [steer rad, speed m/s] (view)"""

    @property
    def log_probs(self) -> Annotated[NDArray[numpy.float64], dict(writable=False)]:
        """N x 2 behaviour log-densities per dim [steer, speed] (view)"""

    @property
    def terminals(self) -> Annotated[NDArray[numpy.uint8], dict(writable=False)]:
        """uint8, 1 on the last row of a crash / safety-stopped trajectory (view)"""

    @property
    def timeouts(self) -> Annotated[NDArray[numpy.uint8], dict(writable=False)]:
        """uint8, 1 on the last row of a truncated trajectory (view)"""

    @property
    def rewards(self) -> dict:
        """The four §3.1.2 rewards per row (views)"""

    @property
    def trajectory_id(self) -> Annotated[NDArray[numpy.int32], dict(writable=False)]: ...

    @property
    def agent_id(self) -> Annotated[NDArray[numpy.int32], dict(writable=False)]: ...

    @property
    def start_index(self) -> Annotated[NDArray[numpy.int32], dict(writable=False)]: ...

    @property
    def t_state(self) -> Annotated[NDArray[numpy.float64], dict(writable=False)]: ...

    @property
    def t_action(self) -> Annotated[NDArray[numpy.float64], dict(writable=False)]: ...

    @property
    def true_pose(self) -> Annotated[NDArray[numpy.float64], dict(writable=False)]:
        """N x 3 ground-truth (x, y, theta) (view)"""

    @property
    def agents(self) -> list:
        """The agents table (one dict per agent, table order)"""

    @property
    def trajectory_table(self) -> dict:
        """
        Per-trajectory index: start row, length, terminal, end (0 truncated, 1 cone safety, 2 collision, 3 intervention), agent_id, start_index
        """

    @property
    def metadata(self) -> dict:
        """File-level attributes"""

    def load_map(self, override_path: str = '') -> f1ope._core.map.Map:
        """
        The map the dataset was collected on (or override_path), checked against the recorded content hash (a ConfigError when the map changed since the collection)
        """

    def agent_names(self, role: str) -> list[str]:
        """Agents with role 'train' or 'eval', table order"""

    def agent_trajectories(self, name: str) -> NDArray[numpy.int64]:
        """Trajectory numbers of an agent (ConfigError if unknown)"""
