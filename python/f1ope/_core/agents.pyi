"""Stochastic FTG / Pure Pursuit agents"""

from typing import Annotated

import numpy
from numpy.typing import NDArray

import f1ope._core.map


class Rng:
    """Deterministic xoshiro256++ generator of the library (core/rng.hpp)"""

    def __init__(self, seed: int = 0) -> None: ...

    @property
    def seed(self) -> int: ...

    def uniform(self) -> float:
        """Uniform in [0, 1)"""

    def normal(self) -> float:
        """Standard normal"""

def derive_seed(base: int, index: int) -> int:
    """Child seed of stream `index` (how the library seeds parallel work)"""

def absolute_command(prev_action: Annotated[NDArray[numpy.float64], dict(shape=(None, None), device='cpu', writable=False)], delta: Annotated[NDArray[numpy.float64], dict(shape=(None, None), device='cpu', writable=False)]) -> NDArray[numpy.float64]:
    """
    The absolute command (N x 2) a delta action produces (§4.1.3): steer = prev + delta, speed clipped
    """

def thesis_eval_agent_names() -> list[str]:
    """The 15 evaluation agents of the thesis"""

def canonical_name(name_or_yaml: str) -> str:
    """Canonical thesis-style name of an agent name string or YAML spec file"""

class Agent:
    """A stochastic FTG / Pure Pursuit agent (§3.2) with exact log-densities"""

    def __init__(self, spec: str, map: f1ope._core.map.Map | None = None) -> None:
        """
        From a thesis agent name string or a YAML spec file; Pure Pursuit agents need the map of their raceline (a ConfigError without it).
        """

    @property
    def name(self) -> str: ...

    @property
    def spec(self) -> object: ...

    def log_prob(self, obs: object, prev_action: Annotated[NDArray[numpy.float64], dict(shape=(None, None), device='cpu', writable=False)] | None, action: Annotated[NDArray[numpy.float64], dict(shape=(None, None), device='cpu', writable=False)]) -> NDArray[numpy.float64]:
        """
        Per-dim log densities (N x 2 [steer, speed]) of delta actions: -inf outside the feasible interval, 0 for a point-mass dim
        """

    def mean(self, obs: object, prev_action: Annotated[NDArray[numpy.float64], dict(shape=(None, None), device='cpu', writable=False)] | None = None) -> NDArray[numpy.float64]:
        """Mode of the policy: delta actions mu (N x 2)"""

    def targets(self, obs: object, prev_action: Annotated[NDArray[numpy.float64], dict(shape=(None, None), device='cpu', writable=False)] | None = None) -> NDArray[numpy.float64]:
        """
        Deterministic absolute targets of the controller (N x 2 [steer rad, speed m/s])
        """

    def sample(self, obs: object, rng: Rng, prev_action: Annotated[NDArray[numpy.float64], dict(shape=(None, None), device='cpu', writable=False)] | None = None) -> tuple:
        """
        Draws delta actions (N x 2) and their per-dim log-probs; rng is consumed row by row
        """
