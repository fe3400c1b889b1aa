"""Every registered OPE method by name (the library's method registry, thesis §4 / Table 5.x).

:func:`methods` lists them with family, settings (type, default, range, doc) and what they need;
:func:`estimate` runs one on a training and an evaluation dataset exactly as ``f1ope_cli estimate
--method NAME --set KEY=VALUE`` does (same settings, same seed: the same numbers); :func:`benchmark`
runs a profile's grid as ``f1ope_cli benchmark``.
"""

from __future__ import annotations

import json
import os
from typing import Any, Iterable, Mapping, Optional, Sequence, Union

import numpy as np

from . import _core
from ._paths import resolve_data_path
from .dataset import Dataset

_eval = _core.eval

PathLike = Union[str, "os.PathLike[str]"]


def methods() -> list[dict[str, Any]]:
    """The method table: one dict per registered method (``name``, ``display``, ``aliases``,
    ``family``, ``doc``, ``needs``, ``settings`` with ``key``, ``type``, ``default``, ``min``, ``max``,
    ``choices``, ``doc``), in report order; the same as ``f1ope_cli methods --json``."""
    return json.loads(_eval.methods_json())["methods"]


def _path(x: Union[Dataset, PathLike, None]) -> str:
    if x is None:
        return ""
    if isinstance(x, Dataset):
        return x.path
    return os.fspath(x)


def _settings(settings: Optional[Mapping[str, Any]]) -> list[tuple[str, str]]:
    out = []
    for k, v in (settings or {}).items():
        if isinstance(v, bool):
            v = "true" if v else "false"
        elif isinstance(v, (list, tuple, np.ndarray)):
            v = ",".join(str(x) for x in v)
        out.append((str(k), str(v)))
    return out


def estimate(method: str, train: Union[Dataset, PathLike, None], eval: Union[Dataset, PathLike], *,
             target: Union[str, Sequence[str], None] = None, reward: str = "progress",
             settings: Optional[Mapping[str, Any]] = None, seed: int = 0, map: Optional[PathLike] = None,
             models: Optional[PathLike] = None) -> dict[str, dict[str, Any]]:
    """Runs a registered method (name, display name or alias: ``"adm5"``, ``"ADM(5)"``, ``"tpdwis"``)
    for the target agents (default: every evaluation agent of ``eval``) and one reward.

    ``settings`` are the method's declared settings by key (``{"mb_steps": 1000, "gamma": 0.99}``; the
    keys of ``f1ope.methods()``, also accepted with a ``params.`` prefix); an unknown key raises
    :class:`f1ope.ConfigError` naming the nearest valid one. Trained artifacts (dynamics / FQE
    models) are trained in-process, or cached under ``models`` (a directory) across calls;
    ``settings={"model": FILE}`` uses a trained file. ``train`` may be ``None`` for methods that do
    not read training data (simulation). Returns ``{agent: {"mean", "std", "ci_low", "ci_high",
    "n_starts", "n_excluded", "status"}}`` in agent order. The GIL is released while it runs."""
    if isinstance(target, str):
        targets = [target]
    else:
        targets = list(target or [])
    return _eval.estimate(method, _path(train), _path(eval), targets, reward, _settings(settings), int(seed),
                          _path(map), _path(models))


def benchmark(profile: PathLike = "quick", data_dir: Optional[PathLike] = None, out: PathLike = "out/benchmark", *,
              overrides: Union[Mapping[str, Any], Iterable[str], None] = None, jobs: int = 1,
              only: Optional[str] = None, quiet: bool = True) -> dict[str, Any]:
    """Runs a benchmark profile (``"quick"``, ``"paper"`` or a YAML path) as ``f1ope_cli benchmark
    --profile P --data-dir D --out O --set K=V ... --jobs J [--only PATTERN]``: cached jobs are
    reused, the report (``report.md``, ``results.json``/``.csv``, plots) is written to ``out`` once
    the grid is complete, and the dataset is built first when ``data_dir`` has none.

    ``overrides`` are ``--set`` pairs (``{"seeds": "0,1", "params.mb_steps": 200}`` or
    ``["seeds=0,1"]``). Returns ``{"stats": {...}, "results": record array}`` with one record per
    (method, reward): method, family, reward, n_seeds and the SRC / Regret@1 / MAE mean and
    population std over seeds (NaN when not scorable)."""
    prof = os.fspath(profile)
    if not prof.endswith((".yaml", ".yml")):
        prof = f"profiles/{prof}.yaml"
    prof = resolve_data_path(prof)
    if overrides is None:
        pairs: list[str] = []
    elif isinstance(overrides, Mapping):
        pairs = [f"{k}={v}" for k, v in _settings(overrides)]
    else:
        pairs = [str(x) for x in overrides]
    r = _eval.benchmark(prof, _path(data_dir), os.fspath(out), pairs, int(jobs), only or "", bool(quiet))
    cells = r["cells"]
    dtype = [("method", object), ("family", object), ("reward", object), ("n_seeds", np.int64)] + [
        (f"{m}_{s}", np.float64) for m in ("src", "regret_at_1", "mae") for s in ("mean", "std")]
    rec = np.array([tuple(c[name] for name, _ in dtype) for c in cells], dtype=dtype).view(np.recarray)
    return {"stats": r["stats"], "results": rec}


__all__ = ["methods", "estimate", "benchmark"]
