"""MLP policies saved in PyTorch's state_dict layout (issue 19), read by the C++ library
without PyTorch: log-probs from f1ope.Agent equal a plain numpy implementation of the same
network on 1 000 rows (1e-6 relative), for safetensors and .npz files and both heads."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from safetensors.numpy import save_file

import f1ope

N = 1000
R2 = math.sqrt(2.0)


def state_dict(rng: np.random.Generator) -> dict[str, np.ndarray]:
    # nn.Sequential(Linear(56, 32), Tanh(), Linear(32, 32), Tanh(), Linear(32, 2)) + log_std.
    f = np.float32
    return {
        "net.0.weight": (rng.normal(0, 0.3, (32, 56))).astype(f),
        "net.0.bias": (rng.normal(0, 0.1, 32)).astype(f),
        "net.2.weight": (rng.normal(0, 0.2, (32, 32))).astype(f),
        "net.2.bias": (rng.normal(0, 0.1, 32)).astype(f),
        "net.4.weight": (rng.normal(0, 0.05, (2, 32))).astype(f),
        "net.4.bias": (rng.normal(0, 0.02, 2)).astype(f),
        "log_std": np.array([-2.0, -1.6], dtype=f),
    }


def observations(rng: np.random.Generator) -> dict[str, np.ndarray]:
    zeros = np.zeros(N)
    return {
        "scans": rng.uniform(0.05, 1.0, (N, 54)).astype(np.float32),
        "x": zeros, "y": zeros, "theta": zeros, "vx": zeros, "vy": zeros, "omega": zeros,
        "prev_steer": rng.uniform(-0.4, 0.4, N),
        "prev_speed": rng.uniform(0.5, 5.0, N),
        "timestep": np.zeros(N, dtype=np.int32),
    }


def numpy_mu(sd: dict[str, np.ndarray], obs: dict[str, np.ndarray]) -> np.ndarray:
    x = np.column_stack([obs["scans"].astype(np.float64), obs["prev_steer"], obs["prev_speed"]])
    for k, name in enumerate(["net.0", "net.2", "net.4"]):
        x = x @ sd[name + ".weight"].astype(np.float64).T + sd[name + ".bias"].astype(np.float64)
        if k < 2:
            x = np.tanh(x)
    return x


def bounds(obs: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    # The delta scheme's feasible interval (thesis limits: M 0.3, s_max 0.4189, v 0.5..5).
    s, v = obs["prev_steer"], obs["prev_speed"]
    lo = np.column_stack([-np.minimum(0.3, 0.4189 + s), np.clip(0.5 - v, -0.3, 0.3)])
    hi = np.column_stack([np.minimum(0.3, 0.4189 - s), np.minimum(0.3, 5.0 - v)])
    return lo, hi


def tn_log_pdf(x: float, mu: float, sigma: float, lo: float, hi: float) -> float:
    a, b, z = (lo - mu) / sigma, (hi - mu) / sigma, (x - mu) / sigma
    if a > 0:
        mass = 0.5 * (math.erfc(a / R2) - math.erfc(b / R2))
    elif b < 0:
        mass = 0.5 * (math.erfc(-b / R2) - math.erfc(-a / R2))
    else:
        mass = 0.5 * (math.erf(b / R2) - math.erf(a / R2))
    return -0.5 * z * z - math.log(sigma * math.sqrt(2 * math.pi) * mass)


@pytest.mark.parametrize("fmt", ["safetensors", "npz"])
@pytest.mark.parametrize("head", ["gaussian", "truncated_normal"])
def test_log_probs_equal_numpy_on_1000_rows(tmp_path: Path, fmt: str, head: str) -> None:
    rng = np.random.default_rng(7)
    sd = state_dict(rng)
    weights = tmp_path / f"policy.{fmt}"
    if fmt == "safetensors":
        save_file(sd, str(weights))
    else:
        np.savez(weights, **sd)
    spec = tmp_path / "policy.yaml"
    spec.write_text(f"family: mlp\nweights: {weights.name}\nlayers: [net.0, net.2, net.4]\n"
                    f"activation: tanh\nhead: {head}\nlog_std: log_std\n")
    obs = observations(rng)
    agent = f1ope.Agent(str(spec))
    assert agent.name == "mlp:" + str(spec.resolve())
    mu = numpy_mu(sd, obs)
    sigma = np.exp(sd["log_std"].astype(np.float64))
    lo, hi = bounds(obs)
    if head == "gaussian":
        action = mu + sigma * rng.normal(size=(N, 2))
        want = -0.5 * ((action - mu) / sigma) ** 2 - np.log(sigma) - 0.5 * math.log(2 * math.pi)
    else:
        action = rng.uniform(lo, hi)
        want = np.array([[tn_log_pdf(action[i, d], mu[i, d], sigma[d], lo[i, d], hi[i, d]) if hi[i, d] > lo[i, d]
                          else 0.0 for d in range(2)] for i in range(N)])
    got = agent.log_prob(obs, None, action)
    np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-12)
    mean = agent.mean(obs)
    np.testing.assert_allclose(mean, mu if head == "gaussian" else np.clip(mu, lo, hi), rtol=1e-6, atol=1e-12)
