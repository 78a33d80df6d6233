"""YAML parameter files written from parameter dataclasses, their one source of defaults.

A parameter dataclass states each default once, with its unit and meaning in the comment on its
line (``timeout: float = 0.3  # s, a command older than this is stale``). Comment lines indented
deeper than the field continue that comment; comment lines at the field's own indentation above
it head it (a section's title or the reason for a default), and a blank line above it in the
class stays a blank line in the file. ``render_file`` turns such classes into the YAML file a
launch file loads, with the same values and the same comments, so the file can be generated and
checked rather than kept equal by hand (``leela_docking.params.config_files``).
"""
from __future__ import annotations

import ast
import inspect
import io
import json
import math
import textwrap
import tokenize
from dataclasses import MISSING, dataclass, field, fields
from typing import Any, Dict, List, Tuple

import yaml

COMMENT_COLUMN = 31  # where a top-level value's comment starts (longer lines get one space)


@dataclass(frozen=True)
class FieldComments:
    """The comments of one dataclass field, each line without its ``#``."""

    heading: Tuple[str, ...] = ()    # comment lines above the field
    trailing: Tuple[str, ...] = ()   # the comment on its line and the lines continuing it
    blank_before: bool = False       # a blank line separates it from what is above


@dataclass(frozen=True)
class Block:
    """One dataclass's fields at one level of a YAML file, under ``key`` ("" = at that level),
    followed by its ``children`` (nested dataclasses, e.g. a node's ``~motor`` namespace)."""

    cls: type
    key: str = ""
    skip: Tuple[str, ...] = ()       # fields that are not parameters here (moved, set by launch)
    children: Tuple["Block", ...] = ()
    column: int = COMMENT_COLUMN


@dataclass(frozen=True)
class ParamFile:
    """A YAML file under config/: its header comment and its blocks."""

    name: str                        # e.g. "docking.yaml"
    header: str                      # comment text, one line per line, without ``#``
    blocks: Tuple[Block, ...] = field(default_factory=tuple)


def field_comments(cls) -> Dict[str, FieldComments]:
    """The comments of each field of the dataclass ``cls``, read from its source."""
    source = textwrap.dedent(inspect.getsource(cls))
    lines = source.splitlines()
    classdef = ast.parse(source).body[0]
    names = {f.name for f in fields(cls)}
    statements = [s for s in classdef.body
                  if isinstance(s, ast.AnnAssign) and isinstance(s.target, ast.Name) and s.target.id in names]
    comments = {}  # line number -> (column, text after '#', alone on its line)
    for token in tokenize.generate_tokens(io.StringIO(source).readline):
        if token.type == tokenize.COMMENT:
            row, column = token.start
            comments[row] = (column, token.string[1:], not lines[row - 1][:column].strip())
    first = classdef.body[0]
    done = first.end_lineno if _is_docstring(first) else classdef.lineno   # last line accounted for
    result: Dict[str, FieldComments] = {}
    for statement in statements:
        above = range(done + 1, statement.lineno)
        heading = [comments[r][1] for r in above if r in comments and comments[r][2]]
        blank = bool(result) and any(not lines[r - 1].strip() for r in above)
        trailing = [comments[r][1] for r in range(statement.lineno, statement.end_lineno + 1)
                    if r in comments and not comments[r][2]]
        row, limit = statement.end_lineno + 1, _next_statement(classdef, statement, len(lines) + 1)
        while (row < limit and row in comments and comments[row][2]
               and comments[row][0] > statement.col_offset):   # alone and indented deeper: continued
            trailing.append(comments[row][1])
            row += 1
        result[statement.target.id] = FieldComments(tuple(heading), tuple(trailing), blank)
        done = row - 1
    return result


def _is_docstring(node) -> bool:
    return isinstance(node, ast.Expr) and isinstance(getattr(node, "value", None), ast.Constant) \
        and isinstance(node.value.value, str)


def _next_statement(classdef, statement, end: int) -> int:
    """The line of the class body's statement after ``statement``, else ``end`` (the source's
    end: comment lines after a class's last statement lie outside its end_lineno)."""
    later = [s.lineno for s in classdef.body if s.lineno > statement.end_lineno]
    return min(later) if later else end


def yaml_value(value: Any, name: str = "") -> str:
    """``value`` as a YAML flow scalar or list that reads back as the same value."""
    if isinstance(value, bool):
        text = "true" if value else "false"
    elif isinstance(value, int):
        text = str(value)
    elif isinstance(value, float):
        if not math.isfinite(value):
            raise ValueError(f"{name}: a default must be finite to be written, got {value!r}")
        text = repr(value)
        if "e" in text and "." not in text:   # YAML 1.1 reads 1e-06 as text, 1.0e-06 as a number
            mantissa, exponent = text.split("e")
            text = f"{mantissa}.0e{exponent}"
    elif isinstance(value, str):
        text = value if value and _plain(value) else json.dumps(value)
    elif isinstance(value, (list, tuple)):
        text = "[" + ", ".join(yaml_value(item, name) for item in value) + "]"
    else:
        raise ValueError(f"{name}: cannot write a default of type {type(value).__name__} ({value!r})")
    expected = list(value) if isinstance(value, tuple) else value
    if _normalised(yaml.safe_load(text)) != _normalised(expected):
        raise ValueError(f"{name}: {value!r} would read back as {yaml.safe_load(text)!r}")
    return text


def _plain(text: str) -> bool:
    """Whether ``text`` can stand unquoted in a flow context and still read back as itself."""
    if any(c in text for c in ",[]{}#&*!|>'\"%@`") or text != text.strip() or ": " in text:
        return False
    try:
        return yaml.safe_load(text) == text
    except yaml.YAMLError:
        return False


def _normalised(value):
    if isinstance(value, (list, tuple)):
        return [_normalised(v) for v in value]
    return value


def default_of(f) -> Any:
    """A dataclass field's default value (its factory called)."""
    if f.default is not MISSING:
        return f.default
    if f.default_factory is not MISSING:
        return f.default_factory()
    raise ValueError(f"{f.name}: has no default, so it cannot be written to a parameter file")


def block_lines(block: Block, indent: str = "") -> List[str]:
    """The YAML lines of one block and its children."""
    lines: List[str] = []
    inner = indent
    if block.key:
        lines.append(f"{indent}{block.key}:")
        inner = indent + "  "
    comments = field_comments(block.cls)
    unknown = sorted(set(block.skip) - set(comments))
    if unknown:
        raise ValueError(f"{block.cls.__name__}: skip names fields it does not have: {unknown}")
    for f in fields(block.cls):
        if f.name in block.skip:
            continue
        c = comments.get(f.name, FieldComments())
        if c.blank_before and lines and lines[-1]:
            lines.append("")
        lines.extend(f"{inner}#{text}" for text in c.heading)
        entry = f"{inner}{f.name}: {yaml_value(default_of(f), f.name)}"
        if not c.trailing:
            lines.append(entry)
            continue
        wanted = block.column + len(inner)    # nested blocks: their comments move right with them
        column = wanted if len(entry) < wanted else len(entry) + 1
        lines.append(f"{entry:<{column}}#{c.trailing[0]}")
        lines.extend(f"{'':<{column}}#{text}" for text in c.trailing[1:])
    for child in block.children:
        lines.extend(block_lines(child, inner))
    return lines


def render_file(spec: ParamFile) -> str:
    """The text of the YAML file ``spec``."""
    lines = [f"# {text}".rstrip() for text in spec.header.strip("\n").splitlines()]
    for block in spec.blocks:
        lines.append("")     # after the header, and between blocks
        lines.extend(block_lines(block))
    return "\n".join(line.rstrip() for line in lines) + "\n"


def defaults_of(spec: ParamFile) -> Dict[str, Any]:
    """The values ``spec``'s file holds, as yaml.safe_load reads them (for checking a file)."""
    values: Dict[str, Any] = {}
    for block in spec.blocks:
        _add_block(values, block)
    return values


def _add_block(values: Dict[str, Any], block: Block) -> None:
    target = values.setdefault(block.key, {}) if block.key else values
    for f in fields(block.cls):
        if f.name not in block.skip:
            target[f.name] = _normalised(default_of(f))
    for child in block.children:
        _add_block(target, child)
