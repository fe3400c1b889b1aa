"""Overhead of the Python package over the C++ library for TPDWIS (README "Python" figures).

Usage (after `pip install ./python` and building the CLI):
    python bench/python_overhead.py DATA_DIR [CLI]
DATA_DIR holds the benchmark dataset (train.h5, eval.h5) of the bundled track. Measured side by
side in one run, median of REPEATS:
  - call:    f1ope.ope.tpdwis(log_ratios, alive, rewards, groups=...) for the 15 evaluation agents,
             arrays already loaded (what a Python user pays per estimate)
  - library: the library's estimate_agent inside those calls (timed in C++, `compute_seconds`)
  - the difference is the binding overhead (argument conversion, result dict);
  - end to end: the CLI's `estimate --method tpdwis --all-eval` vs the same in Python (load both
    datasets, target log-probs, start groups, TPDWIS).
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import f1ope

REPEATS = 7


def prepare(train: f1ope.Dataset, evald: f1ope.Dataset, track: f1ope.Map):
    lengths = train.trajectories["length"]
    rewards, alive = f1ope.ope.pad(train.rewards["progress"], lengths)
    inputs = []
    for name in evald.agent_names("eval"):
        agent = f1ope.Agent(name, map=track)
        lr = agent.log_prob(train, None, train.actions).sum(1) - train.log_probs.sum(1)
        ratios, _ = f1ope.ope.pad(lr, lengths)
        groups = f1ope.ope.start_groups(train.start_positions(),
                                        evald.start_positions(evald.agent_trajectories(name)))
        inputs.append((ratios, groups))
    return rewards, alive, inputs


def main() -> None:
    data = Path(sys.argv[1])
    cli = Path(sys.argv[2]) if len(sys.argv) > 2 else None
    repo = Path(__file__).resolve().parents[1]
    map_yaml = repo / "maps" / "lab_circuit" / "lab_circuit.yaml"
    train, evald = f1ope.Dataset.load(data / "train.h5"), f1ope.Dataset.load(data / "eval.h5")
    track = f1ope.Map.load(map_yaml)
    rewards, alive, inputs = prepare(train, evald, track)
    calls, libs = [], []
    for _ in range(REPEATS):
        lib = 0.0
        t0 = time.perf_counter()
        for ratios, groups in inputs:
            lib += f1ope.ope.tpdwis(ratios, alive, rewards, groups=groups, details=True)["compute_seconds"]
        calls.append(time.perf_counter() - t0)
        libs.append(lib)
    call, lib = statistics.median(calls), statistics.median(libs)
    print(f"arrays: {ratios.shape[0]} trajectories x {ratios.shape[1]} steps, {len(inputs)} targets")
    print(f"TPDWIS, 15 targets: Python call {call * 1e3:.2f} ms, library {lib * 1e3:.2f} ms, "
          f"overhead {(call - lib) * 1e3:.2f} ms ({(call - lib) / len(inputs) * 1e3:.3f} ms per call, "
          f"{call / lib:.2f}x)")
    py_e2e = []
    for _ in range(3):
        t0 = time.perf_counter()
        tr, ev = f1ope.Dataset.load(data / "train.h5"), f1ope.Dataset.load(data / "eval.h5")
        rw, al, inp = prepare(tr, ev, f1ope.Map.load(map_yaml))
        for ratios, groups in inp:
            f1ope.ope.tpdwis(ratios, al, rw, groups=groups)
        py_e2e.append(time.perf_counter() - t0)
    print(f"end to end (load, log-probs, groups, TPDWIS): Python {statistics.median(py_e2e):.3f} s", end="")
    if cli:
        cli_e2e = []
        with tempfile.TemporaryDirectory() as tmp:
            for _ in range(3):
                t0 = time.perf_counter()
                subprocess.run([str(cli), "estimate", "--method", "tpdwis", "--data", str(data / "train.h5"),
                                "--eval", str(data / "eval.h5"), "--all-eval", "--reward", "progress", "--map",
                                str(map_yaml), "--out", str(Path(tmp) / "e.json")], check=True,
                               capture_output=True)
                cli_e2e.append(time.perf_counter() - t0)
        print(f", CLI {statistics.median(cli_e2e):.3f} s")
    else:
        print()


if __name__ == "__main__":
    main()
