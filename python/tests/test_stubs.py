"""The committed type stubs of the extension module (python/f1ope/_core/*.pyi) match the module.

Regenerate after changing a binding:
    python -m nanobind.stubgen -m f1ope._core -r -O python/f1ope
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from conftest import REPO

STUBS = REPO / "python" / "f1ope" / "_core"


def test_committed_stubs_match_the_module(tmp_path: Path) -> None:
    pytest.importorskip("nanobind")
    subprocess.run([sys.executable, "-m", "nanobind.stubgen", "-q", "-m", "f1ope._core", "-r", "-O", str(tmp_path)],
                   check=True, cwd=tmp_path)
    generated = sorted(p.relative_to(tmp_path / "_core") for p in (tmp_path / "_core").glob("*.pyi"))
    committed = sorted(p.relative_to(STUBS) for p in STUBS.glob("*.pyi"))
    assert generated == committed
    for rel in generated:
        assert (tmp_path / "_core" / rel).read_text() == (STUBS / rel).read_text(), (
            f"{rel} is stale: python -m nanobind.stubgen -m f1ope._core -r -O python/f1ope")


def test_stub_directory_does_not_shadow_the_extension() -> None:
    import f1ope._core
    assert Path(f1ope._core.__file__).suffix == ".so"
