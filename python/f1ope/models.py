"""Trained models: dynamics models (§4.1) and any f1ope model file, with their weights as numpy.

Files are the library's own format (what ``f1ope_cli train-dynamics`` / ``train-fqe`` write);
:func:`save_safetensors` exports the weights for PyTorch users (needs the ``safetensors`` package).
Weight arrays use the ``torch.nn.Linear`` layout: ``<net>.layer<l>.weight`` is ``out x in``,
``<net>.layer<l>.bias`` is ``out``; every hidden layer is followed by ReLU.
"""

from __future__ import annotations

import os
from typing import Any, Callable, Optional, Sequence

import numpy as np

from . import _core
from .dataset import Dataset

_nn = _core.nn


class ModelFile:
    """Any f1ope model file: ``kind``, string ``attributes``, network shapes and all arrays."""

    def __init__(self, handle: Any) -> None:
        self._h = handle

    @classmethod
    def load(cls, path: str | os.PathLike) -> "ModelFile":
        return cls(_nn.ModelFile.load(os.fspath(path)))

    def save(self, path: str | os.PathLike) -> None:
        """Writes the file back in the library's format (a load/save round trip is byte-identical)."""
        self._h.save(os.fspath(path))

    @property
    def kind(self) -> str:
        return self._h.kind

    @property
    def attributes(self) -> dict[str, str]:
        return self._h.attributes

    @property
    def nets(self) -> dict[str, dict[str, Any]]:
        return self._h.nets

    def arrays(self) -> dict[str, np.ndarray]:
        """Every vector (normalisers, ...) and network weight as a float32 array."""
        return self._h.arrays()

    def save_safetensors(self, path: str | os.PathLike) -> None:
        save_safetensors(self.arrays(), path, metadata={"kind": self.kind, **self.attributes})


class DynamicsModel:
    """A trained NM / DM / AM / ADM dynamics model or ensemble (Table 4.1)."""

    def __init__(self, handle: Any) -> None:
        self._h = handle

    @classmethod
    def load(cls, path: str | os.PathLike) -> "DynamicsModel":
        return cls(_nn.DynamicsModel.load(os.fspath(path)))

    def save(self, path: str | os.PathLike) -> None:
        """Writes the model file of ``f1ope_cli train-dynamics`` (atomically)."""
        self._h.save(os.fspath(path))

    @property
    def type(self) -> str:
        return self._h.type

    @property
    def ensemble_size(self) -> int:
        return self._h.ensemble_size

    def predict(self, states: Any, actions: Any) -> np.ndarray:
        """Next states (N x 7: x, y, steer, v, yaw, yaw rate, slip) for states (N x 7) and absolute
        actions (N x 2); the ensemble mean of the members' clamped predictions."""
        return self._h.predict(np.atleast_2d(np.asarray(states, dtype=np.float32)),
                               np.atleast_2d(np.asarray(actions, dtype=np.float32)))

    def arrays(self) -> dict[str, np.ndarray]:
        """Normalisers and every member's weights (``member<k>.a.layer<l>.weight`` ...), float32."""
        return self._h.arrays()

    def save_safetensors(self, path: str | os.PathLike) -> None:
        save_safetensors(self.arrays(), path, metadata={"kind": "mb-dynamics", "type": self.type})

    def __repr__(self) -> str:
        return f"f1ope.DynamicsModel({self.type!r}, ensemble={self.ensemble_size})"


def train_dynamics(model: str, data: Dataset, *, ensemble: int = 1, steps: int = 10000, batch: int = 256,
                   lr: float = 1e-3, weight_decay: float = 1e-4, hidden: Sequence[int] = (256, 256, 256, 256),
                   seed: int = 0, threads: int = 0,
                   progress: Optional[Callable[[int, float], None]] = None) -> DynamicsModel:
    """Trains a dynamics model (``nm-mse``, ``nm-ll``, ``dm-mse``, ``dm-ll``, ``am``, ``adm``; §4.1)
    on the transitions of a training dataset, exactly as ``f1ope_cli train-dynamics`` with the same
    flags (the saved file is byte-identical). Paper defaults: 10 000 Adam steps, lr 1e-3, weight
    decay 1e-4, batch 256, 4 x 256 hidden. ``progress(step, loss)`` is called after every step (an
    exception raised in it stops the training). The GIL is released while training."""
    return DynamicsModel(_nn.train_dynamics(model, data._h, int(ensemble), int(steps), int(batch), float(lr),
                                            float(weight_decay), [int(h) for h in hidden], int(seed),
                                            int(threads), progress))


def save_safetensors(arrays: dict[str, np.ndarray], path: str | os.PathLike,
                     metadata: Optional[dict[str, str]] = None) -> None:
    """Writes arrays as a safetensors file (``safetensors.numpy.save_file``); raises ImportError with
    a hint when the ``safetensors`` package is not installed."""
    try:
        from safetensors.numpy import save_file
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError("save_safetensors needs the 'safetensors' package: pip install safetensors") from e
    save_file({k: np.ascontiguousarray(v) for k, v in arrays.items()}, os.fspath(path),
              metadata={str(k): str(v) for k, v in (metadata or {}).items()})


__all__ = ["ModelFile", "DynamicsModel", "train_dynamics", "save_safetensors"]
