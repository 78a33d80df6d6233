"""What the ROS bench scripts share: a free port for their own master, and XML-RPC calls to a ROS
master or node with a time limit (a hung master or node must not hang a benchmark)."""
from __future__ import annotations

import socket
import xmlrpc.client


def free_port() -> int:
    """A TCP port free on 127.0.0.1 now (for ``roslaunch -p``)."""
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


class TimeoutTransport(xmlrpc.client.Transport):
    """An XML-RPC transport whose connections time out after ``timeout`` s."""

    def __init__(self, timeout: float):
        super().__init__()
        self._timeout = timeout

    def make_connection(self, host):
        conn = super().make_connection(host)
        conn.timeout = self._timeout
        return conn


def ros_call(uri: str, method: str, caller: str, *args, timeout: float = 5.0):
    """One ROS XML-RPC call (``method(caller, *args)``) on a fresh connection closed after it;
    its value, or RuntimeError with the answer's message."""
    with xmlrpc.client.ServerProxy(uri, transport=TimeoutTransport(timeout)) as proxy:
        code, msg, value = getattr(proxy, method)(caller, *args)
    if code != 1:
        raise RuntimeError(f"{method}: {msg}")
    return value
