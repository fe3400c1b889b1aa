"""Worlds and vehicles"""

from typing import Annotated

import numpy
from numpy.typing import NDArray

import f1ope._core.map


def cone_terminated(scans: Annotated[NDArray[numpy.float32], dict(shape=(None, None), device='cpu', writable=False)]) -> NDArray[numpy.bool_]:
    """
    Eq. 3.5 safety cone on N normalised 54-ray scans (default cone) -> N flags
    """

class World:
    """A batch of cars in one world (`sim` or `real`) on one map"""

    def __init__(self, yaml: str, map: f1ope._core.map.Map, n_cars: int = 1) -> None:
        """
        World YAML (worlds/sim.yaml, worlds/real.yaml) on a map, with n_cars independent cars
        """

    @property
    def n_cars(self) -> int: ...

    @property
    def max_steps(self) -> int: ...

    @property
    def type(self) -> str: ...

    def reset(self, poses: Annotated[NDArray[numpy.float64], dict(shape=(None, None), device='cpu', writable=False)], v0: Annotated[NDArray[numpy.float64], dict(shape=(None,), device='cpu', writable=False)], seeds: Annotated[NDArray[numpy.uint64], dict(shape=(None,), device='cpu', writable=False)]) -> dict:
        """
        Places car i at poses[i] (x, y, theta) with speed v0[i], clock 0, noise streams from seeds[i]; returns the first observations (Table 3.1 dict)
        """

    def step(self, targets: Annotated[NDArray[numpy.float64], dict(shape=(None, None), device='cpu', writable=False)]) -> tuple:
        """
        Submits absolute targets (n_cars x 2) and advances every car one agent period; returns (observations, info) with collision, emission/end times, true poses and the Eq. 3.5 cone flags of the new scans
        """
