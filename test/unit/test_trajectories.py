import json
import math
import os

import pytest

from leela_docking.core.geometry import Pose2D
from leela_docking.core.station import StationDatabase

CONFIG = os.path.join(os.path.dirname(__file__), "..", "..", "config", "stations.yaml")
STATION = StationDatabase.from_yaml_file(CONFIG).get("room301")


def test_paths_are_drawn_in_the_station_frame():
    from leela_docking.analysis.trajectories import to_station_frame
    docked = STATION.pose.compose(STATION.mating_pose(0.18))
    (p,) = to_station_frame(STATION, [list(docked)])
    assert (p.x, p.y) == pytest.approx((0.18, 0.0)) and abs(abs(p.yaw) - math.pi) < 1e-9


@pytest.fixture
def saved_figures(monkeypatch):
    """Every matplotlib figure saved while the test runs, as it was when saved."""
    pytest.importorskip("matplotlib")
    from matplotlib.figure import Figure
    saved = []
    original = Figure.savefig

    def savefig(fig, *args, **kwargs):
        saved.append(fig)
        return original(fig, *args, **kwargs)
    monkeypatch.setattr(Figure, "savefig", savefig)
    return saved


def assert_png(path, inches):
    """``path`` is a PNG of ``inches`` (width, height) at the saving dpi, not one flat colour."""
    import matplotlib
    from matplotlib.image import imread
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10000
    pixels = imread(str(path))
    dpi = matplotlib.rcParams["savefig.dpi"]
    dpi = matplotlib.rcParams["figure.dpi"] if dpi == "figure" else dpi
    assert (pixels.shape[1], pixels.shape[0]) == (round(inches[0] * dpi), round(inches[1] * dpi))
    assert pixels[..., :3].std() > 0.05, "a blank picture"
    return pixels


def has_colour(pixels, colour, at_least=20):
    """At least ``at_least`` pixels of ``colour`` (a matplotlib colour name), whatever the
    alpha or antialiasing it was blended onto the white background with: their ink (1 - rgb)
    points the colour's way and is at least a third of it."""
    import numpy as np
    from matplotlib.colors import to_rgb
    want = 1.0 - np.array(to_rgb(colour))
    ink = 1.0 - pixels[..., :3].reshape(-1, 3)
    norm = np.linalg.norm(ink, axis=1)
    cosine = ink @ want / np.maximum(norm * np.linalg.norm(want), 1e-9)
    return int(np.count_nonzero((cosine > 0.995) & (norm > np.linalg.norm(want) / 3.0))) >= at_least


def path_lines(ax):
    """(x, y) lists of the figure's lines of more than one point (the paths, and the axis line)."""
    return [(list(line.get_xdata()), list(line.get_ydata())) for line in ax.lines if len(line.get_xdata()) > 1]


def test_plot_of_a_results_file(tmp_path, saved_figures, capsys):
    from leela_docking.analysis.trajectories import main
    path = [list(STATION.pose.compose(Pose2D(x, 0.02 * x, math.pi))) for x in (0.8, 0.6, 0.4, 0.2)]
    results = {"cycles": [{"cycle": 1, "docked": True, "path": path}, {"cycle": 2, "docked": False}],
               "summary": "RESULT docked=1/2", "meta": {"station": "room301", "stations_file": CONFIG,
                                                        "robot_connector_x": 0.18}}
    src = tmp_path / "run.json"
    src.write_text(json.dumps(results))
    assert main([str(src)]) == 0
    png = tmp_path / "run.png"
    assert f"1 docking paths in {png}" in capsys.readouterr().out
    pixels = assert_png(png, (8.5, 3.6))                  # plot_docking_paths' figsize
    assert not has_colour(pixels, "tab:red", at_least=1)      # no failed path (red) drawn
    # What was drawn: the one recorded path in the station frame, the other cycle had none.
    (fig,) = saved_figures
    (ax,) = fig.axes
    assert "room301 (1 cycles" in ax.get_title()
    drawn = [xy for xy in path_lines(ax) if len(xy[0]) == len(path)]
    assert len(drawn) == 1
    assert drawn[0][0] == pytest.approx([0.8, 0.6, 0.4, 0.2]) and drawn[0][1] == pytest.approx(
        [0.016, 0.012, 0.008, 0.004])
    labels = ax.get_legend_handles_labels()[1]
    assert {"docking path (red: failed)", "station body", "approach point", "target T (2a)",
            "mating point"} <= set(labels)
    mating = [line for line in ax.lines if line.get_label() == "mating point"][0]
    assert list(mating.get_xdata()) == pytest.approx([STATION.mating_pose(0.18).x])
    results["cycles"] = [{"cycle": 1, "docked": False}]   # cycles but no path at all: an error
    src.write_text(json.dumps(results))
    assert main([str(src)]) == 1


def test_plot_of_a_two_robot_run_shows_the_room(tmp_path, capsys, saved_figures):
    from leela_docking.analysis.trajectories import main
    middle = StationDatabase.from_yaml_file(CONFIG).get("room301_middle")
    paths = {s.name: [list(s.pose.compose(Pose2D(x, 0.0, math.pi))) for x in (0.8, 0.4, 0.2)]
             for s in (STATION, middle)}
    results = {"cycles": [{"robot": "leela1", "docked": True, "path": paths["room301"]},
                          {"robot": "leela2", "docked": True, "path": paths["room301_middle"]},
                          {"robot": "leela2", "docked": False}],
               "summary": "RESULT robots=2 docked=2/3", "collisions": 0,
               "robots": {"leela1": {"meta": {"stations_file": CONFIG}}, "leela2": {"meta": {}}}}
    src = tmp_path / "fleet.json"
    src.write_text(json.dumps(results))
    assert main([str(src)]) == 0
    assert f"2 docking paths of 2 robots in {tmp_path / 'fleet.png'}" in capsys.readouterr().out
    pixels = assert_png(tmp_path / "fleet.png", (7.5, 7.0))     # plot_fleet_paths' figsize
    assert has_colour(pixels, "C0") and has_colour(pixels, "C1")   # a colour per robot
    # What was drawn: each robot's path in map coordinates, in its own colour and labelled.
    (fig,) = saved_figures
    (ax,) = fig.axes
    assert "2 robots (2 docks" in ax.get_title() and "0 collisions" in ax.get_title()
    by_label = {line.get_label(): line for line in ax.lines if line.get_label() in ("leela1", "leela2")}
    assert set(by_label) == {"leela1", "leela2"}
    for robot, station in (("leela1", "room301"), ("leela2", "room301_middle")):
        line = by_label[robot]
        assert list(line.get_xdata()) == pytest.approx([p[0] for p in paths[station]])
        assert list(line.get_ydata()) == pytest.approx([p[1] for p in paths[station]])
        assert line.get_linestyle() == "-"            # docked
    assert by_label["leela1"].get_color() != by_label["leela2"].get_color()
    assert {t.get_text() for t in ax.texts} >= {"room301", "room301_middle"}
