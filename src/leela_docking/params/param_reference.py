"""docs/parameters.md, the parameter reference: one table per node, written from the dataclasses.

It reads what ``leela_docking.params.config_files`` writes to config/*.yaml (the same specs, the same
fields, the same defaults and comments, through ``param_yaml``), so the reference, the YAML files
and the nodes' readers cannot disagree. After changing a default or its comment::

    python3 -m leela_docking.params.param_reference --write     # rewrite docs/parameters.md
    python3 -m leela_docking.params.param_reference --check     # exit 1 if it differs

A field's unit is the first word of its comment when that is a unit (``s``, ``m``, ``rad/s``,
``1`` for a pure number, ...); the rest of the comment is its meaning.
"""
from __future__ import annotations

import re
import sys
from dataclasses import fields
from typing import Iterator, List, Optional, Tuple

from ..core.config import package_file
from .config_files import PARAM_FILES
from .generated import GeneratedFile, main as generated_main, stale
from .param_yaml import Block, FieldComments, ParamFile, default_of, field_comments, yaml_value

# The node whose private namespace each file fills; None: each top-level block's key is a node
# (a file loaded at the robot's namespace, e.g. simulation.yaml). A new file must be added here.
NODE_OF_FILE = {
    "docking.yaml": "leela_docking_core",
    "cmd_vel_watchdog.yaml": "cmd_vel_watchdog",
    "cmd_vel_standby.yaml": "cmd_vel_standby",
    "lidar_safety.yaml": "lidarSafety",
    "dock_connector.yaml": "dock_connector",
    "marker_detector.yaml": "marker_detector",
    "station_manager.yaml": "station_manager",
    "preflight.yaml": "preflight",
    "teach_station.yaml": "teach_station",
    "testing.yaml": "leela_docking_testing",
    "detector_relays.yaml": None,
    "simulation.yaml": None,
    "camera_renderer.yaml": None,
}

_UNIT = re.compile(
    r"^(sim s|px RMS|grey levels|marker sides|full turns|detections|frames|cells|1/\(rad/s\)"
    r"|m/s\^2|rad/s\^2|rad/s|m/s|deg/m|bit/s|V/A|1/m|1/s"
    r"|Hz|rad|deg|ohm|Ah|px|mm|s|m|V|A|1)(?=$|[ ,;:)(])")

HEADER = """# Parameter reference

Every parameter of every node, with its unit, default and meaning, one table per node. Generated
from the parameter dataclasses (the one home of each default) by
`python3 -m leela_docking.params.param_reference --write`; a unit test fails while this file differs
from what they write, so change a default or its comment in the dataclass, not here. The same
values, with longer notes on groups of parameters, are in the YAML files under `config/` the
launch files load (`python3 -m leela_docking.params.config_files` writes them). Names with a `/` are in
a sub-namespace of the node's private namespace (`~motor/deadband`). Unit `1`: a plain number.
Parameters the launch files set themselves (`stations_file`, a start pose, seeds) are not listed.
"""


def split_unit(comment: str) -> Tuple[str, str]:
    """(unit, meaning) of a field's comment: ``"s, a command older than this is stale"`` ->
    ``("s", "a command older than this is stale")``. Without a leading unit: ``("", comment)``;
    where the unit reads on into the sentence (``"s of wall time"``) the meaning keeps it."""
    text = comment.strip()
    match = _UNIT.match(text)
    if not match:
        return "", text
    unit, rest = match.group(1), text[match.end():]
    if not rest:
        return unit, ""
    if rest[0] in ",;:":
        return unit, rest[1:].strip()
    if rest.startswith(" ("):
        return unit, rest.strip()
    return unit, text


def _rows(block: Block, prefix: str = "") -> Iterator[Tuple[str, str, str, str]]:
    """(name, unit, default, meaning) of a block's fields and its children's."""
    comments = field_comments(block.cls)
    for f in fields(block.cls):
        if f.name in block.skip:
            continue
        trailing = comments.get(f.name, FieldComments()).trailing
        unit, meaning = split_unit(" ".join(t.strip() for t in trailing))
        yield prefix + f.name, unit, yaml_value(default_of(f), f.name), meaning
    for child in block.children:
        yield from _rows(child, f"{prefix}{child.key}/" if child.key else prefix)


def node_tables(spec: ParamFile) -> List[Tuple[str, List[Tuple[str, str, str, str]]]]:
    """(node, rows) of the nodes whose parameters ``spec``'s file holds."""
    if spec.name not in NODE_OF_FILE:
        raise ValueError(f"{spec.name}: no node named for it in param_reference.NODE_OF_FILE")
    node: Optional[str] = NODE_OF_FILE[spec.name]
    if node is not None:
        rows = []
        for block in spec.blocks:
            rows.extend(_rows(block, f"{block.key}/" if block.key else ""))
        return [(node, rows)]
    tables = []
    for block in spec.blocks:
        if not block.key:
            raise ValueError(f"{spec.name}: a block without a key has no node to belong to")
        tables.append((block.key, list(_rows(block))))
    return tables


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def render(specs: Tuple[ParamFile, ...] = PARAM_FILES) -> str:
    """The text of docs/parameters.md."""
    sections = []
    for spec in specs:
        for node, rows in node_tables(spec):
            sections.append((node, spec.name, rows))
    lines = [HEADER.rstrip("\n"), "", "Nodes: " + ", ".join(
        f"[{node}](#{node.lower()})" for node, _, _ in sections) + ".", ""]
    for node, name, rows in sections:
        lines += [f"## {node}", "", f"`config/{name}` ({len(rows)} parameters)", "",
                  "| name | unit | default | meaning |", "|---|---|---|---|"]
        lines += [f"| `{n}` | {_cell(u)} | `{_cell(d)}` | {_cell(m)} |" for n, u, d, m in rows]
        lines.append("")
    return "\n".join(line.rstrip() for line in lines)


def reference_path() -> str:
    return package_file("docs", "parameters.md")


def is_stale(path: Optional[str] = None) -> bool:
    """Whether the file at ``path`` (default docs/parameters.md) is not what ``render`` writes."""
    return bool(stale([GeneratedFile(path or reference_path(), render)]))


def main(argv=None) -> int:
    return generated_main(argv, __doc__.split("\n")[0], "leela_docking.params.param_reference",
                          "the parameter dataclasses", lambda names: [GeneratedFile(reference_path(), render)])


if __name__ == "__main__":
    sys.exit(main())
