"""sim.obstacles' marker numbers are visualization_msgs/Marker's."""
import pytest

Marker = pytest.importorskip("visualization_msgs.msg").Marker

from leela_docking.sim import obstacles  # noqa: E402


@pytest.mark.parametrize("name", ["CUBE", "CYLINDER", "LINE_STRIP", "ADD", "MODIFY", "DELETE", "DELETEALL"])
def test_marker_numbers_match_the_message(name):
    core = obstacles.ADD if name == "MODIFY" else getattr(obstacles, name)
    assert getattr(Marker, name) == core
