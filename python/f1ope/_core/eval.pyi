"""Metrics, methods, benchmark"""

from typing import Annotated

import numpy
from numpy.typing import NDArray


def spearman(truth: Annotated[NDArray[numpy.float64], dict(shape=(None,), device='cpu', writable=False)], estimate: Annotated[NDArray[numpy.float64], dict(shape=(None,), device='cpu', writable=False)]) -> float | None:
    """
    Spearman rank correlation (average ranks for ties, as scipy); None when undefined (constant input).
    """

def regret_at_1(truth: Annotated[NDArray[numpy.float64], dict(shape=(None,), device='cpu', writable=False)], estimate: Annotated[NDArray[numpy.float64], dict(shape=(None,), device='cpu', writable=False)]) -> float:
    """Regret@1 (Eq. 5.3-5.4), absolute, in return units."""

def mae(truth: Annotated[NDArray[numpy.float64], dict(shape=(None,), device='cpu', writable=False)], estimate: Annotated[NDArray[numpy.float64], dict(shape=(None,), device='cpu', writable=False)]) -> float:
    """Mean absolute error (Eq. 5.5)."""
