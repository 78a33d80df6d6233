"""The emulator's control client against a real UNIX socket server speaking JSON lines."""
import json
import os
import socket
import threading

import pytest

from leela_docking.sim.emulator_control import EmulatorRefused, emulator_request


@pytest.fixture
def server(tmp_path):
    """A one-shot server answering each request with ``replies[i]`` (split in two writes)."""
    path = str(tmp_path / "ctl.sock")
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    sock.bind(path)
    sock.listen(4)
    received, replies = [], []

    def serve():
        while True:
            try:
                conn, _ = sock.accept()
            except OSError:
                return
            with conn:
                data = b""
                while not data.endswith(b"\n"):
                    data += conn.recv(4096)
                received.append(json.loads(data))
                out = (json.dumps(replies.pop(0)) + "\n").encode()
                conn.sendall(out[:5])
                conn.sendall(out[5:])

    threading.Thread(target=serve, daemon=True).start()
    yield path, received, replies
    sock.close()
    os.unlink(path)


def test_a_request_and_its_reply(server):
    path, received, replies = server
    replies.append({"ok": True, "status": 4})
    assert emulator_request(path, {"cmd": "stats"}) == {"ok": True, "status": 4}
    assert received == [{"cmd": "stats"}]


def test_a_refusal_is_an_error_naming_the_command_unless_unchecked(server):
    path, _, replies = server
    replies.extend([{"ok": False, "error": "unknown cmd"}, {"ok": False, "error": "unknown cmd"}])
    with pytest.raises(EmulatorRefused, match="'cmd': 'fly'"):
        emulator_request(path, {"cmd": "fly"})
    assert emulator_request(path, {"cmd": "fly"}, check=False)["ok"] is False


def test_no_emulator_is_an_os_error(tmp_path):
    with pytest.raises(OSError):
        emulator_request(str(tmp_path / "none.sock"), {"cmd": "stats"}, timeout=0.5)
