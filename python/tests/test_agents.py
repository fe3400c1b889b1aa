"""f1ope.Agent: exact log-densities (equal to the dataset's logged behaviour log-probs), mean, sample."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import f1ope

from conftest import MAP


@pytest.fixture(scope="module")
def train(data_dir: Path) -> f1ope.Dataset:
    return f1ope.Dataset.load(data_dir / "train.h5")


@pytest.fixture(scope="module")
def track() -> f1ope.Map:
    return f1ope.Map.load(MAP)


def _rows(ds: f1ope.Dataset, agent_index: int) -> np.ndarray:
    return np.flatnonzero(ds.agent_id == agent_index)


def test_log_probs_equal_the_logged_behaviour_log_probs_on_every_row(train: f1ope.Dataset,
                                                                     track: f1ope.Map) -> None:
    checked = exact = 0
    for k, rec in enumerate(train.agents):
        rows = _rows(train, k)
        if rows.size == 0:
            continue
        agent = f1ope.Agent(rec["name"], map=track)
        obs = {key: v[rows] for key, v in train.observations.items()}
        lp = agent.log_prob(obs, None, train.actions[rows])
        # The collection logs the log-prob computed while sampling; recomputing it from the stored
        # observation and action runs the same formula, but the compiler may contract it into FMAs
        # differently in the two call sites: up to a few 1e-15 apart (measured), never more.
        np.testing.assert_allclose(lp, train.log_probs[rows], rtol=0, atol=1e-12, err_msg=rec["name"])
        exact += int((lp == train.log_probs[rows]).sum())
        checked += rows.size
    assert checked == train.num_rows
    assert exact > train.num_rows  # most of the 2N values are bit-identical


def test_dataset_observations_are_read_in_place(train: f1ope.Dataset, track: f1ope.Map) -> None:
    name = train.agents[0]["name"]
    agent = f1ope.Agent(name, map=track)
    rows = _rows(train, 0)
    lp = agent.log_prob(train, None, train.actions)  # the whole dataset, no observation copy
    obs = {key: v[rows] for key, v in train.observations.items()}
    np.testing.assert_array_equal(lp[rows], agent.log_prob(obs, None, train.actions[rows]))
    np.testing.assert_allclose(lp[rows], train.log_probs[rows], rtol=0, atol=1e-12)


def test_prev_action_replaces_the_observed_previous_command(train: f1ope.Dataset, track: f1ope.Map) -> None:
    name = train.agents[0]["name"]
    agent = f1ope.Agent(name, map=track)
    obs = train.observations
    prev = np.stack([obs["prev_steer"], obs["prev_speed"]], axis=1)
    np.testing.assert_array_equal(agent.log_prob(train, prev, train.actions),
                                  agent.log_prob(train, None, train.actions))
    shifted = prev + np.array([0.05, 0.2])
    assert not np.array_equal(agent.mean(train, shifted), agent.mean(train))


def test_mean_is_the_mode_and_samples_are_reproducible(train: f1ope.Dataset, track: f1ope.Map) -> None:
    agent = f1ope.Agent(f1ope.agents.thesis_eval_agent_names()[0], map=track)
    obs = {k: v[:50] for k, v in train.observations.items()}
    mu = agent.mean(obs)
    assert mu.shape == (50, 2)
    a1, lp1 = agent.sample(obs, f1ope.Rng(7))
    a2, lp2 = agent.sample(obs, 7)
    np.testing.assert_array_equal(a1, a2)
    np.testing.assert_array_equal(lp1, lp2)
    np.testing.assert_array_equal(agent.log_prob(obs, None, a1), lp1)
    # the density peaks at the mode (per dim, truncated normal around mu)
    assert np.all(agent.log_prob(obs, None, mu) >= lp1 - 1e-12)


def test_yaml_spec_and_name_string_agree(track: f1ope.Map) -> None:
    a = f1ope.Agent("agents/ftg_fast.yaml")
    b = f1ope.Agent(a.name)
    assert a.name == b.name and a.spec == b.spec and a.spec["family"] == "ftg"


def test_pure_pursuit_without_map_raises_with_the_id() -> None:
    name = next(n for n in f1ope.agents.thesis_eval_agent_names() if n.startswith("pure_pursuit"))
    with pytest.raises(f1ope.ConfigError) as e:
        f1ope.Agent(name)
    assert e.value.id == "agents.E030"


def test_bad_name_raises_with_the_id() -> None:
    with pytest.raises(f1ope.ConfigError) as e:
        f1ope.Agent("NotAnAgent_1_2")
    assert e.value.id == "agents.E001"
