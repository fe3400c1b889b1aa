"""Exceptions raised by f1ope.

Every error of the C++ library arrives as one of these classes. ``.id`` is the library's
documented error id (``"<module>.E<nnn>"``, listed with cause and fix in docs/errors.md),
``.message`` the text after it; ``str(e)`` is the full ``[f1ope.<id>] <message>`` line that the CLI
prints.
"""

from __future__ import annotations


class Error(Exception):
    """Base of every f1ope error; ``.id`` is the error id, ``.message`` the text."""

    def __init__(self, id: str, message: str, full: str | None = None) -> None:
        super().__init__(full if full is not None else f"[f1ope.{id}] {message}")
        self.id = id
        self.message = message


class IoError(Error, OSError):
    """A file is missing, unreadable, corrupt or of a foreign format."""


class ConfigError(Error, ValueError):
    """A configuration value (setting, name, option) is missing or invalid."""


class ShapeError(Error, ValueError):
    """An array argument has the wrong shape."""


class EstimationError(Error):
    """An algorithm cannot produce a result (e.g. no behaviour trajectory near a start)."""


__all__ = ["Error", "IoError", "ConfigError", "ShapeError", "EstimationError"]
