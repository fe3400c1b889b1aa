"""f1ope.ope: every IS method on arrays equals `f1ope_cli estimate` exactly; closed-form checks."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import f1ope

from conftest import MAP, run_cli

GROUPING = {"radius": 1.0, "min_size": 5, "fallback": "nearest"}


@pytest.fixture(scope="module")
def datasets(data_dir: Path) -> tuple[f1ope.Dataset, f1ope.Dataset]:
    return f1ope.Dataset.load(data_dir / "train.h5"), f1ope.Dataset.load(data_dir / "eval.h5")


@pytest.fixture(scope="module")
def cli_estimates(cli: Path, data_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[str, dict]:
    out = tmp_path_factory.mktemp("est")
    res = {}
    for m in f1ope.ope.IS_METHODS:
        path = out / f"{m}.json"
        run_cli(cli, "estimate", "--method", m, "--data", data_dir / "train.h5", "--eval", data_dir / "eval.h5",
                "--all-eval", "--reward", "progress", "--map", MAP, "--radius", "1.0", "--min-group", "5",
                "--group-fallback", "nearest", "--out", path)
        res[m] = json.loads(path.read_text())["agents"]
    return res


def _target_arrays(train: f1ope.Dataset, eval_ds: f1ope.Dataset, name: str, track: f1ope.Map):
    """The IS inputs of one target, computed in Python from the dataset's arrays."""
    agent = f1ope.Agent(name, map=track)
    target = agent.log_prob(train, None, train.actions)
    log_ratio = target.sum(axis=1) - train.log_probs.sum(axis=1)  # Eq. 2.9 in log space
    lengths = train.trajectories["length"]
    lr, alive = f1ope.ope.pad(log_ratio, lengths)
    rw, _ = f1ope.ope.pad(train.rewards["progress"], lengths)
    groups = f1ope.ope.start_groups(train.start_positions(),
                                    eval_ds.start_positions(eval_ds.agent_trajectories(name)), **GROUPING)
    return lr, alive, rw, groups


@pytest.mark.parametrize("method", list(f1ope.ope.IS_METHODS))
def test_every_is_method_on_arrays_equals_the_cli(method: str, datasets, cli_estimates) -> None:
    train, eval_ds = datasets
    track = f1ope.Map.load(MAP)
    fn = getattr(f1ope.ope, method.replace("-", "_") if method != "is" else "ordinary_is")
    cli = cli_estimates[method]
    assert set(cli) == set(eval_ds.agent_names("eval"))
    for name in eval_ds.agent_names("eval"):
        lr, alive, rw, groups = _target_arrays(train, eval_ds, name, track)
        r = fn(lr, alive, rw, gamma=0.99, groups=groups, details=True)
        want = cli[name]["mean"]
        if want is None:  # overflow is written as null
            assert r["status"] == "overflow"
        else:
            assert r["value"] == want, (name, r["value"], want)  # exact: the same library code runs
        assert r["n_starts"] == cli[name]["n_starts"]
        assert r["status"] == cli[name]["status"]


def _closed_form_batch():
    rng = np.random.default_rng(3)
    n, h = 6, 9
    lengths = np.array([9, 4, 7, 1, 9, 5])
    alive = np.arange(h)[None, :] < lengths[:, None]
    lr = np.where(alive, rng.normal(0, 0.3, (n, h)), 0.0)
    rw = np.where(alive, rng.uniform(0, 1, (n, h)), 0.0)
    return lr, alive, rw, lengths


def test_is_pdis_wis_match_their_equations() -> None:
    lr, alive, rw, lengths = _closed_form_batch()
    g = 0.95
    disc = g ** np.arange(lr.shape[1])
    w_t = np.exp(np.cumsum(lr, axis=1)) * alive             # per-step cumulative weights, 0 after T
    w = np.exp(lr.sum(axis=1))                               # trajectory weights p_{1:T}
    ret = (rw * disc * alive).sum(axis=1)
    assert f1ope.ope.ordinary_is(lr, alive, rw, g) == pytest.approx(np.mean(w * ret), rel=1e-12)   # Eq. 2.11
    assert f1ope.ope.pdis(lr, alive, rw, g) == pytest.approx((w_t * rw * disc).sum() / len(w), rel=1e-12)  # Eq. 2.12
    assert f1ope.ope.wis(lr, alive, rw, g) == pytest.approx((w * ret).sum() / w.sum(), rel=1e-12)  # Eq. 2.13-2.14


def test_pdwis_zero_matches_eq_4_14() -> None:
    lr, alive, rw, _ = _closed_form_batch()
    g = 0.9
    w_t = np.exp(np.cumsum(lr, axis=1)) * alive
    want = sum(g ** t * (w_t[:, t] * rw[:, t]).sum() / w_t[:, t].sum() for t in range(lr.shape[1]))
    assert f1ope.ope.pdwis_zero(lr, alive, rw, g) == pytest.approx(want, rel=1e-12)


def test_zero_ratios_give_the_mean_return() -> None:
    _, alive, rw, _ = _closed_form_batch()
    zero = np.zeros_like(rw)
    mean_return = (rw * alive * 0.99 ** np.arange(rw.shape[1])).sum(axis=1).mean()
    for m in ["is", "pdis", "wis", "pdwis-c"]:
        assert f1ope.ope.estimate_is(m, zero, alive, rw) == pytest.approx(mean_return, rel=1e-12), m


def test_details_bootstrap_and_diagnostics() -> None:
    lr, alive, rw, _ = _closed_form_batch()
    r = f1ope.ope.tpdwis(lr, alive, rw, details=True)
    assert r["status"] == "ok" and r["n"] == 6 and 1.0 <= r["ess"] <= 6.0
    groups = [np.arange(6), np.array([0, 1, 2, 3])]
    b = f1ope.ope.tpdwis(lr, alive, rw, groups=groups, bootstrap=50, seed=1, details=True)
    assert b["ci_low"] <= b["value"] <= b["ci_high"] and len(b["samples"]) == 50
    b2 = f1ope.ope.tpdwis(lr, alive, rw, groups=groups, bootstrap=50, seed=1, details=True)
    np.testing.assert_array_equal(b["samples"], b2["samples"])
    d = f1ope.ope.step_diagnostics(lr, alive)
    np.testing.assert_array_equal(d["n_alive"], alive.sum(axis=0))
    assert d["survival"][0] == 1.0


def test_bad_alive_masks_raise_with_ids() -> None:
    lr, alive, rw, _ = _closed_form_batch()
    holes = alive.copy()
    holes[0, 3] = False
    with pytest.raises(f1ope.ConfigError) as e:
        f1ope.ope.tpdwis(lr, holes, rw)
    assert e.value.id == "python.E1102"
    empty = alive.copy()
    empty[1] = False
    with pytest.raises(f1ope.ConfigError) as e:
        f1ope.ope.tpdwis(lr, empty, rw)
    assert e.value.id == "python.E1103"
    with pytest.raises(f1ope.ShapeError) as e:
        f1ope.ope.tpdwis(lr[:, :5], alive, rw)
    assert e.value.id == "python.E1101"
    with pytest.raises(f1ope.ConfigError) as e:
        f1ope.ope.tpdwis(lr, alive, rw, variant="nope")
    assert e.value.id == "ope.E011"
