"""f1ope.methods() / f1ope.estimate(): every benchmark method by name; one method of each family
equals the CLI (`estimate` for IS, the `benchmark` job for every family) for the same settings and
seed."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import f1ope

from conftest import MAP, run_cli

# Small trainings so the model families finish in seconds (the params keys of a profile).
SETTINGS = {"group_fallback": "nearest", "mb_steps": 30, "mb_hidden": "16,16", "mb_batch": 64,
            "rollout_batch": 64, "fqe_steps": 40, "fqe_hidden": "16,16", "fqe_batch": 32, "fqe_n_actions": 4,
            "dr_n_next_actions": 2, "dr_n_initial_actions": 4}
FAMILY_METHODS = ["tpdwis", "simulation", "nm-mse", "fqe-l2", "dr-wis"]
SEED = 3


@pytest.fixture(scope="module")
def benchmark_jobs(cli: Path, data_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[str, dict]:
    """The CLI benchmark's job results (estimates files) of the five methods, reward progress."""
    tmp = tmp_path_factory.mktemp("bench")
    profile = tmp / "tiny.yaml"
    params = {k: v for k, v in SETTINGS.items() if k != "group_fallback"}
    profile.write_text(
        f"methods: [{', '.join(FAMILY_METHODS)}]\nrewards: [progress]\nseeds: [{SEED}]\n"
        "group_fallback: nearest\nparams:\n" + "".join(f"  {k}: {v}\n" for k, v in params.items()))
    run_cli(cli, "benchmark", "--profile", profile, "--data-dir", data_dir, "--out", tmp / "out", "--set",
            f"map={MAP}", "--jobs", "1", "--quiet")
    jobs = {}
    for f in (tmp / "out" / "jobs").glob("*.json"):
        d = json.loads(f.read_text())["result"]  # a job entry: {"format", "key", "checksum", "result"}
        jobs[d["method"]] = d["agents"]
    assert set(jobs) == set(FAMILY_METHODS)
    return jobs


def test_methods_lists_every_method_with_its_family() -> None:
    ms = f1ope.methods()
    names = [m["name"] for m in ms]
    assert len(names) >= 26 and len(set(names)) == len(names)
    assert {"tpdwis", "adm5", "fqe-dd", "dr-tpdwis", "simulation"} <= set(names)
    fam = {m["name"]: m["family"] for m in ms}
    assert {fam[m] for m in f1ope.ope.IS_METHODS} == {"IS"}
    assert fam["adm5"] == "Model-based" and fam["fqe-dd"] == "FQE" and fam["dr-wis"] == "DR"


@pytest.mark.parametrize("method", FAMILY_METHODS)
def test_estimate_equals_the_cli_benchmark_job(method: str, data_dir: Path, benchmark_jobs) -> None:
    got = f1ope.estimate(method, data_dir / "train.h5", f1ope.Dataset.load(data_dir / "eval.h5"),
                         reward="progress", settings=SETTINGS, seed=SEED, map=MAP)
    want = benchmark_jobs[method]
    assert list(got) == list(want)
    for agent, e in want.items():
        assert got[agent]["mean"] == e["mean"], (method, agent)  # exact: the same job function
        assert got[agent]["status"] == e.get("status", "ok")


def test_is_estimate_equals_the_cli_estimate(cli: Path, data_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "tpdwis.json"
    run_cli(cli, "estimate", "--method", "tpdwis", "--data", data_dir / "train.h5", "--eval", data_dir / "eval.h5",
            "--all-eval", "--reward", "progress", "--map", MAP, "--group-fallback", "nearest", "--out", out)
    want = json.loads(out.read_text())["agents"]
    name = next(iter(want))
    got = f1ope.estimate("tpdwis", data_dir / "train.h5", data_dir / "eval.h5", target=name,
                         settings={"group_fallback": "nearest"}, map=MAP)
    assert got[name]["mean"] == want[name]["mean"]


def test_unknown_method_raises_with_the_id(data_dir: Path) -> None:
    with pytest.raises(f1ope.ConfigError) as e:
        f1ope.estimate("no-such-method", data_dir / "train.h5", data_dir / "eval.h5", map=MAP)
    assert e.value.id.startswith("eval.E")
