"""The tether-model bundles: both satisfy one contract, and the registry is the only choice between them."""

from __future__ import annotations

import inspect
import pathlib
import re

import numpy as np
import pytest

import tether_env
from tether_env import RewardConfig, TetherParams
from tether_env.params import TETHER_MODELS
from tether_env.physics.elastic import ELASTIC_STATE_FIELDS, ElasticTetherState
from tether_env.physics.rigid import STATE_FIELDS, TetherState
from tether_env.task.elastic import ELASTIC
from tether_env.task.kernel import KernelParams, StepBuffers, TetherModel
from tether_env.task.models import MODELS, task_kernels, tether_model_of
from tether_env.task.reset import sample_initial_state
from tether_env.task.rigid import RIGID

REPO = pathlib.Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("model", [RIGID, ELASTIC], ids=lambda m: m.name)
def test_bundle_contract(model: TetherModel) -> None:
    """Fields, width, state type, kernels: what every front end relies on, the same for each model."""
    params = TetherParams(tether_model=model.name)
    assert tether_model_of(params) is model
    assert model.state_fields[:6] == STATE_FIELDS and model.width == len(model.state_fields)
    assert model.state_type._fields == model.state_fields
    assert model.state_fields[model.length_column] in ("length", "reel_length")
    assert model.state_fields[model.length_column + 1] in ("length_dot", "reel_rate")
    assert model.has_reel == ("reel_length" in model.state_fields)
    # The step kernel: step(state (N, width), action (N,), active (N,), kernel params, buffers).
    assert list(inspect.signature(model.step.py_func).parameters) == ["state", "action", "active", "p", "buf"]
    n = 3
    kernel, buffers = model.kernel_params(params, RewardConfig()), model.step_buffers(n)
    task, task_buffers = model.task_params(kernel), model.task_buffers(buffers)
    assert isinstance(task, KernelParams) and isinstance(task_buffers, StepBuffers)
    assert task.length_column == model.length_column and task_buffers.obs.shape == (n, 6)
    # Initial states: drawn (from the rigid draw) and from a spec, both of the model's width.
    rng = np.random.default_rng(0)
    drawn = model.from_rigid(sample_initial_state(rng, tether_env.get_scenario("paper"), params), params)
    assert drawn.shape == (model.width,)
    spec = dict(zip(STATE_FIELDS, [0.01, 0.0, 0.02, 0.0, 1000.0, 0.0], strict=True))
    state = np.ascontiguousarray(np.tile(model.parse_initial_state(spec, params, None), (n, 1)))
    assert state.shape == (n, model.width)
    assert float(model.tension_at_rest(state[0], params)) > 0  # taut at rest
    assert model.tension_at_rest(state, params).shape == (n,)
    # One step of every row, then the model's own rows and info entries.
    action = np.array([0.3, -0.5, -2.0])  # steps an elastic tether survives from rest
    active = np.ones(n, dtype=np.bool_)
    model.step(state, action, active, kernel, buffers)
    assert action[2] == -1.0  # clipped in place
    assert np.all(task_buffers.integration.event == 0) and np.all(task_buffers.integration.elapsed > 0)
    model.start_rows(buffers, state, active)
    info = model.info_arrays(buffers)
    assert all(v.shape == (n,) for v in info.values())
    assert ("stretch" in info) == model.has_reel


def test_the_two_bundles() -> None:
    assert (RIGID.width, RIGID.state_type, RIGID.length_column) == (6, TetherState, 4)
    assert (ELASTIC.width, ELASTIC.state_type, ELASTIC.length_column) == (8, ElasticTetherState, 6)
    assert ELASTIC.state_fields == ELASTIC_STATE_FIELDS
    assert RIGID.measurable and not ELASTIC.measurable  # the estimators integrate the rigid Eqs. (1)-(3)


def test_registry_holds_every_model_params_accepts() -> None:
    """Each name TetherParams accepts has exactly one bundle, under its own name."""
    assert tuple(MODELS) == TETHER_MODELS
    assert all(model.name == name for name, model in MODELS.items())
    for name in TETHER_MODELS:
        kernels = task_kernels(TetherParams(tether_model=name), RewardConfig(), 2)
        assert kernels.model is MODELS[name] and kernels.width == MODELS[name].width


def test_the_model_choice_is_made_in_one_place() -> None:
    """No module of the packages tests the model's name outside TetherParams (where it is validated):
    everything else asks its bundle (``tether_model_of``)."""
    pattern = re.compile(r"is_elastic|tether_model\s*[!=]=|==\s*\"(elastic|rigid)\"")
    found = {
        path.relative_to(REPO).as_posix()
        for package in ("tether_env", "baselines", "agents", "scripts")
        for path in (REPO / package).rglob("*.py")
        if pattern.search(path.read_text())
    }
    assert found <= {"tether_env/params.py"}, sorted(found)
