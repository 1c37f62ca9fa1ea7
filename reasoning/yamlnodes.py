"""A safe YAML reader that keeps line numbers: libyaml's event stream composed into plain nodes.

PyYAML's own composer resolves every scalar through Python regular expressions and recurses once
per nesting level (a deeply nested document crashes the C extension); this composer is iterative,
resolves nothing until a caller asks for a number or a name, limits the nesting depth, refuses
custom tags, rejects duplicate keys and measures alias expansion so that an "alias bomb" is an
error instead of an exhausted memory. Nothing is ever constructed into Python objects beyond
``str``, ``int``, ``float`` and the node tree itself.

Examples
--------
>>> root = compose("a: [1, 2]\\nb: x\\n", "demo.yaml")
>>> [key.value for key, _ in root.value]
['a', 'b']
>>> root.value[0][1].line
1
"""

from __future__ import annotations

import math
import re
from typing import Optional

import yaml

from .errors import short_text

__all__ = ["Node", "YamlError", "compose", "MAX_DEPTH"]

MAX_DEPTH = 64  # nesting levels; a mission needs five
_EXPANSION_SLACK = 100_000  # aliases may add this many nodes beyond 4x the written ones

try:  # libyaml is bundled with PyYAML's wheels; the pure-Python parser is the fallback
    _Loader = yaml.CSafeLoader
except AttributeError:  # pragma: no cover - depends on the PyYAML build
    _Loader = yaml.SafeLoader

_STD_TAGS = {
    "tag:yaml.org,2002:str", "tag:yaml.org,2002:int", "tag:yaml.org,2002:float",
    "tag:yaml.org,2002:bool", "tag:yaml.org,2002:null", "tag:yaml.org,2002:map",
    "tag:yaml.org,2002:seq",
}
_INT = re.compile(r"[-+]?(?:0|[1-9][0-9_]*)\Z")
_FLOAT = re.compile(r"[-+]?(?:\.[0-9]+|[0-9][0-9_]*(?:\.[0-9_]*)?)(?:[eE][-+]?[0-9]+)?\Z")
_SPECIAL = {".inf": math.inf, "+.inf": math.inf, "-.inf": -math.inf, ".nan": math.nan}
_NULL = {"", "~", "null", "Null", "NULL"}
_BOOL = {"true", "True", "TRUE", "false", "False", "FALSE", "yes", "Yes", "YES", "no", "No",
         "NO", "on", "On", "ON", "off", "Off", "OFF"}


class YamlError(ValueError):
    """Malformed YAML, with the 1-based line where the problem is."""

    def __init__(self, message: str, line: Optional[int] = None):
        super().__init__(message)
        self.message = message
        self.line = line


class Node:
    """A composed YAML node.

    ``kind`` is ``"map"`` (``value`` is a list of (key, value) node pairs, in file order),
    ``"seq"`` (a list of nodes) or ``"scalar"`` (the text as written). ``plain`` is true for an
    unquoted scalar, the only kind that may be read as a number. ``line`` is 1-based.
    """

    __slots__ = ("kind", "value", "line", "plain", "tag")

    def __init__(self, kind: str, value, line: int, plain: bool = False, tag: Optional[str] = None):
        self.kind = kind
        self.value = value
        self.line = line
        self.plain = plain
        self.tag = tag

    def __repr__(self) -> str:  # pragma: no cover - debugging aid
        return f"Node({self.kind}, line {self.line})"

    # --- typed reading -------------------------------------------------------------------
    def describe(self) -> str:
        """What this node is, for an error message."""
        if self.kind == "map":
            return "a mapping"
        if self.kind == "seq":
            return "a list"
        if self.tag == "tag:yaml.org,2002:str" or not self.plain:
            return f"the text '{short_text(self.value)}'"
        if self.value in _NULL:
            return "nothing (null)"
        if self.value in _BOOL:
            return f"the boolean '{self.value}'"
        return f"'{short_text(self.value)}'"

    def number(self) -> Optional[float]:
        """The scalar as a finite or infinite float, or None when it is not a plain number."""
        if self.kind != "scalar" or not self.plain or self.tag == "tag:yaml.org,2002:str":
            return None
        v = self.value
        if v in _SPECIAL or v.lower() in _SPECIAL:
            return _SPECIAL.get(v, _SPECIAL.get(v.lower()))
        if _INT.match(v) or _FLOAT.match(v):
            try:
                return float(v.replace("_", ""))
            except ValueError:  # pragma: no cover - the patterns exclude this
                return None
        return None

    def integer(self) -> Optional[int]:
        """The scalar as an int, or None when it is not a plain integer."""
        if self.kind != "scalar" or not self.plain or self.tag == "tag:yaml.org,2002:str":
            return None
        if _INT.match(self.value):
            try:
                return int(self.value.replace("_", ""))
            except ValueError:  # more digits than Python converts: no count we could use
                return None
        return None

    def is_null(self) -> bool:
        return self.kind == "scalar" and self.plain and self.value in _NULL


def _mark_line(mark) -> Optional[int]:
    return None if mark is None else mark.line + 1


def compose(text: str, path: str = "<string>") -> Node:
    """Compose one YAML document into a :class:`Node` tree.

    Raises
    ------
    YamlError
        On a syntax error, more than one document, an empty document, a custom tag, a
        duplicate mapping key, nesting deeper than :data:`MAX_DEPTH`, or aliases that expand to
        far more nodes than the file holds.
    """
    anchors: dict[str, Node] = {}
    stack: list[Node] = []  # open collections
    keys: list[Optional[Node]] = []  # for an open mapping, the key waiting for its value
    root: Optional[Node] = None
    documents = 0
    written = 0  # nodes actually present in the text
    aliased: list[tuple[Node, int]] = []  # alias uses, to measure expansion afterwards

    def attach(node: Node) -> None:
        nonlocal root
        if not stack:
            root = node
            return
        parent = stack[-1]
        if parent.kind == "seq":
            parent.value.append(node)
        elif keys[-1] is None:
            keys[-1] = node
        else:
            parent.value.append((keys[-1], node))
            keys[-1] = None

    def check_tag(tag: Optional[str], line: int) -> Optional[str]:
        if tag is None or tag in ("!", "?"):
            return None
        if tag not in _STD_TAGS:
            raise YamlError(f"YAML tag '{tag}' is not allowed", line)
        return tag

    try:
        for event in yaml.parse(text, Loader=_Loader):
            cls = type(event)
            if cls is yaml.ScalarEvent:
                line = event.start_mark.line + 1
                plain = event.style in (None, "")
                node = Node("scalar", event.value, line, plain, check_tag(event.tag, line))
                written += 1
                if event.anchor is not None:
                    anchors[event.anchor] = node
                attach(node)
            elif cls is yaml.MappingStartEvent or cls is yaml.SequenceStartEvent:
                line = event.start_mark.line + 1
                if len(stack) >= MAX_DEPTH:
                    raise YamlError(f"nesting deeper than {MAX_DEPTH} levels", line)
                kind = "map" if cls is yaml.MappingStartEvent else "seq"
                node = Node(kind, [], line, False, check_tag(event.tag, line))
                written += 1
                if event.anchor is not None:
                    anchors[event.anchor] = node
                attach(node)
                stack.append(node)
                keys.append(None)
            elif cls is yaml.MappingEndEvent or cls is yaml.SequenceEndEvent:
                stack.pop()
                keys.pop()
            elif cls is yaml.AliasEvent:
                line = event.start_mark.line + 1
                target = anchors.get(event.anchor)
                if target is None:
                    raise YamlError(f"unknown alias '*{event.anchor}'", line)
                if any(open_node is target for open_node in stack):
                    raise YamlError(f"alias '*{event.anchor}' refers to itself", line)
                aliased.append((target, line))
                attach(target)
            elif cls is yaml.DocumentStartEvent:
                documents += 1
                if documents > 1:
                    raise YamlError("more than one YAML document (a second '---')",
                                    _mark_line(event.start_mark))
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        raise YamlError(f"YAML syntax: {exc.problem or exc.context}", _mark_line(mark)) from None
    except yaml.YAMLError as exc:  # pragma: no cover - unmarked libyaml errors
        raise YamlError(f"YAML syntax: {exc}") from None
    if root is None or root.is_null():
        raise YamlError("the file is empty", 1)
    if aliased:
        _check_expansion(root, written, aliased)
    _check_duplicates(root)
    return root


def _check_expansion(root: Node, written: int, aliased: list[tuple[Node, int]]) -> None:
    """Refuse documents whose aliases expand far beyond what is written (billion laughs)."""
    limit = 4 * written + _EXPANSION_SLACK
    sizes: dict[int, int] = {}
    todo: list[tuple[Node, bool]] = [(root, False)]
    while todo:
        node, children_done = todo.pop()
        key = id(node)
        if key in sizes:
            continue
        if node.kind == "scalar":
            sizes[key] = 1
            continue
        kids = node.value if node.kind == "seq" else [n for pair in node.value for n in pair]
        if children_done:
            total = 1 + sum(sizes[id(k)] for k in kids)
            if total > limit:
                line = aliased[0][1]
                raise YamlError(f"aliases expand to more than {limit} nodes (an alias bomb?)", line)
            sizes[key] = total
        else:
            todo.append((node, True))
            todo.extend((k, False) for k in kids if id(k) not in sizes)


def _check_duplicates(root: Node) -> None:
    seen_maps: set[int] = set()
    todo = [root]
    while todo:
        node = todo.pop()
        if node.kind == "scalar" or id(node) in seen_maps:
            continue
        seen_maps.add(id(node))
        if node.kind == "seq":
            todo.extend(node.value)
            continue
        first: dict[str, int] = {}
        for key, value in node.value:
            if key.kind != "scalar":
                raise YamlError("a mapping key must be a plain name, not a collection", key.line)
            if key.value in first:
                raise YamlError(f"duplicate key '{short_text(key.value)}' (first at line "
                                f"{first[key.value]})", key.line)
            first[key.value] = key.line
            todo.append(value)
