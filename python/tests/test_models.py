"""Training and model files: train_dynamics equals `f1ope_cli train-dynamics` byte for byte; weights
export as numpy (and safetensors); progress callbacks."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import f1ope
from f1ope.models import DynamicsModel, ModelFile, train_dynamics

from conftest import run_cli

SETTINGS = dict(ensemble=2, steps=30, batch=64, hidden=(16, 16), seed=3)


@pytest.fixture(scope="module")
def train(data_dir: Path) -> f1ope.Dataset:
    return f1ope.Dataset.load(data_dir / "train.h5")


@pytest.fixture(scope="module")
def trained(train: f1ope.Dataset) -> tuple[DynamicsModel, list]:
    calls: list = []
    model = train_dynamics("adm", train, progress=lambda step, loss: calls.append((step, loss)), **SETTINGS)
    return model, calls


def test_train_dynamics_equals_the_cli_file(trained, cli: Path, data_dir: Path, tmp_path: Path) -> None:
    model, _ = trained
    ours = tmp_path / "py.bin"
    model.save(ours)
    theirs = tmp_path / "cli.bin"
    run_cli(cli, "train-dynamics", "--model", "adm", "--ensemble", "2", "--steps", "30", "--batch", "64",
            "--hidden", "16,16", "--seed", "3", "--data", data_dir / "train.h5", "--out", theirs, "--quiet")
    assert ours.read_bytes() == theirs.read_bytes()


def test_progress_callback_sees_every_step(trained) -> None:
    _, calls = trained
    assert [s for s, _ in calls] == list(range(1, 31))
    assert all(np.isfinite(loss) for _, loss in calls)


def test_an_exception_in_the_callback_stops_training(train: f1ope.Dataset) -> None:
    seen = []

    def stop(step: int, loss: float) -> None:
        seen.append(step)
        if step == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        train_dynamics("nm-mse", train, steps=50, batch=32, hidden=(8,), progress=stop)
    assert seen == [1, 2, 3]


def test_save_load_predict_and_arrays(trained, tmp_path: Path) -> None:
    model, _ = trained
    path = tmp_path / "m.bin"
    model.save(path)
    back = DynamicsModel.load(path)
    assert back.type == "adm" and back.ensemble_size == 2
    s = np.tile(np.array([[1.0, 2.0, 0.0, 1.5, 0.3, 0.0, 0.0]], dtype=np.float32), (5, 1))
    a = np.tile(np.array([[0.1, 2.0]], dtype=np.float32), (5, 1))
    np.testing.assert_array_equal(model.predict(s, a), back.predict(s, a))
    arrays = model.arrays()
    w0 = arrays["member0.a.layer0.weight"]
    assert w0.dtype == np.float32 and w0.shape[0] == 16
    assert arrays["member1.a.layer2.bias"].ndim == 1
    # The generic model file holds the same weights.
    f = ModelFile.load(path)
    assert f.kind and f.nets
    flat = np.concatenate([v.ravel() for k, v in sorted(f.arrays().items()) if "weight" in k])
    assert flat.size == sum(v.size for k, v in arrays.items() if "weight" in k)
    copy = tmp_path / "copy.bin"
    f.save(copy)
    assert copy.read_bytes() == path.read_bytes()


def test_safetensors_export(trained, tmp_path: Path) -> None:
    st = pytest.importorskip("safetensors.numpy")
    model, _ = trained
    out = tmp_path / "m.safetensors"
    model.save_safetensors(out)
    loaded = st.load_file(str(out))
    for k, v in model.arrays().items():
        np.testing.assert_array_equal(loaded[k], v)


def test_bad_model_file_raises_with_the_id(tmp_path: Path) -> None:
    p = tmp_path / "bad.bin"
    p.write_bytes(b"not a model")
    with pytest.raises(f1ope.IoError) as e:
        ModelFile.load(p)
    assert e.value.id.startswith("nn.E05")


def test_training_releases_the_gil(train: f1ope.Dataset) -> None:
    import threading

    started, done = threading.Event(), threading.Event()
    result = {}

    def work() -> None:
        started.set()
        result["model"] = train_dynamics("dm-ll", train, steps=150, batch=128, hidden=(64, 64), seed=1)
        done.set()

    t = threading.Thread(target=work)
    t.start()
    started.wait()
    spins = 0
    while not done.is_set():  # the main thread runs Python only while the training has released the GIL
        spins += 1
    t.join()
    assert result["model"].type == "dm-ll"
    assert spins > 10000
