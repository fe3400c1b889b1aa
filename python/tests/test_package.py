"""The installed package: importable from outside the source tree, version, data files, errors."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import f1ope

from conftest import REPO


def test_imports_from_outside_the_source_tree(tmp_path: Path) -> None:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    r = subprocess.run([sys.executable, "-c", "import f1ope, f1ope._core; print(f1ope.__file__); "
                        "print(f1ope._core.__file__); print(f1ope.__version__)"],
                       cwd=tmp_path, env=env, capture_output=True, text=True, check=True)
    pkg, ext, version = r.stdout.split()
    # The installed copy (site-packages), not the sources under python/f1ope.
    assert not Path(pkg).resolve().is_relative_to(REPO / "python")
    assert Path(ext).name.startswith("_core.")
    assert version == f1ope.__version__


def test_version_matches_the_project() -> None:
    cmake = (REPO / "CMakeLists.txt").read_text()
    assert f"project(f1ope VERSION {f1ope.__version__} " in cmake


def test_bundled_data_files_are_installed() -> None:
    from f1ope._paths import DATA_DIR
    for rel in ["worlds/real.yaml", "worlds/sim.yaml", "profiles/quick.yaml", "agents/ftg_fast.yaml",
                "maps/lab_circuit/lab_circuit.yaml"]:
        assert (DATA_DIR / rel).is_file(), rel


@pytest.mark.parametrize("kind, cls", [("io", f1ope.IoError), ("config", f1ope.ConfigError),
                                       ("shape", f1ope.ShapeError), ("estimation", f1ope.EstimationError),
                                       ("base", f1ope.Error)])
def test_library_errors_keep_their_class_and_id(kind: str, cls: type) -> None:
    with pytest.raises(cls) as e:
        f1ope._core._raise_test_error(kind, "data.E999", "something about file.h5")
    assert type(e.value) is cls
    assert e.value.id == "data.E999"
    assert e.value.message == "something about file.h5"
    assert str(e.value) == "[f1ope.data.E999] something about file.h5"


def test_corrupt_dataset_raises_with_the_id(tmp_path: Path) -> None:
    bad = tmp_path / "train.h5"
    bad.write_bytes(b"\x89HDF\r\n\x1a\n" + bytes(range(256)) * 8)
    with pytest.raises(f1ope.IoError) as e:
        f1ope.Dataset.load(bad)
    assert e.value.id == "data.E111"
    assert str(bad) in str(e.value)
    assert isinstance(e.value, OSError)


def test_missing_dataset_raises_with_the_id(tmp_path: Path) -> None:
    with pytest.raises(f1ope.IoError) as e:
        f1ope.Dataset.load(tmp_path / "nope.h5")
    assert e.value.id == "data.E110"


def test_threads_setting() -> None:
    n = f1ope.get_num_threads()
    f1ope.set_num_threads(1)
    assert f1ope.get_num_threads() == 1
    f1ope.set_num_threads(n)
    assert f1ope.get_num_threads() == n
    assert np.__version__  # numpy is the package's one dependency
