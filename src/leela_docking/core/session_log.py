"""A docking session's inputs and outputs as JSON lines, and their replay into a fresh session.

``SessionRecorder`` wraps a ``DockingSession``: every call the driver makes (leela_docking_core
with ``~session_log``, or the verifier's lockstep world) is written as one JSON object per line,
``{"call": name, "args": [...], "out": ...}``, floats in full precision. ``replay`` feeds the
same calls to a new session and compares every output (command, state, result, message of
``step`` and ``cancel``): the commands the robot's node computed must come out bit for bit from
the pure object, or something outside it took part in the decision.
"""
from __future__ import annotations

import json
from typing import IO, Any, Callable, Dict, Iterable, List

import numpy as np

from .errors import DockingError, DockingResult
from .geometry import Pose2D, Transform3D
from .session import DockingSession, MarkerSighting

# Calls with plain (JSON) arguments, logged and replayed as they are.
PLAIN_CALLS = ("on_endstop", "on_obstacle", "on_battery", "on_mux_selected", "mux_taken", "mux_released",
               "mux_reachable", "start", "drop")


def _transform(t: Transform3D) -> list:
    return [np.asarray(t.rotation, dtype=float).ravel().tolist(), np.asarray(t.translation, dtype=float).tolist()]


def transform_from_log(data) -> Transform3D:
    """A Transform3D as a log writes it ([rotation row-major, translation])."""
    return Transform3D(np.array(data[0], dtype=float).reshape(3, 3), np.array(data[1], dtype=float))


def _output(out) -> Dict[str, Any]:
    return {"command": [float(out.command[0]), float(out.command[1])], "state": int(out.state),
            "result": None if out.result is None else int(out.result), "message": out.message}


class SessionRecorder:
    """A ``DockingSession`` that writes every call to ``stream``; otherwise the session itself."""

    def __init__(self, session: DockingSession, stream: IO[str]):
        self.session = session
        self.stream = stream

    def __getattr__(self, name):
        return getattr(self.session, name)

    def _log(self, call: str, args: list, out: Any = None) -> None:
        self.stream.write(json.dumps({"call": call, "args": args, "out": out}) + "\n")

    def on_odometry(self, stamp: float, pose: Pose2D) -> None:
        self._log("on_odometry", [float(stamp), [float(v) for v in pose]])
        self.session.on_odometry(stamp, pose)

    def on_markers(self, now: float, stamp: float, detections):
        self._log("on_markers", [float(now), float(stamp),
                                 [[int(d.marker_id), _transform(d.base_T_camera), _transform(d.camera_T_marker)]
                                  for d in detections]])
        return self.session.on_markers(now, stamp, detections)

    def step(self, now: float):
        out = self.session.step(now)
        self._log("step", [float(now)], _output(out))
        return out

    def cancel(self, result: DockingResult = DockingResult.PREEMPTED, message: str = "goal cancelled"):
        out = self.session.cancel(result, message)
        self._log("cancel", [int(result), message], _output(out))
        return out

    def flush(self) -> None:
        self.stream.flush()


def _plain(name: str) -> Callable:
    def call(self, *args):
        self._log(name, [a if not isinstance(a, (np.floating, np.integer, np.bool_)) else a.item() for a in args])
        return getattr(self.session, name)(*args)
    call.__name__ = name
    return call


for _name in PLAIN_CALLS:
    setattr(SessionRecorder, _name, _plain(_name))


def read_log(lines: Iterable[str]) -> List[Dict[str, Any]]:
    """The calls of a log (ValueError naming a line that is not a call)."""
    calls = []
    for number, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        try:
            call = json.loads(line)
            call["call"], call["args"]
        except (ValueError, KeyError, TypeError) as error:
            raise ValueError(f"session log line {number}: not a call ({error})") from None
        calls.append(call)
    return calls


class Mismatch(Dict[str, Any]):
    """One output that differs: the call's index, its name, the logged and the replayed output."""


def replay(calls: Iterable[Dict[str, Any]], session: DockingSession) -> "tuple[int, List[Mismatch]]":
    """Feed ``calls`` to ``session``; (outputs compared, mismatches)."""
    compared = 0
    mismatches: List[Mismatch] = []
    for index, c in enumerate(calls):
        name, args = c["call"], c["args"]
        if name == "on_odometry":
            session.on_odometry(args[0], Pose2D(*args[1]))
        elif name == "on_markers":
            session.on_markers(args[0], args[1], [MarkerSighting(d[0], transform_from_log(d[1]), transform_from_log(d[2]))
                                                  for d in args[2]])
        elif name == "step":
            out = _output(session.step(args[0]))
        elif name == "cancel":
            out = _output(session.cancel(DockingResult(args[0]), args[1]))
        elif name in PLAIN_CALLS:
            try:
                getattr(session, name)(*args)
            except DockingError:
                pass        # the node catches it too (a goal refused at its start)
        else:
            raise ValueError(f"session log call {index}: unknown call {name!r}")
        if name in ("step", "cancel"):
            compared += 1
            if out != c["out"]:
                mismatches.append(Mismatch(index=index, call=name, logged=c["out"], replayed=out))
    return compared, mismatches
