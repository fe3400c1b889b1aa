"""Import real-car logs into f1ope's dataset format and export datasets to other tools.

* ``import_rosbag2``: ROS 2 bags (sqlite3 / MCAP) of the F1TENTH stack;
* ``import_thesis_zarr``: the thesis's real-world dataset (zarr v2);
* ``export_rosbag2``, ``export_minari``: an f1ope dataset as a bag / a Minari dataset.

Command line: ``f1ope-import`` or ``python -m f1ope.io`` (docs/importing.md).
"""
from .errors import IoFormatError
from .minari_export import export_minari
from .rosbag_export import export_rosbag2
from .rosbag_import import import_rosbag2
from .zarr_import import import_thesis_zarr

__all__ = ["IoFormatError", "import_rosbag2", "import_thesis_zarr", "export_rosbag2", "export_minari"]
