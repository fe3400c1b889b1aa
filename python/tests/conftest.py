"""Shared fixtures: the repository root, the C++ CLI to compare against, a small dataset built by it.

The CLI is ``$F1OPE_CLI`` or ``<repo>/build/f1ope_cli``. Without it the comparison tests skip with a
message, unless ``F1OPE_REQUIRE_CLI=1`` (as ``.ci/test`` sets), where a missing CLI is a failure.
``F1OPE_TEST_DATA_DIR`` may name an existing dataset directory (train.h5, eval.h5,
ground_truth.json) to use instead of building the small one.
"""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
MAP = REPO / "maps" / "lab_circuit" / "lab_circuit.yaml"
REAL_WORLD = REPO / "worlds" / "real.yaml"


def _cli_path() -> Path:
    return Path(os.environ.get("F1OPE_CLI", REPO / "build" / "f1ope_cli"))


@pytest.fixture(scope="session")
def cli() -> Path:
    path = _cli_path()
    if not path.is_file():
        msg = f"f1ope_cli not found at {path} (build it, or set F1OPE_CLI)"
        if os.environ.get("F1OPE_REQUIRE_CLI") == "1":
            pytest.fail(msg)
        pytest.skip(msg)
    return path


def run_cli(cli: Path, *args: str, cwd: Path = REPO) -> str:
    r = subprocess.run([str(cli), *map(str, args)], cwd=cwd, capture_output=True, text=True)
    if r.returncode != 0:
        raise AssertionError(f"f1ope_cli {' '.join(map(str, args))} failed ({r.returncode}):\n{r.stdout}\n{r.stderr}")
    return r.stdout


@pytest.fixture(scope="session")
def data_dir(cli: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A small benchmark dataset of the bundled track in the `real` world (seed 0, scale 0.2)."""
    given = os.environ.get("F1OPE_TEST_DATA_DIR")
    if given:
        return Path(given)
    out = tmp_path_factory.mktemp("data")
    run_cli(cli, "dataset", "build", "--world", REAL_WORLD, "--map", MAP, "--out", out, "--seed", "0",
            "--scale", "0.2", "--quiet")
    return out


def read_estimates(path: Path) -> dict[str, float]:
    with open(path) as f:
        return {name: e["mean"] for name, e in json.load(f)["agents"].items()}
