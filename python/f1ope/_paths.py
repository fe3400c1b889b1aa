"""Where the bundled data files (worlds/, agents/, profiles/, maps/) are found."""

from __future__ import annotations

import os
from pathlib import Path

#: Installed copies of the repository's data directories (python/CMakeLists.txt installs them).
DATA_DIR = Path(__file__).resolve().parent / "share"


def resolve_data_path(path: str | os.PathLike) -> str:
    """``path`` itself when it exists (or is absolute); else the bundled file of that relative path
    (``worlds/real.yaml``, ``maps/lab_circuit/lab_circuit.yaml``); else ``path`` unchanged, so the
    library's error names what was asked for."""
    p = Path(os.fspath(path))
    if p.is_absolute() or p.exists():
        return str(p)
    env = os.environ.get("F1OPE_DATA_DIR")
    for root in ([Path(env)] if env else []) + [DATA_DIR]:
        if (root / p).exists():
            return str(root / p)
    return str(p)
