"""Maps, tracks, lidar"""

from typing import Annotated

import numpy
from numpy.typing import NDArray


class Map:
    """A track: occupancy grid, distance field, centerline and racelines"""

    @staticmethod
    def load(yaml: str) -> Map:
        """
        Loads a map_server YAML with its centerline and racelines (map.E1xx on bad files).
        """

    @property
    def yaml(self) -> str: ...

    @property
    def hash(self) -> str:
        """Content hash a dataset records (a changed map is refused)"""

    @property
    def raceline_names(self) -> list[str]: ...

    def raceline(self, name: str) -> dict:
        """Raceline points x, y [m] and speed profile v [m/s]"""

    @property
    def centerline(self) -> dict:
        """Centerline points, arc length and widths [m]"""

    def start_points(self, n: int = 10) -> NDArray[numpy.float64]:
        """n start poses (x, y, theta) evenly spaced along the centerline (§3.3)"""

    def progress(self, xy: Annotated[NDArray[numpy.float64], dict(shape=(None, None), device='cpu', writable=False)]) -> NDArray[numpy.float64]:
        """Track progress in [0, 1) of N points (x, y)"""

    @property
    def occupancy(self) -> NDArray[numpy.uint8]:
        """
        Occupancy per cell (0 free, 100 occupied, 255 unknown), rows from the bottom (row 0 = origin)
        """

    @property
    def geometry(self) -> dict: ...

    def scan(self, poses: Annotated[NDArray[numpy.float64], dict(shape=(None, None), device='cpu', writable=False)], beams: int = 1080, angle_min_deg: float = -135.0, angle_increment_deg: float = 0.25, max_range: float = 30.0, noise_std: float = 0.0, seed: int = 0, preprocess: bool = False, caster: str = 'raymarch') -> NDArray[numpy.float32]:
        """
        Lidar ranges [m] (N x beams, float32) from N poses (x, y, theta), beam i at car-frame angle angle_min + i * increment (default: the car's 1080-beam Hokuyo fan, §3.1.1); preprocess=True gives the 54 normalised rays of Table 3.1 (needs >= 1061 beams)
        """

    def render(self, scale: int = 4, centerline: bool = True, racelines: bool = True, start_points: bool = True, legend: bool = True, title: str = '') -> NDArray[numpy.uint8]:
        """
        The map render of `f1ope_cli map render` as an H x W x 3 uint8 RGB image (plt.imshow-ready)
        """
