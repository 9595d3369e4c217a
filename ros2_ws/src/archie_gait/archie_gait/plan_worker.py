"""Plan the walk in a forked child process while the gait node starts (ROS-free).

The gait node's start-up is the critical path to tick 0 of a walk: rclpy and the node, then
Pinocchio and scipy's imports and plan_walk, one after the other. `PlanWorker(model)` forks at
the start of the node's process, before rclpy and its threads (numpy and the model, which both
need, are loaded once, before the fork); the child imports the planner at once and waits for
the node's parameter values, while the parent imports rclpy and creates the node (on the other
core). `plan(values)` sends the values and
returns the child's WalkPlan, pickled: the same floats as a plan made in the process (tested).
A refused walk (a bad parameter, an unreachable step) raises ValueError with the planner's
reason, as `plan_from_values` does. Without fork (or `enabled=False`) it plans in the process.

The child ignores SIGINT and SIGTERM (the node's own shutdown handles them) and ends when the
pipe from the parent closes: after its one plan, or when the parent ends or calls `close()`.
"""
from __future__ import annotations

import os
import pickle
import signal
import struct
import traceback

_LENGTH = struct.Struct("<Q")  # byte count before each pickled message


def plan_from_values(values: dict, model=None):
    """The WalkPlan of the gait node's parameter values (archie_gait.gait_node SPEC names) for
    `model` (None: the default ArchieModel); ValueError naming the parameter (an unreachable
    step included) if the walk is refused."""
    from archie_description.model import load_model

    from .gait_node import _renamed, gait_params_from
    from .leg_kinematics import IKError
    from .planner import plan_walk
    model = load_model() if model is None else model
    params = gait_params_from(values, model)
    try:
        return plan_walk(model, params)
    except IKError as exc:
        raise _renamed(exc, values["n_steps"]) from None


def _write(fd: int, data: bytes) -> None:
    view = memoryview(_LENGTH.pack(len(data)) + data)
    while view:
        view = view[os.write(fd, view):]


def _read_exact(fd: int, n: int) -> bytes | None:
    chunks, left = [], n
    while left:
        chunk = os.read(fd, min(left, 1 << 20))
        if not chunk:
            return None  # the other end closed
        chunks.append(chunk)
        left -= len(chunk)
    return b"".join(chunks)


def _read(fd: int) -> bytes | None:
    head = _read_exact(fd, _LENGTH.size)
    return None if head is None else _read_exact(fd, _LENGTH.unpack(head)[0])


def _outcome(values: dict, model) -> tuple[str, object]:
    try:
        return "plan", plan_from_values(values, model)
    except ValueError as exc:
        return "refused", (type(exc), str(exc))
    except Exception:  # noqa: BLE001 - the parent raises it with this traceback
        return "error", traceback.format_exc()


def _child(values_fd: int, result_fd: int, model) -> None:
    """The forked child: import the planner, plan once, send the outcome, end (never returns)."""
    code = 0
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        import scipy.linalg  # noqa: F401 - the planner's imports before the values come

        from . import planner  # noqa: F401
        data = _read(values_fd)
        if data is not None:
            _write(result_fd, pickle.dumps(_outcome(pickle.loads(data), model), protocol=pickle.HIGHEST_PROTOCOL))
    except BaseException:  # noqa: BLE001 - the parent sees the closed pipe and plans itself
        code = 1
    finally:
        os._exit(code)


class PlanWorker:
    """One walk of `model` (None: the default ArchieModel, loaded where it is planned) planned in
    a child process forked now (see the module docstring)."""

    def __init__(self, model=None, enabled: bool = True):
        self.model, self.pid = model, None
        if not enabled or not hasattr(os, "fork"):
            return
        values_r, values_w = os.pipe()
        result_r, result_w = os.pipe()
        pid = os.fork()
        if pid == 0:
            os.close(values_w)
            os.close(result_r)
            _child(values_r, result_w, model)
        os.close(values_r)
        os.close(result_w)
        self.pid, self._values_w, self._result_r = pid, values_w, result_r

    def plan(self, values: dict):
        """The WalkPlan of `values` (plan_from_values, in the child if there is one)."""
        if self.pid is None:
            return plan_from_values(values, self.model)
        try:
            _write(self._values_w, pickle.dumps(dict(values), protocol=pickle.HIGHEST_PROTOCOL))
            data = _read(self._result_r)
        except OSError:
            data = None
        finally:
            self.close()
        if data is None:  # the child ended without an answer: plan here
            return plan_from_values(values, self.model)
        kind, payload = pickle.loads(data)
        if kind == "plan":
            return payload
        if kind == "refused":
            exc_type, message = payload
            raise exc_type(message)
        raise RuntimeError(f"planning in the child process failed:\n{payload}")

    def close(self) -> None:
        """Close the pipes (the child ends) and reap the child; idempotent."""
        if self.pid is None:
            return
        for fd in (self._values_w, self._result_r):
            try:
                os.close(fd)
            except OSError:
                pass
        try:
            os.waitpid(self.pid, 0)
        except ChildProcessError:
            pass
        self.pid = None
