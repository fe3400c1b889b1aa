"""Stochastic agents of thesis §3.2 (Follow-the-Gap, Pure Pursuit) on batches of observations.

An observation batch is a :class:`f1ope.Dataset` (its own rows, no copy) or a dict of arrays with the
Table 3.1 keys (``scans`` N x 54, ``x``, ``y``, ``theta``, ``vx``, ``vy``, ``omega``, ``prev_steer``,
``prev_speed``, ``timestep``); an agent reads only what its family needs. ``prev_action`` (N x 2
[steer, speed]) replaces the previous absolute command of the observations when given.
"""

from __future__ import annotations

import os
from typing import Any, Optional

import numpy as np

from . import _core
from ._paths import resolve_data_path
from .dataset import Dataset
from .maps import Map

Rng = _core.agents.Rng
derive_seed = _core.agents.derive_seed


def _obs(obs: Any) -> Any:
    if isinstance(obs, Dataset):
        return obs._h
    if isinstance(obs, dict):
        return obs
    raise TypeError("obs: expected an f1ope.Dataset or a dict of observation arrays")


def _pair(a: Any) -> Optional[np.ndarray]:
    return None if a is None else np.atleast_2d(np.asarray(a, dtype=np.float64))


class Agent:
    """An agent from a thesis name string (``StochasticContinousFTGAgent_...``, ``pure_pursuit2_...``) or
    a YAML spec file (``agents/*.yaml``). Pure Pursuit agents follow a raceline of ``map`` (a
    :class:`Map` or a map YAML path)."""

    def __init__(self, spec: str | os.PathLike, map: Map | str | os.PathLike | None = None) -> None:
        spec = os.fspath(spec)
        if spec.endswith((".yaml", ".yml")):
            spec = resolve_data_path(spec)
        if map is not None and not isinstance(map, Map):
            map = Map.load(map)
        self.map = map
        self._a = _core.agents.Agent(spec, map._h if map is not None else None)

    @classmethod
    def for_dataset(cls, spec: str, dataset: Dataset, map: str | os.PathLike | None = None) -> "Agent":
        """The agent on the map ``dataset`` was collected on (checked against its content hash), or
        on ``map`` when given."""
        return cls(spec, Map(dataset._h.load_map(os.fspath(map) if map is not None else "")))

    @property
    def name(self) -> str:
        """Canonical thesis-style name."""
        return self._a.name

    @property
    def spec(self) -> dict[str, Any]:
        return self._a.spec

    def log_prob(self, obs: Any, prev_action: Any, action: Any) -> np.ndarray:
        """Exact per-dim log-densities (N x 2 [steer, speed]) of delta actions ``action`` (N x 2)."""
        return self._a.log_prob(_obs(obs), _pair(prev_action), _pair(action))

    def log_prob_sum(self, obs: Any, prev_action: Any, action: Any) -> np.ndarray:
        """``log pi(a|s)`` summed over the two dims (N)."""
        return self.log_prob(obs, prev_action, action).sum(axis=1)

    def mean(self, obs: Any, prev_action: Any = None) -> np.ndarray:
        """The mode of the policy: delta actions mu (N x 2)."""
        return self._a.mean(_obs(obs), _pair(prev_action))

    def targets(self, obs: Any, prev_action: Any = None) -> np.ndarray:
        """The controller's deterministic absolute targets (N x 2 [steer rad, speed m/s])."""
        return self._a.targets(_obs(obs), _pair(prev_action))

    def sample(self, obs: Any, rng: Any, prev_action: Any = None) -> tuple[np.ndarray, np.ndarray]:
        """Draws delta actions and their per-dim log-probs; ``rng`` is an :class:`Rng` or an int seed."""
        if not isinstance(rng, Rng):
            rng = Rng(int(rng))
        return self._a.sample(_obs(obs), rng, _pair(prev_action))

    def __repr__(self) -> str:
        return f"f1ope.Agent({self.name!r})"


def thesis_eval_agent_names() -> list[str]:
    """The 15 evaluation agents of the thesis, in its order."""
    return _core.agents.thesis_eval_agent_names()


__all__ = ["Agent", "Rng", "derive_seed", "thesis_eval_agent_names"]
