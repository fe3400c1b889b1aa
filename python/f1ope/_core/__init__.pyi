"""f1ope C++ library bindings (use the f1ope package, not this module)"""

from f1ope._core import (
    agents as agents,
    data as data,
    eval as eval,
    map as map,
    nn as nn,
    ope as ope,
    sim as sim
)


def version() -> str:
    """Library version, e.g. '0.1.0'."""

def set_num_threads(n: int) -> None:
    """
    OpenMP threads of the library's parallel loops (like OMP_NUM_THREADS / the CLI's --jobs).
    """

def get_num_threads() -> int:
    """OpenMP threads the library's parallel loops use."""
