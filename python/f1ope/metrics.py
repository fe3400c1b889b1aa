"""OPE metrics of thesis §5.1 on arrays of per-agent values (ground truth vs estimate)."""

from __future__ import annotations

from typing import Any, Optional

import numpy as np

from . import _core

_eval = _core.eval


def _pair(truth: Any, estimate: Any) -> tuple[np.ndarray, np.ndarray]:
    return np.asarray(truth, dtype=np.float64), np.asarray(estimate, dtype=np.float64)


def spearman(truth: Any, estimate: Any) -> Optional[float]:
    """Spearman rank correlation (SRC; average ranks for ties, as scipy.stats.spearmanr).

    ``None`` when undefined (a constant input). Needs >= 2 agents.
    """
    return _eval.spearman(*_pair(truth, estimate))


def regret_at_1(truth: Any, estimate: Any) -> float:
    """Regret@1 (Eq. 5.3-5.4): true value of the best agent minus that of the agent ranked first."""
    return _eval.regret_at_1(*_pair(truth, estimate))


def mae(truth: Any, estimate: Any) -> float:
    """Mean absolute error (Eq. 5.5)."""
    return _eval.mae(*_pair(truth, estimate))


_METRICS = {"spearman": spearman, "regret_at_1": regret_at_1, "mae": mae}


def bootstrap_ci(truth: Any, estimate: Any, metric: str = "spearman", n_resamples: int = 1000, seed: int = 0,
                 level: float = 0.95) -> dict[str, Any]:
    """Percentile bootstrap CI of a metric over agents: ``n_resamples`` draws of the agents with
    replacement (numpy ``default_rng(seed)``), the metric on each, and the ``(1 - level)/2`` and
    ``(1 + level)/2`` percentiles (numpy's linear interpolation). Resamples where the metric is
    undefined (SRC of a constant draw) are left out and counted in ``n_undefined``.

    Returns ``{"value", "ci_low", "ci_high", "std", "samples", "n_undefined"}``."""
    t, e = _pair(truth, estimate)
    fn = _METRICS[metric]
    rng = np.random.default_rng(seed)
    samples, undefined = [], 0
    for _ in range(int(n_resamples)):
        idx = rng.integers(0, len(t), len(t))
        v = fn(t[idx], e[idx])
        if v is None:
            undefined += 1
        else:
            samples.append(v)
    arr = np.asarray(samples, dtype=np.float64)
    lo, hi = (np.percentile(arr, [50 * (1 - level), 50 * (1 + level)]) if arr.size else (np.nan, np.nan))
    return {"value": fn(t, e), "ci_low": float(lo), "ci_high": float(hi),
            "std": float(arr.std()) if arr.size else float("nan"), "samples": arr, "n_undefined": undefined}


__all__ = ["spearman", "regret_at_1", "mae", "bootstrap_ci"]
