"""Standard PNML for place/transition nets: read any P/T net, write Go-Zone's with its annotations.

Grammar: namespace ``http://www.pnml.org/version-2009/grammar/pnml``, net type
``http://www.pnml.org/version-2009/grammar/ptnet`` (ISO/IEC 15909-2). What is read and written:

==========================  ===================================================================
PNML element                meaning here
==========================  ===================================================================
``<net id type>``           the net; the first one of the file unless ``net_id`` names another
``<page>``                  flattened: the nodes of every page, nested pages too, make one net
``<place>``                 a place; ``<name><text>`` its name, ``<initialMarking><text>`` its
                            tokens (0 when absent)
``<transition>``            a transition; ``<name><text>`` its name
``<arc source target>``     an arc, ``<inscription><text>`` its weight (1 when absent);
                            parallel arcs between the same two nodes add up
``<referencePlace>``,       aliases (``ref``) of a node, possibly on another page: arcs to
``<referenceTransition>``   them go to that node
``<toolspecific>``          ``tool="gozone" version="1"``: the node's annotations (below); other
                            tools' data, ``<graphics>`` and unknown labels are skipped unread
==========================  ===================================================================

**Go-Zone tool data.** A node's (or the net's) :attr:`annotations` dict is written, when not
empty, as one JSON object in an ``<annotations>`` child of the toolspecific element::

    <transition id="arrive_b1">
      <name><text>arrive b1</text></name>
      <toolspecific tool="gozone" version="1">
        <annotations>{"interval": [0.0, 120.0], "guard": {"crosses": 20.0}}</annotations>
      </toolspecific>
    </transition>

Reading restores that dict exactly: JSON types, tuples coming back as lists; an infinite float
(an interval open on the right) is written as Python's ``Infinity`` JSON extension so it
survives too, and NaN is refused. A file without gozone tool data, such as a Model Checking
Contest model, reads as a plain P/T net.

**Safety.** The parser is expat, the one under :mod:`xml.etree.ElementTree`, driven directly
because ElementTree's C parser reports neither element lines nor DOCTYPE declarations: any
DOCTYPE is refused before its internal subset is read, so entity declarations (the "billion
laughs" expansion) and external entities never take effect. Each node element is turned into a
small :class:`xml.etree.ElementTree.Element` tree, read into the net and dropped, so a big file
streams through in memory proportional to the net itself.

Errors are :class:`PnmlError`, printed ``FILE:LINE: message``.

Examples
--------
>>> from petri.ptnet import PtNet
>>> net = PtNet("n"); _ = net.add_place("p", 2); _ = net.add_place("q")
>>> _ = net.add_transition("t", annotations={"interval": [0, 5]})
>>> net.add_arc("p", "t", 2); net.add_arc("t", "q")
>>> back = parse_pnml(pnml_string(net))
>>> back == net, back.transitions["t"].annotations
(True, {'interval': [0, 5]})
>>> parse_pnml('<!DOCTYPE x [<!ENTITY a "b">]><pnml/>', "evil.pnml")  # doctest: +ELLIPSIS
Traceback (most recent call last):
  ...
petri.pnml.PnmlError: evil.pnml:1: DOCTYPE declarations are refused: they can declare entities ...
"""

from __future__ import annotations

import io
import json
import math
import os
import xml.etree.ElementTree as ET
from typing import IO, Any, BinaryIO, Optional, Union
from xml.parsers import expat

from reasoning.errors import LocatedError

from .ptnet import PtNet

__all__ = ["PnmlError", "read_pnml", "parse_pnml", "write_pnml", "pnml_string",
           "PNML_NAMESPACE", "PTNET_TYPE", "TOOL", "TOOL_VERSION"]

PNML_NAMESPACE = "http://www.pnml.org/version-2009/grammar/pnml"
PTNET_TYPE = "http://www.pnml.org/version-2009/grammar/ptnet"
TOOL = "gozone"
TOOL_VERSION = "1"

# Last segments of the net type URIs that name plain P/T nets (PNML 2009, and the ``.pntd``
# file name older tools write).
_PT_TYPE_NAMES = frozenset({"ptnet", "ptnet.pntd"})
# Arc types that keep the P/T meaning; any other (inhibitor, reset, read, test) is refused.
_PT_ARC_TYPES = frozenset({"normal", "ordinary", "pt", "ptarc"})

_NODE_TAGS = frozenset({"place", "transition", "arc", "referencePlace", "referenceTransition"})


class PnmlError(LocatedError):
    """A PNML file that cannot be read as a P/T net, with the file and line where it fails.

    >>> str(PnmlError("arc a7: unknown target 'p9'", "model.pnml", 120))
    "model.pnml:120: arc a7: unknown target 'p9'"
    """

    default_path = "<pnml>"


# -- reading ------------------------------------------------------------------------------

Source = Union[str, "os.PathLike[str]", BinaryIO]


def read_pnml(source: Source, net_id: Optional[str] = None) -> PtNet:
    """Read a P/T net from a PNML file.

    Parameters
    ----------
    source : str, path-like or binary file object
        The file to read.
    net_id : str, optional
        Which ``<net>`` to read when the file holds several; the first one by default.

    Returns
    -------
    PtNet
        Places and transitions in document order; annotations from gozone tool data.

    Raises
    ------
    PnmlError
        If the file cannot be opened, is not well-formed XML, has a DOCTYPE, is not a P/T net
        or is inconsistent (unknown arc ends, duplicate ids, bad numbers).
    """
    if hasattr(source, "read"):
        return _Reader(getattr(source, "name", "<stream>"), net_id).parse_file(source)
    path = os.fspath(source)
    try:
        with open(path, "rb") as f:
            return _Reader(path, net_id).parse_file(f)
    except OSError as e:
        raise PnmlError(f"cannot read: {e.strerror or e}", path) from None


def parse_pnml(text: Union[str, bytes], path: str = "<string>",
               net_id: Optional[str] = None) -> PtNet:
    """Read a P/T net from PNML text; ``path`` only names it in error messages.

    See :func:`read_pnml` for the parameters, result and errors.
    """
    data = text.encode("utf-8") if isinstance(text, str) else text
    if isinstance(text, str) and data.lstrip().startswith(b"<?xml"):
        # The text is already decoded: a declared encoding (say latin-1) would mislead expat.
        end = data.find(b"?>")
        data = data[end + 2:] if end >= 0 else data
    return _Reader(path, net_id).parse_file(io.BytesIO(data))


class _Reader:
    """One PNML parse: expat callbacks that read the selected net's nodes into a PtNet."""

    # Roles of open elements. Node and net-label subtrees are built; the rest is walked through.
    ROOT, NET, PAGE, NODE, NETLABEL, INNER, SKIP = range(7)

    def __init__(self, path: str, net_id: Optional[str]):
        self.path = path
        self.net_id = net_id
        self.parser = expat.ParserCreate(namespace_separator="}")
        self.parser.buffer_text = True
        # No parameter entities and no external DTD, whatever the document says.
        self.parser.SetParamEntityParsing(expat.XML_PARAM_ENTITY_PARSING_NEVER)
        self.parser.StartDoctypeDeclHandler = self._doctype
        self.parser.EntityDeclHandler = self._entity
        self.parser.StartElementHandler = self._start
        self.parser.EndElementHandler = self._end
        self.parser.CharacterDataHandler = self._data
        self.stack: list[tuple[int, Optional[ET.Element], int, list]] = []
        self.found_net = False
        self.net: Optional[PtNet] = None
        # Places and transitions go into the net as they come; arcs and references wait for
        # the end, since they may name nodes further down the file.
        self.arcs: list[tuple[str, str, str, int, int]] = []
        self.references: dict[str, tuple[str, str, int]] = {}
        self.seen_ids: dict[str, int] = {}

    def error(self, message: str, line: Optional[int] = None) -> PnmlError:
        return PnmlError(message, self.path, line)

    def parse_file(self, f: IO[bytes]) -> PtNet:
        try:
            self.parser.ParseFile(f)
        except expat.ExpatError as e:
            raise self.error(f"not well-formed XML: {expat.ErrorString(e.code)} "
                             f"(column {e.offset + 1})", e.lineno) from None
        return self._build()

    # expat callbacks

    def _doctype(self, name, system_id, public_id, has_internal_subset):
        raise self.error("DOCTYPE declarations are refused: they can declare entities that "
                         "expand without bound", self.parser.CurrentLineNumber)

    def _entity(self, name, *args):
        raise self.error(f"entity declaration {name!r} refused", self.parser.CurrentLineNumber)

    def _start(self, name: str, attrs: dict) -> None:
        tag = name.rpartition("}")[2]
        line = self.parser.CurrentLineNumber
        parent = self.stack[-1][0] if self.stack else None
        element = None
        if parent is None:
            if tag != "pnml":
                raise self.error(f"the root element is <{tag}>, not <pnml>", line)
            role = self.ROOT
        elif parent == self.ROOT:
            role = self.SKIP
            if tag == "net" and not self.found_net and self.net_id in (None, attrs.get("id")):
                role = self.NET
                self._open_net(attrs, line)
        elif parent == self.SKIP or _foreign(tag, attrs):
            # Other tools' data and graphics are never built: some (NUPN unit lists) are big.
            role = self.SKIP
        elif parent in (self.NET, self.PAGE):
            if tag == "page":
                role = self.PAGE
            elif tag in _NODE_TAGS:
                role, element = self.NODE, ET.Element(tag, _local_attrs(attrs))
            elif parent == self.NET and tag in ("name", "toolspecific"):
                role, element = self.NETLABEL, ET.Element(tag, _local_attrs(attrs))
            else:
                role = self.SKIP
        else:
            role = self.INNER
            element = ET.SubElement(self.stack[-1][1], tag, _local_attrs(attrs))
        self.stack.append((role, element, line, []))

    def _data(self, text: str) -> None:
        if self.stack and self.stack[-1][1] is not None:
            self.stack[-1][3].append(text)

    def _end(self, name: str) -> None:
        role, element, line, text = self.stack.pop()
        if element is not None and text:
            element.text = "".join(text)
        if role == self.NODE:
            self._node(element, line)
        elif role == self.NETLABEL:
            if element.tag == "name":
                self.net.name = _label_text(element)
            else:
                annotations = self._annotations([element], line)
                if annotations is not None:
                    self.net.annotations = annotations

    # node elements

    def _open_net(self, attrs: dict, line: int) -> None:
        self.found_net = True
        net_type = attrs.get("type")
        if net_type is None:
            raise self.error(f"<net> without a type: only P/T nets ({PTNET_TYPE}) are read",
                             line)
        # Tools vary the URI's prefix and case; its last segment must name the P/T net type
        # itself: "inhibitorptnet", "resetptnet", "symmetricnet"... are other net types whose
        # arcs do not mean what a P/T arc means.
        last = net_type.rstrip("/#").rpartition("/")[2].rpartition("#")[2].lower()
        if last not in _PT_TYPE_NAMES:
            raise self.error(f"net type {net_type!r} is not a P/T net ({PTNET_TYPE}); "
                             "other net types (inhibitor, reset, coloured...) are refused",
                             line)
        net_id = attrs.get("id") or "net"
        self.net = PtNet(net_id)

    def _node(self, element: ET.Element, line: int) -> None:
        kind = element.tag
        node_id = element.get("id")
        if not node_id:
            raise self.error(f"<{kind}> without an id", line)
        if node_id in self.seen_ids:
            raise self.error(f"id {node_id!r} already used at line {self.seen_ids[node_id]}",
                             line)
        self.seen_ids[node_id] = line
        if kind == "arc":
            source, target = element.get("source"), element.get("target")
            if not source or not target:
                raise self.error(f"arc {node_id} needs a source and a target", line)
            self._check_arc_type(element, node_id, line)
            weight = self._number(element, "inscription", default=1, minimum=1,
                                  what=f"inscription of arc {node_id}", line=line)
            self.arcs.append((node_id, source, target, weight, line))
        elif kind.startswith("reference"):
            ref = element.get("ref")
            if not ref:
                raise self.error(f"{kind} {node_id} has no ref", line)
            self.references[node_id] = (ref, kind[len("reference"):].lower(), line)
        else:
            name_element = element.find("name")
            name = _label_text(name_element) if name_element is not None else None
            annotations = self._annotations(element.findall("toolspecific"), line) or {}
            if kind == "place":
                tokens = self._number(element, "initialMarking", default=0, minimum=0,
                                      what=f"initial marking of place {node_id}", line=line)
                self.net.add_place(node_id, tokens, name, annotations)
            else:
                self.net.add_transition(node_id, name, annotations)

    def _check_arc_type(self, element: ET.Element, arc_id: str, line: int) -> None:
        """Refuse typed arcs: an inhibitor, reset or read arc read as a P/T arc would give a
        wrong verdict (a test becomes a consumption)."""
        kinds = []
        if element.get("type") is not None:
            kinds.append(element.get("type"))
        for child in element:
            if child.tag in ("type", "arctype", "arcType", "kind"):
                kinds.append(child.get("value") or _label_text(child) or "")
        for kind in kinds:
            if kind.strip().lower() not in _PT_ARC_TYPES:
                raise self.error(f"arc {arc_id} has type {kind.strip()!r}: only P/T arcs are "
                                 "read (inhibitor, reset and read arcs are refused)", line)

    def _number(self, element: ET.Element, label: str, default: int, minimum: int, what: str,
                line: int) -> int:
        child = element.find(label)
        if child is None:
            return default
        text = _label_text(child)
        try:
            value = int(text.strip()) if text is not None else None
        except ValueError:
            value = None
        if value is None or value < minimum:
            raise self.error(f"{what} must be an integer >= {minimum}, not {text!r}", line)
        return value

    def _annotations(self, toolspecifics: list, line: int) -> Optional[dict]:
        found = None
        for ts in toolspecifics:
            if ts.get("tool") != TOOL:
                continue
            if ts.get("version") != TOOL_VERSION:
                raise self.error(f"gozone tool data version {ts.get('version')!r} is not "
                                 f"supported (only {TOOL_VERSION!r})", line)
            if found is not None:
                raise self.error("two gozone toolspecific elements on one node", line)
            holder = ts.find("annotations")
            text = holder.text if holder is not None else None
            if not text or not text.strip():
                found = {}
                continue
            try:
                found = json.loads(text)
            except json.JSONDecodeError as e:
                raise self.error(f"gozone annotations are not JSON: {e.msg} "
                                 f"(character {e.pos + 1})", line) from None
            if not isinstance(found, dict):
                raise self.error("gozone annotations must be a JSON object", line)
        return found

    # the net

    def _build(self) -> PtNet:
        if self.net is None:
            which = f"no <net id={self.net_id!r}>" if self.net_id else "no <net> element"
            raise self.error(which)
        net = self.net
        weights: dict[tuple[str, str], int] = {}
        for arc_id, source, target, weight, line in self.arcs:
            ends = []
            for end in (source, target):
                node = self._resolve(end, line, f"arc {arc_id}")
                ends.append(node)
            source, target = ends
            if (source in net.places) == (target in net.places):
                kind = "places" if source in net.places else "transitions"
                raise self.error(f"arc {arc_id} joins two {kind} ({source}, {target})", line)
            weights[source, target] = weights.get((source, target), 0) + weight
        for (source, target), weight in weights.items():
            net.add_arc(source, target, weight)
        return net

    def _resolve(self, node_id: str, line: int, what: str) -> str:
        """Follow references to the place or transition ``node_id`` stands for."""
        seen = []
        while node_id in self.references:
            if node_id in seen:
                raise self.error(f"references loop: {' -> '.join(seen + [node_id])}",
                                 self.references[node_id][2])
            seen.append(node_id)
            ref, kind, ref_line = self.references[node_id]
            if ref not in self.references and ref not in self.net.places \
                    and ref not in self.net.transitions:
                raise self.error(f"reference {node_id}: unknown node {ref!r}", ref_line)
            target_kind = ("place" if ref in self.net.places else
                           "transition" if ref in self.net.transitions else kind)
            if target_kind != kind:
                raise self.error(f"reference{kind.capitalize()} {node_id} refers to "
                                 f"{target_kind} {ref!r}", ref_line)
            node_id = ref
        if node_id not in self.net.places and node_id not in self.net.transitions:
            raise self.error(f"{what}: unknown node {node_id!r}", line)
        return node_id


def _foreign(tag: str, attrs: dict) -> bool:
    return tag == "graphics" or (tag == "toolspecific" and attrs.get("tool") != TOOL)


def _local_attrs(attrs: dict) -> dict:
    return {k.rpartition("}")[2]: v for k, v in attrs.items()}


def _label_text(label: ET.Element) -> Optional[str]:
    """The ``<text>`` of a PNML label such as ``<name>`` or ``<initialMarking>``."""
    text = label.find("text")
    return None if text is None else (text.text or "")


# -- writing ------------------------------------------------------------------------------


def pnml_string(net: PtNet) -> str:
    """The net as a PNML document (a str, with an XML declaration).

    Raises
    ------
    ValueError
        If an annotation does not survive JSON (non-string dict keys, sets, objects).
    """
    root = _tree(net)
    return '<?xml version="1.0" encoding="utf-8"?>\n' + ET.tostring(root, encoding="unicode") \
        + "\n"


def write_pnml(net: PtNet, destination: Union[str, "os.PathLike[str]", BinaryIO]) -> None:
    """Write the net as a PNML file (UTF-8).

    Parameters
    ----------
    net : PtNet
    destination : str, path-like or binary file object

    Raises
    ------
    ValueError
        If an annotation does not survive JSON (non-string dict keys, sets, objects).
    """
    data = pnml_string(net).encode("utf-8")
    if hasattr(destination, "write"):
        destination.write(data)
    else:
        with open(destination, "wb") as f:
            f.write(data)


def _tree(net: PtNet) -> ET.Element:
    used = {net.id, *net.places, *net.transitions}
    counters: dict[str, int] = {}

    def fresh(prefix: str) -> str:
        """An id not used by any node (PNML ids are unique in the whole document)."""
        k = counters.get(prefix, 0)
        while f"{prefix}{k}" in used:
            k += 1
        counters[prefix] = k + 1
        used.add(f"{prefix}{k}")
        return f"{prefix}{k}"

    def label(parent: ET.Element, tag: str, text: str) -> None:
        ET.SubElement(ET.SubElement(parent, tag), "text").text = text

    def tool_data(parent: ET.Element, annotations: dict, owner: str) -> None:
        if annotations:
            _check_json(annotations, f"annotations of {owner}")
            ts = ET.SubElement(parent, "toolspecific", tool=TOOL, version=TOOL_VERSION)
            ET.SubElement(ts, "annotations").text = json.dumps(annotations, ensure_ascii=False)

    root = ET.Element("pnml", xmlns=PNML_NAMESPACE)
    net_element = ET.SubElement(root, "net", id=net.id, type=PTNET_TYPE)
    if net.name is not None:
        label(net_element, "name", net.name)
    tool_data(net_element, net.annotations, f"net {net.id}")
    page = ET.SubElement(net_element, "page", id=fresh("page"))
    for place in net.places.values():
        element = ET.SubElement(page, "place", id=place.id)
        if place.name is not None:
            label(element, "name", place.name)
        if place.tokens:
            label(element, "initialMarking", str(place.tokens))
        tool_data(element, place.annotations, f"place {place.id}")
    for transition in net.transitions.values():
        element = ET.SubElement(page, "transition", id=transition.id)
        if transition.name is not None:
            label(element, "name", transition.name)
        tool_data(element, transition.annotations, f"transition {transition.id}")
    for arc in net.arcs():
        element = ET.SubElement(page, "arc", id=fresh("arc"), source=arc.source,
                                target=arc.target)
        label(element, "inscription", str(arc.weight))
    ET.indent(root, space=" ")
    return root


def _check_json(value: Any, where: str) -> None:
    """Refuse what JSON would silently change: only str keys, JSON scalars, lists and tuples."""
    if isinstance(value, dict):
        for key, item in value.items():
            if not isinstance(key, str):
                raise ValueError(f"{where}: key {key!r} is not a string")
            _check_json(item, where)
    elif isinstance(value, (list, tuple)):
        for item in value:
            _check_json(item, where)
    elif not (value is None or isinstance(value, (str, bool, int, float))):
        raise ValueError(f"{where}: {type(value).__name__} {value!r} is not JSON data")
    elif isinstance(value, float) and math.isnan(value):
        # NaN != NaN, so a round trip could never compare equal; say so now.
        raise ValueError(f"{where}: NaN cannot be restored exactly")
