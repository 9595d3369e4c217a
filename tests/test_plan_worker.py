"""archie_gait.plan_worker: the walk planned in a forked child is the walk planned in the process
(the same floats), a refusal keeps the planner's reason, and the child is reaped."""
from __future__ import annotations

import dataclasses
import os

import numpy as np
import pytest

from archie_gait.gait_node import SPEC
from archie_gait.plan_worker import PlanWorker, plan_from_values

pytestmark = pytest.mark.timeout(120)

DEFAULTS = {p.name: p.default for p in SPEC}


def _same(a, b) -> None:
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            assert x.dtype == y.dtype and x.shape == y.shape and x.tobytes() == y.tobytes(), f.name
        elif dataclasses.is_dataclass(x):
            _same(x, y)
        elif isinstance(x, (list, tuple)) and x and dataclasses.is_dataclass(x[0]):
            for u, v in zip(x, y):
                _same(u, v)
        else:
            assert x == y, f.name


def test_the_childs_plan_is_the_processs():
    values = {**DEFAULTS, "step_lengths_m": [0.2, 0.3, 0.25], "control_rate_hz": 100.0}
    from archie_description.model import load_model
    worker = PlanWorker(load_model())
    pid = worker.pid
    assert pid is not None
    plan = worker.plan(values)
    _same(plan, plan_from_values(values))
    assert worker.pid is None
    with pytest.raises(ChildProcessError):
        os.waitpid(pid, 0)  # reaped


def test_a_refusal_names_the_parameter_as_in_the_process():
    values = {**DEFAULTS, "n_steps": 2, "step_length_m": 0.45}  # past the legs' reach at some sample
    with pytest.raises(ValueError) as here:
        plan_from_values(values)
    with pytest.raises(ValueError) as there:
        PlanWorker().plan(values)
    assert type(there.value) is type(here.value) and str(there.value) == str(here.value)
    assert str(there.value).startswith("step_length_m (via n_steps)")


def test_close_without_a_plan_ends_the_child():
    worker = PlanWorker()
    pid = worker.pid
    worker.close()
    with pytest.raises(ChildProcessError):
        os.waitpid(pid, 0)
    in_process = PlanWorker(enabled=False)
    assert in_process.pid is None
    _same(in_process.plan(DEFAULTS), plan_from_values(DEFAULTS))
