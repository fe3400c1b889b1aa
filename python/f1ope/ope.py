"""Importance-sampling estimators on plain arrays (thesis §2.4.3, §4.3), in the SCOPE-RL / OBP style.

Every estimator takes three ``n x H`` arrays (``n`` logged trajectories padded to ``H`` steps):

``log_ratios``
    per-step log importance ratio ``log pi_target(a_t|s_t) - log pi_behaviour(a_t|s_t)`` (Eq. 2.9 in
    log space; ``-inf`` allowed). Values on dead steps are ignored.
``alive``
    boolean mask, ``True`` for the valid steps ``t <= T`` of each trajectory (a non-empty prefix of
    the row), ``False`` after its termination or truncation.
``rewards``
    per-step reward ``r_t``; values on dead steps are ignored.

and returns the estimate of the target policy's discounted return (step ``t`` discounted by
``gamma**t``). Weights are computed in log space in double precision, exactly as ``f1ope_cli
estimate`` computes them: the same library function runs. ``variant="thesis-code"`` reproduces the
thesis authors' code where it deviates from the equations (TPDWIS survival, PHWIS/HPHWIS).

With ``groups=`` (a list of row-index arrays, e.g. from :func:`start_groups`) the estimate is the
§4.3.6 agent estimate: the estimator applied to each start group and averaged over the evaluation
starts, with a bootstrap CI when ``bootstrap > 0``. ``details=True`` returns a dict with the status
(``ok``, ``empty``, ``zero-weight``, ``partial-zero-weight``, ``overflow``), Kish ESS and, with
groups, the per-start results and the bootstrap CI.
"""

from __future__ import annotations

from typing import Any, Optional, Sequence

import numpy as np

from . import _core

_ope = _core.ope

#: Names of the IS methods, as ``f1ope_cli estimate --method`` spells them.
IS_METHODS: tuple[str, ...] = tuple(_ope.IS_METHODS)


def _arrays(log_ratios: Any, alive: Any, rewards: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return (np.asarray(log_ratios, dtype=np.float64), np.asarray(alive, dtype=np.bool_),
            np.asarray(rewards, dtype=np.float64))


def estimate_is(method: str, log_ratios: Any, alive: Any, rewards: Any, gamma: float = 0.99, *,
                variant: str = "equations", t_start: int = 15,
                groups: Optional[Sequence[Any]] = None, bootstrap: int = 0, seed: int = 0,
                level: float = 0.95, details: bool = False) -> Any:
    """IS estimate by method name (one of :data:`IS_METHODS`); see the module doc for the arguments.

    ``t_start`` is PDWIS (Mean)'s first step of the mean rate (§4.3.4). ``bootstrap``/``seed``/``level``
    need ``groups``: resamples of trajectories within each start group (§4.3.6), the same streams as
    ``f1ope_cli estimate --bootstrap B --seed S``.
    """
    lr, al, rw = _arrays(log_ratios, alive, rewards)
    g = None if groups is None else [np.asarray(x, dtype=np.int64).tolist() for x in groups]
    r = _ope.is_estimate(method, lr, al, rw, float(gamma), variant, int(t_start), g, int(bootstrap),
                         int(seed), float(level))
    return r if details else r["value"]


def _method(name: str, doc: str):
    def fn(log_ratios: Any, alive: Any, rewards: Any, gamma: float = 0.99, *, variant: str = "equations",
           groups: Optional[Sequence[Any]] = None, bootstrap: int = 0, seed: int = 0,
           level: float = 0.95, details: bool = False, **kwargs: Any) -> Any:
        return estimate_is(name, log_ratios, alive, rewards, gamma, variant=variant, groups=groups,
                           bootstrap=bootstrap, seed=seed, level=level, details=details, **kwargs)

    fn.__name__ = fn.__qualname__ = name.replace("-", "_") if name != "is" else "ordinary_is"
    fn.__doc__ = doc + "\n\nArguments as in :func:`estimate_is` (module doc)."
    return fn


ordinary_is = _method("is", "Ordinary (trajectory-wise) importance sampling, Eq. 2.11.")
is_ = ordinary_is
pdis = _method("pdis", "Per-decision importance sampling, Eq. 2.12.")
wis = _method("wis", "Trajectory-wise weighted importance sampling, Eq. 2.13-2.14.")
phwis = _method("phwis", "Per-horizon weighted IS, Eq. 4.9-4.10.")
hphwis = _method("hphwis", "Heuristic per-horizon weighted IS, Eq. 4.11.")
pdwis_c = _method("pdwis-c", "Per-decision WIS, ratio held constant after termination (§4.3.4).")
pdwis_mean = _method("pdwis-mean", "Per-decision WIS, mean-rate extension from t_start (§4.3.4); "
                     "pass t_start=15 to change the first step of the mean.")
pdwis_zero = _method("pdwis-zero", "Per-decision WIS over not-yet-terminated trajectories, Eq. 4.13-4.14.")
tpdwis = _method("tpdwis", "Termination-aware per-decision WIS, Eq. 4.15-4.16 (the thesis's estimator).")


def cumulative_log_ratio(log_ratios: Any, alive: Any) -> np.ndarray:
    """c(i,t) = sum_{k<=t} log_ratio(i,k), held constant after T (what Fig. 4.1 plots)."""
    return _ope.cumulative_log_ratio(np.asarray(log_ratios, dtype=np.float64), np.asarray(alive, dtype=np.bool_))


def step_diagnostics(log_ratios: Any, alive: Any, variant: str = "equations") -> dict[str, np.ndarray]:
    """Per-step n_alive, ESS (alive / constant-extended), alive mass, hazard h_t and TPDWIS survival S_t."""
    return _ope.step_diagnostics(np.asarray(log_ratios, dtype=np.float64), np.asarray(alive, dtype=np.bool_),
                                 variant)


def start_groups(train_starts: Any, eval_starts: Any, radius: float = 1.0, min_size: int = 5,
                 fallback: str = "error") -> list[np.ndarray]:
    """For each evaluation start (x, y), the training rows starting within ``radius`` m (§4.3.6).

    ``fallback="nearest"`` uses the ``min_size`` nearest starts when a group is too small;
    ``"error"`` raises :class:`f1ope.EstimationError` naming the start, as the thesis code does.
    """
    return _ope.start_groups(np.asarray(train_starts, dtype=np.float64), np.asarray(eval_starts, dtype=np.float64),
                             float(radius), int(min_size), fallback)


def pad(values: Any, lengths: Any, horizon: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Per-row values stored back to back (episode e covers ``lengths[e]`` rows) -> (``n x H`` array, alive).

    ``values`` may have a trailing dimension (e.g. ``N x 2``); dead steps are 0.
    """
    v = np.asarray(values)
    lengths = np.asarray(lengths, dtype=np.int64)
    h = int(horizon) or int(lengths.max(initial=0))
    alive = np.arange(h)[None, :] < lengths[:, None]
    out = np.zeros((len(lengths), h) + v.shape[1:], dtype=v.dtype)
    out[alive] = v
    return out, alive


__all__ = ["IS_METHODS", "estimate_is", "ordinary_is", "is_", "pdis", "wis", "phwis", "hphwis", "pdwis_c",
           "pdwis_mean", "pdwis_zero", "tpdwis", "cumulative_log_ratio", "step_diagnostics", "start_groups", "pad"]
