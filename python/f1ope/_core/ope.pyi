"""Importance sampling and start groups"""

from collections.abc import Sequence
from typing import Annotated

import numpy
from numpy.typing import NDArray


IS_METHODS: list = ...

def is_estimate(method: str, log_ratios: Annotated[NDArray[numpy.float64], dict(shape=(None, None), device='cpu', writable=False)], alive: Annotated[NDArray[numpy.bool_], dict(shape=(None, None), device='cpu', writable=False)], rewards: Annotated[NDArray[numpy.float64], dict(shape=(None, None), device='cpu', writable=False)], gamma: float, variant: str, t_start: int, groups: Sequence[Sequence[int]] | None, bootstrap: int, seed: int, level: float) -> dict:
    """
    One IS estimate (ope/is/estimators.hpp) of an n x H batch; with groups, the §4.3.6 mean over start groups (and a bootstrap CI when bootstrap > 0).
    """

def cumulative_log_ratio(log_ratios: Annotated[NDArray[numpy.float64], dict(shape=(None, None), device='cpu', writable=False)], alive: Annotated[NDArray[numpy.bool_], dict(shape=(None, None), device='cpu', writable=False)]) -> NDArray[numpy.float64]:
    """
    Cumulative log-ratios c(i,t) (n x H) with the constant extension after T (Fig. 4.1).
    """

def step_diagnostics(log_ratios: Annotated[NDArray[numpy.float64], dict(shape=(None, None), device='cpu', writable=False)], alive: Annotated[NDArray[numpy.bool_], dict(shape=(None, None), device='cpu', writable=False)], variant: str) -> dict:
    """
    Per-step diagnostics t = 0..max T: n_alive, ESS, alive mass, hazard h_t and survival S_t (Eq. 4.16).
    """

def start_groups(train_starts: Annotated[NDArray[numpy.float64], dict(shape=(None, None), device='cpu', writable=False)], eval_starts: Annotated[NDArray[numpy.float64], dict(shape=(None, None), device='cpu', writable=False)], radius: float, min_size: int, fallback: str) -> list:
    """
    Training-trajectory rows starting within `radius` of each evaluation start (§4.3.6).
    """
