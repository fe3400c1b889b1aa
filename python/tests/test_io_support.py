"""Shared helpers of the f1ope.io tests (no tests here): the repository, the built f1ope_cli, and a
small `real`-world dataset built once per test session by ``f1ope_cli dataset build``."""
from __future__ import annotations

import atexit
import json
import os
import shutil
import subprocess
import sys
import tempfile

import pytest

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
try:  # the installed package (pip install ./python), else the source tree
    import f1ope.io  # noqa: F401
    _SOURCE_PATH = None
except ImportError:
    _SOURCE_PATH = os.path.join(REPO, "python")
    sys.path.insert(0, _SOURCE_PATH)
MAP = os.path.join(REPO, "maps", "lab_circuit", "lab_circuit.yaml")
WORLD = os.path.join(REPO, "worlds", "real.yaml")
_CACHE = os.path.join(tempfile.gettempdir(), f"f1ope_io_tests_{os.getpid()}")
atexit.register(shutil.rmtree, _CACHE, True)


def cli() -> str:
    """Path of f1ope_cli (F1OPE_CLI, else the build tree); skips the test when it is not built,
    fails instead when F1OPE_REQUIRE_CLI=1 (as .ci/test sets)."""
    for c in (os.environ.get("F1OPE_CLI"), os.path.join(REPO, "build", "f1ope_cli"),
              os.path.join(REPO, "build", "apps", "f1ope_cli"), shutil.which("f1ope_cli")):
        if c and os.path.isfile(c) and os.access(c, os.X_OK):
            return c
    if os.environ.get("F1OPE_REQUIRE_CLI") == "1":
        pytest.fail("f1ope_cli not found (F1OPE_CLI) although F1OPE_REQUIRE_CLI=1")
    pytest.skip("f1ope_cli is not built (set F1OPE_CLI or build the f1ope_cli target)")


def run_cli(*args, check=True) -> subprocess.CompletedProcess:
    p = subprocess.run([cli(), *args], capture_output=True, text=True, cwd=REPO)
    if check and p.returncode != 0:
        raise AssertionError(f"f1ope_cli {' '.join(args)} failed ({p.returncode}):\n{p.stdout}\n{p.stderr}")
    return p


def real_dataset() -> str:
    """Directory with train.h5 / eval.h5 of a 55-trajectory `real`-world build (scale 0.02)."""
    d = os.path.join(_CACHE, "real")
    if not os.path.exists(os.path.join(d, "eval.h5")):
        os.makedirs(_CACHE, exist_ok=True)
        run_cli("dataset", "build", "--world", WORLD, "--map", MAP, "--out", d, "--scale", "0.02", "--seed", "3",
                "--jobs", "1", "--quiet")
    return d


def estimates(path: str) -> dict:
    with open(path, encoding="utf-8") as f:
        return {a: v["mean"] for a, v in json.load(f)["agents"].items()}


def run_module(*args) -> subprocess.CompletedProcess:
    """``python -m f1ope.io ARGS`` in a subprocess (the command-line entry point)."""
    env = dict(os.environ)
    if _SOURCE_PATH:
        env["PYTHONPATH"] = _SOURCE_PATH + os.pathsep + os.environ.get("PYTHONPATH", "")
    return subprocess.run([sys.executable, "-m", "f1ope.io", *args], capture_output=True, text=True, env=env)
