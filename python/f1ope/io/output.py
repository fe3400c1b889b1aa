"""Output directories written atomically: everything goes to a temporary sibling directory that
is renamed to the output name only when every file is complete."""
from __future__ import annotations

import os
import shutil

from .errors import fail


class OutputDir:
    """``with OutputDir(out, overwrite) as tmp:`` write into ``tmp``; on success ``tmp`` becomes
    ``out``; on any error nothing appears under ``out`` (an existing ``out`` is kept)."""

    def __init__(self, out: str, overwrite: bool = False):
        self.out = os.path.abspath(out)
        self.overwrite = overwrite
        self.tmp = f"{self.out}.tmp.{os.getpid()}"

    def __enter__(self) -> str:
        if os.path.exists(self.out) and not (os.path.isdir(self.out) and self.overwrite):
            fail("io.E1209", f"output {self.out} already exists (pass --overwrite to replace it)")
        parent = os.path.dirname(self.out)
        if not os.path.isdir(parent):
            fail("io.E1209", f"output {self.out}: parent directory {parent} does not exist")
        shutil.rmtree(self.tmp, ignore_errors=True)
        os.makedirs(self.tmp)
        return self.tmp

    def __exit__(self, exc_type, exc, tb):
        if exc_type is not None:
            shutil.rmtree(self.tmp, ignore_errors=True)
            return False
        old = None
        if os.path.exists(self.out):
            old = f"{self.out}.old.{os.getpid()}"
            os.replace(self.out, old)
        os.replace(self.tmp, self.out)
        if old:
            shutil.rmtree(old, ignore_errors=True)
        return False
