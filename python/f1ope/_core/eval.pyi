"""Metrics, methods, benchmark"""

from collections.abc import Sequence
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

def estimate(method: str, train: str, eval: str, targets: Sequence[str], reward: str, overrides: Sequence[str], seed: int, map: str, models: str) -> dict:
    """
    Estimates of target agents by a benchmark method (eval::run_method), one job per target
    """

def methods() -> list:
    """Every method the benchmark dispatches, with its thesis family (§5.3)"""
