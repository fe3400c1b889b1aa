"""Dynamics models, FQE models, training"""

from collections.abc import Callable, Sequence
from typing import Annotated

import numpy
from numpy.typing import NDArray

import f1ope._core.data


class ModelFile:
    """Any f1ope model file (dynamics, FQE, MLP): attributes, vectors, nets"""

    @staticmethod
    def load(path: str) -> ModelFile:
        """
        Reads a model file (IoError naming the file when it is missing, foreign or corrupt)
        """

    def save(self, path: str) -> None:
        """
        Writes the file atomically in the library's format (byte-identical round trip)
        """

    @property
    def kind(self) -> str: ...

    @property
    def attributes(self) -> dict: ...

    @property
    def nets(self) -> dict:
        """Shape of each network: input, hidden widths, output"""

    def arrays(self) -> dict:
        """
        Every vector and network weight as float32 numpy arrays: '<vector>' and '<net>.layer<l>.weight' (out x in) / '.bias' (out), the torch.nn.Linear layout
        """

class DynamicsModel:
    """A trained NM/DM/AM/ADM dynamics model or ensemble (§4.1)"""

    @staticmethod
    def load(path: str) -> DynamicsModel: ...

    def save(self, path: str) -> None:
        """Writes the model file of `f1ope_cli train-dynamics` (atomically)"""

    @property
    def type(self) -> str: ...

    @property
    def ensemble_size(self) -> int: ...

    def predict(self, states: Annotated[NDArray[numpy.float32], dict(shape=(None, None), device='cpu', writable=False)], actions: Annotated[NDArray[numpy.float32], dict(shape=(None, None), device='cpu', writable=False)]) -> NDArray[numpy.float32]:
        """
        Next states (N x 7 [x, y, steer, v, yaw, yaw rate, slip]) for states (N x 7) and absolute actions (N x 2): the ensemble mean of the clamped member predictions
        """

    def arrays(self) -> dict:
        """
        Normalisers and every member's network weights as float32 arrays ('member<k>.a.layer<l>.weight', ...)
        """

def train_dynamics(type: str, data: f1ope._core.data.Dataset, ensemble: int, steps: int, batch: int, lr: float, weight_decay: float, hidden: Sequence[int], seed: int, threads: int, progress: Callable | None) -> DynamicsModel:
    """
    Trains a Table 4.1 dynamics model on the dataset's transitions, exactly as `f1ope_cli train-dynamics`
    """
