"""f1ope.metrics: SRC / Regret@1 / MAE of §5.1 against hand-computed values; bootstrap CIs."""

from __future__ import annotations

import numpy as np
import pytest

import f1ope


def test_spearman_with_ties_uses_average_ranks() -> None:
    truth = [1.0, 2.0, 3.0, 4.0]
    est = [10.0, 20.0, 20.0, 40.0]  # ranks 1, 2.5, 2.5, 4
    r = np.array([1, 2.5, 2.5, 4])
    want = np.corrcoef(np.arange(1, 5), r)[0, 1]
    assert f1ope.metrics.spearman(truth, est) == pytest.approx(want, rel=1e-14)
    assert f1ope.metrics.spearman(truth, [4, 3, 2, 1]) == pytest.approx(-1.0)
    assert f1ope.metrics.spearman(truth, [5, 5, 5, 5]) is None


def test_regret_and_mae() -> None:
    truth = np.array([3.0, 7.0, 5.0])
    est = np.array([9.0, 1.0, 2.0])  # ranks agent 0 first: true 3 vs best 7
    assert f1ope.metrics.regret_at_1(truth, est) == 4.0
    assert f1ope.metrics.mae(truth, est) == pytest.approx((6 + 6 + 3) / 3)


def test_metric_errors_carry_ids() -> None:
    with pytest.raises(f1ope.ShapeError) as e:
        f1ope.metrics.mae([1, 2], [1, 2, 3])
    assert e.value.id == "eval.E001"
    with pytest.raises(f1ope.EstimationError) as e:
        f1ope.metrics.spearman([1.0], [2.0])
    assert e.value.id == "eval.E002"


def test_bootstrap_ci_is_reproducible_and_brackets_the_value() -> None:
    rng = np.random.default_rng(0)
    truth = rng.normal(size=15)
    est = truth + rng.normal(scale=0.3, size=15)
    a = f1ope.metrics.bootstrap_ci(truth, est, "mae", n_resamples=300, seed=4)
    b = f1ope.metrics.bootstrap_ci(truth, est, "mae", n_resamples=300, seed=4)
    np.testing.assert_array_equal(a["samples"], b["samples"])
    assert a["ci_low"] <= a["value"] <= a["ci_high"]
    s = f1ope.metrics.bootstrap_ci(truth, est, "spearman", n_resamples=200, seed=1)
    assert len(s["samples"]) + s["n_undefined"] == 200 and -1 <= s["ci_low"] <= s["ci_high"] <= 1
