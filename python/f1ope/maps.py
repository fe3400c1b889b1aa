"""Maps: the occupancy grid, centerline and racelines of a track; lidar scans and renders as numpy."""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from . import _core
from ._paths import resolve_data_path


class Map:
    """A track loaded from a map_server YAML (``maps/lab_circuit/lab_circuit.yaml`` is bundled)."""

    def __init__(self, handle: Any) -> None:
        self._h = handle

    @classmethod
    def load(cls, yaml: str | os.PathLike) -> "Map":
        """Loads a map YAML; a relative path that does not exist in the working directory is looked
        up among the data files installed with the package."""
        return cls(_core.map.Map.load(resolve_data_path(yaml)))

    @property
    def yaml(self) -> str:
        return self._h.yaml

    @property
    def hash(self) -> str:
        """The content hash datasets record (a dataset refuses a changed map)."""
        return self._h.hash

    @property
    def raceline_names(self) -> list[str]:
        return self._h.raceline_names

    def raceline(self, name: str) -> dict[str, np.ndarray]:
        """``x``, ``y`` [m] and speed profile ``v`` [m/s] of a raceline (``centerline``, ``raceline1``..``8``)."""
        return self._h.raceline(name)

    @property
    def centerline(self) -> dict[str, Any]:
        return self._h.centerline

    def start_points(self, n: int = 10) -> np.ndarray:
        """``n x 3`` start poses (x, y, theta) evenly spaced along the centerline (§3.3)."""
        return self._h.start_points(n)

    def progress(self, xy: Any) -> np.ndarray:
        """Track progress in [0, 1) of ``N x 2`` points."""
        return self._h.progress(np.asarray(xy, dtype=np.float64))

    @property
    def occupancy(self) -> np.ndarray:
        """Cells (0 free, 100 occupied, 255 unknown), row 0 at the map origin (bottom)."""
        return self._h.occupancy

    @property
    def geometry(self) -> dict[str, Any]:
        return self._h.geometry

    def scan(self, poses: Any, beams: int = 1080, angle_min_deg: float = -135.0, angle_increment_deg: float = 0.25,
             max_range: float = 30.0, noise_std: float = 0.0, seed: int = 0, preprocess: bool = False,
             caster: str = "raymarch") -> np.ndarray:
        """Lidar ranges (``N x beams`` float32, metres) from ``N x 3`` poses; ``preprocess=True`` returns
        the 54 normalised rays of Table 3.1 that agents read."""
        p = np.atleast_2d(np.asarray(poses, dtype=np.float64))
        return self._h.scan(p, beams, angle_min_deg, angle_increment_deg, max_range, noise_std, seed, preprocess,
                            caster)

    def render(self, scale: int = 4, centerline: bool = True, racelines: bool = True, start_points: bool = True,
               legend: bool = True, title: str = "") -> np.ndarray:
        """The picture of ``f1ope_cli map render`` as an ``H x W x 3`` uint8 RGB array (``plt.imshow``)."""
        return self._h.render(scale, centerline, racelines, start_points, legend, title)

    def __repr__(self) -> str:
        return f"f1ope.Map({self.yaml!r})"


__all__ = ["Map"]
