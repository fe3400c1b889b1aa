"""Every OPE method of the benchmark by name (thesis §4, Tables 5.x).

:func:`estimate` runs one method on a training and an evaluation dataset through the library's
method dispatch (``eval::run_method``), the function ``f1ope_cli benchmark`` runs for each of its
jobs: the same settings and seed give the benchmark's numbers. :func:`methods` lists the names
with their family.
"""

from __future__ import annotations

import os
from typing import Any, Mapping, Optional, Sequence, Union

import numpy as np

from . import _core
from ._paths import resolve_data_path
from .dataset import Dataset

_eval = _core.eval

PathLike = Union[str, "os.PathLike[str]"]

#: Top-level keys of a benchmark configuration; every other setting is a method setting (``params.``).
TOP_LEVEL_SETTINGS = ("gamma", "variant", "radius", "min_group", "group_fallback", "t_start", "bootstrap", "world")


def methods() -> list[dict[str, Any]]:
    """Every method name the library dispatches, with its thesis family (``IS``, ``Model-based``,
    ``FQE``, ``DR``, ``Simulation``)."""
    return _eval.methods()


def _path(x: Union[Dataset, PathLike, None]) -> str:
    if x is None:
        return ""
    if isinstance(x, Dataset):
        return x.path
    return os.fspath(x)


def _text(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (list, tuple, np.ndarray)):
        return ",".join(str(x) for x in v)
    return str(v)


def overrides(settings: Optional[Mapping[str, Any]]) -> list[str]:
    """``benchmark --set`` pairs of a settings dict: top-level keys as they are, method settings
    (``mb_steps``, ``fqe_hidden``, ...) under ``params.``; a relative ``world`` is looked up among the
    bundled data files."""
    out = []
    settings = dict(settings or {})
    settings.setdefault("world", "worlds/real.yaml")
    for k, v in settings.items():
        k = str(k)
        if k == "world":
            v = resolve_data_path(v)
        key = k if (k in TOP_LEVEL_SETTINGS or k.startswith("params.")) else f"params.{k}"
        out.append(f"{key}={_text(v)}")
    return out


def estimate(method: str, train: Union[Dataset, PathLike], eval: Union[Dataset, PathLike], *,
             target: Union[str, Sequence[str], None] = None, reward: str = "progress",
             settings: Optional[Mapping[str, Any]] = None, seed: int = 0, map: Optional[PathLike] = None,
             models: Optional[PathLike] = None) -> dict[str, dict[str, Any]]:
    """Runs a method by name (``"tpdwis"``, ``"adm5"``, ``"fqe-dd"``, ``"dr-tpdwis"``, ``"simulation"``;
    see :func:`methods`) for the target agents (default: every evaluation agent of ``eval``) and one
    reward, as one benchmark job per target with job seed ``seed``.

    ``settings`` are the benchmark's settings by key: top-level ones (``gamma``, ``variant``,
    ``radius``, ``min_group``, ``group_fallback``, ``t_start``, ``bootstrap``, ``world``) and method
    settings (``mb_steps``, ``mb_hidden``, ``fqe_steps``, ``rollout_*`` ...: the ``params.`` keys of
    ``profiles/*.yaml``, docs/benchmark.md). Models (dynamics, FQE) are trained in-process with those
    settings, or found under ``models`` (a directory, the benchmark's ``<out>/models``) when given.
    ``map`` is the map of the Pure Pursuit racelines (default: the dataset's). Returns ``{agent:
    {"mean", "std", "ci_low", "ci_high", "n_starts", "n_excluded", "status"}}``; the GIL is released
    while it runs."""
    targets = [target] if isinstance(target, str) else list(target or [])
    return _eval.estimate(method, _path(train), _path(eval), targets, reward, overrides(settings), int(seed),
                          _path(map), _path(models))


__all__ = ["methods", "estimate", "overrides", "TOP_LEVEL_SETTINGS"]
