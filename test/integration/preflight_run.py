"""Running nodes/preflight from a rostest node: a subprocess with a short window, its exit code
and its table parsed by check name (leela_docking.tools.preflight.parse_table)."""
import itertools
import subprocess
from typing import Dict, NamedTuple

import roslib.packages
import rosgraph

from leela_docking.tools.preflight import FAIL, CheckResult, parse_table

WINDOW = 1.5      # s of wall time: the simulated and the test's inputs are all >= 5 Hz
_runs = itertools.count()


class Run(NamedTuple):
    code: int
    output: str                        # stdout (the table) and stderr (the node's log)
    table: Dict[str, CheckResult]

    def failed(self):
        return {name for name, r in self.table.items() if r.status == FAIL}


def run_preflight(*args, window: float = WINDOW, timeout: float = 60.0) -> Run:
    """nodes/preflight with private parameters ``args`` (``_name:=value``)."""
    executable = roslib.packages.find_node("leela_docking", "preflight")[0]
    # Private parameters stay on the parameter server: one node name per run.
    cmd = [executable, f"__name:=preflight_{next(_runs)}", f"_window:={window}"] + list(args)
    proc = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, timeout=timeout)
    out, err = proc.stdout.decode(errors="replace"), proc.stderr.decode(errors="replace")
    try:
        table = parse_table(out)
    except StopIteration:
        table = {}
    return Run(proc.returncode, out + err, table)


def publishers_of(topic: str, caller: str = "/preflight_test"):
    """The nodes the master lists as publishers of ``topic`` (resolved)."""
    pubs, _, _ = rosgraph.Master(caller).getSystemState()
    return next((nodes for t, nodes in pubs if t == topic), [])


class PreflightAssertions:
    """Assertions on a Run's table, for a unittest.TestCase."""

    def assert_line(self, run, name, status, value="", fix=""):
        """The line ``name`` has ``status``; its value and fix contain ``value`` and ``fix``."""
        r = run.table.get(name)
        self.assertIsNotNone(r, f"no line {name!r} in\n{run.output}")
        self.assertEqual(r.status, status, f"{name}: {r}\n{run.output}")
        self.assertIn(value, r.value, run.output)
        self.assertIn(fix, r.fix, run.output)
