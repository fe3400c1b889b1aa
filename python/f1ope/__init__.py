"""f1ope: off-policy evaluation for F1TENTH racing policies (thesis §2-§6), from Python.

A thin layer over the f1ope C++ library: the same functions as ``f1ope_cli`` run, with numpy
arrays in and out. Library errors raise :class:`f1ope.Error` subclasses carrying the error id.

>>> import f1ope
>>> ds = f1ope.Dataset.load("out/data/train.h5")           # columns are numpy views
>>> f1ope.ope.tpdwis(log_ratios, alive, rewards, gamma=0.99)  # IS family on arrays
"""

from __future__ import annotations

from . import _core
from .errors import ConfigError, Error, EstimationError, IoError, ShapeError

_core._set_error_classes(Error, IoError, ConfigError, ShapeError, EstimationError)

from . import agents, metrics, models, ope, worlds  # noqa: E402
from .agents import Agent, Rng  # noqa: E402
from .dataset import Dataset  # noqa: E402
from .maps import Map  # noqa: E402
from .methods import estimate, methods  # noqa: E402
from .models import DynamicsModel, ModelFile, train_dynamics  # noqa: E402
from .worlds import World  # noqa: E402

__version__: str = _core.version()


def set_num_threads(n: int) -> None:
    """OpenMP threads of the library's parallel loops (like ``OMP_NUM_THREADS``); results never
    depend on it."""
    _core.set_num_threads(int(n))


def get_num_threads() -> int:
    return _core.get_num_threads()


__all__ = ["Error", "IoError", "ConfigError", "ShapeError", "EstimationError", "Dataset", "Map", "Agent", "Rng", "World", "DynamicsModel", "ModelFile",
           "train_dynamics", "estimate", "methods", "agents", "metrics", "models", "ope", "worlds",
           "set_num_threads", "get_num_threads", "__version__"]
