"""Client of dock_connector_emulator's control socket (JSON lines over a UNIX stream socket).

One request per connection: the command object, one line; the reply object, one line
(``{"ok": true, ...}`` or ``{"ok": false, "error": ...}``). The commands are listed in
nodes/dock_connector_emulator. Plain Python, no ROS: used by the integration tests and by hand.
"""
from __future__ import annotations

import json
import socket
import time


class EmulatorRefused(RuntimeError):
    """The emulator answered ``{"ok": false}``."""


def emulator_request(path: str, command: dict, timeout: float = 5.0, check: bool = True) -> dict:
    """Send ``command`` to the emulator's control socket at ``path``; its reply.

    Raises EmulatorRefused (naming the command and the reply) when ``check`` and the reply is
    not ok, OSError when the socket cannot be reached within ``timeout`` s.
    """
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as s:
        s.settimeout(timeout)
        s.connect(path)
        s.sendall((json.dumps(command) + "\n").encode())
        reply = b""
        while not reply.endswith(b"\n"):
            chunk = s.recv(1 << 20)
            if not chunk:
                break
            reply += chunk
    answer = json.loads(reply.decode())
    if check and not answer.get("ok"):
        raise EmulatorRefused(f"the emulator refused {command}: {answer}")
    return answer


def wait_for_emulator(path: str, timeout: float, poll: float = 0.1) -> dict:
    """Wait (wall s) until the emulator's control socket answers ``stats``; that reply.

    The socket appears only once the emulator has started; the last error is raised after
    ``timeout``.
    """
    deadline = time.monotonic() + timeout
    while True:
        try:
            return emulator_request(path, {"cmd": "stats"})
        except (OSError, ValueError):   # not listening yet, or a half-written first reply
            if time.monotonic() > deadline:
                raise
            time.sleep(poll)
