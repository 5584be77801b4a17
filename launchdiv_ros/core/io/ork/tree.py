"""The component tree of an OpenRocket design and every component's position on the axis.

Each component is a :class:`Node` with its fore end x (m from the nose tip) once placed:
``after`` the previous sibling (the default of body components), from the parent's ``top``,
``middle`` or ``bottom``, or ``absolute``; a stage's length is the extent of its children. The
values of a component's fields are read here too, each error naming the component.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from dataclasses import dataclass, field

from launchdiv_ros.core import limits
from launchdiv_ros.core.errors import InputError, printable
from launchdiv_ros.core.io.lumping import POSITION_TOLERANCE_M

#: Body components: the outer airframe, end to end along the axis.
SHELLS = ("nosecone", "bodytube", "transition")
#: Every component kind the importer maps (shells, fins, internal components, masses,
#: assemblies).
ACCEPTED = (*SHELLS, "trapezoidfinset", "freeformfinset", "innertube", "tubecoupler",
            "centeringring", "bulkhead", "engineblock", "masscomponent", "parachute", "streamer",
            "shockcord", "launchlug", "railbutton", "stage")
#: The component kinds refused by name, and why.
REFUSED = {
    "ellipticalfinset": "elliptical fins cannot be mapped to the trapezoidal fin set the "
                        "panel method models",
    "tubefinset": "tube fins cannot be mapped to the trapezoidal fin set the panel method "
                  "models",
    "podset": "pods make the vehicle non-axisymmetric; the panel method and the beam model "
              "have one body",
    "parallelstage": "parallel stages (boosters) make the vehicle non-axisymmetric; the panel "
                     "method and the beam model have one body",
}
AXIAL_METHODS = ("absolute", "after", "top", "middle", "bottom")
AUTO = "auto"


@dataclass
class Node:
    """One component of the design tree, with its absolute position once placed."""

    tag: str
    name: str
    elem: ET.Element
    parent: Node | None
    depth: int
    length: float = 0.0
    rel: float = 0.0  # fore end, m from the parent's fore end
    x: float = 0.0  # fore end, m from the nose tip
    children: list[Node] = field(default_factory=list)

    @property
    def where(self) -> str:
        return f"{self.tag} {printable(repr(self.name), 60)}"

    def walk(self) -> Iterator[Node]:
        yield self
        for child in self.children:
            yield from child.walk()


# --- values -------------------------------------------------------------------------------------


def text_of(elem: ET.Element, tag: str) -> str | None:
    child = elem.find(tag)
    return None if child is None or child.text is None else child.text.strip()


def number_of(node: Node, tag: str, default: float | None = None, *,
            auto: bool = False) -> float | str:
    """The number in ``<tag>`` of the component; for ``auto`` fields ``auto X`` gives X and a
    bare ``auto`` gives "auto"; ``default`` when the field is absent (None: required)."""
    raw = text_of(node.elem, tag)
    if raw is None or raw == "":
        if default is None:
            raise InputError(f"{node.where}: <{tag}> is missing")
        return default
    if auto and raw.lower().startswith(AUTO):
        rest = raw[len(AUTO):].strip()
        if not rest:
            return AUTO
        raw = rest
    try:
        value = float(raw)
    except ValueError:
        raise InputError(f"{node.where}: <{tag}> = {printable(repr(raw), 40)}: must be a "
                         "number") from None
    if not math.isfinite(value):
        raise InputError(f"{node.where}: <{tag}> = {raw}: must be finite")
    return value


def float_of(node: Node, tag: str, default: float | None = None, *, minimum: float = 0.0
           ) -> float:
    value = number_of(node, tag, default)
    assert isinstance(value, float)
    if value < minimum:
        raise InputError(f"{node.where}: <{tag}> = {value:g}: must be ≥ {minimum:g}")
    return value


def flag_of(node: Node, tag: str) -> bool:
    return (text_of(node.elem, tag) or "").lower() == "true"


def density_of(node: Node, tag: str = "material") -> tuple[float, str]:
    elem = node.elem.find(tag)
    if elem is None:
        raise InputError(f"{node.where}: <{tag}> is missing")
    try:
        density = float(elem.get("density", "nan"))
    except ValueError:
        density = math.nan
    if not math.isfinite(density) or density < 0.0:
        raise InputError(f"{node.where}: <{tag}> density = {elem.get('density')!r}: must be "
                         "a number ≥ 0")
    return density, (elem.text or "").strip()


# --- the tree and its positions -----------------------------------------------------------------


def length_of(node: Node) -> float:
    tag = node.tag
    if tag in ("trapezoidfinset", "ellipticalfinset"):
        return float_of(node, "rootchord")
    if tag == "freeformfinset":
        points = fin_points(node)
        return points[-1][0] - points[0][0]
    if tag == "railbutton":
        return float_of(node, "outerdiameter", 0.0)
    if tag in ("masscomponent", "parachute", "streamer", "shockcord"):
        return float_of(node, "packedlength", 0.0)
    if tag in ("stage", "rocket", "podset", "parallelstage"):
        return 0.0  # set from the children
    return float_of(node, "length", 0.0)


def _axial(node: Node) -> tuple[str, float]:
    for tag, attribute in (("axialoffset", "method"), ("position", "type")):
        elem = node.elem.find(tag)
        if elem is not None:
            method = (elem.get(attribute) or "").lower()
            if method not in AXIAL_METHODS:
                raise InputError(f"{node.where}: <{tag}> {attribute} = {method!r}: must be one "
                                 f"of {', '.join(AXIAL_METHODS)}")
            if method == "after":
                return method, 0.0
            try:
                value = float((elem.text or "").strip())
            except ValueError:
                raise InputError(f"{node.where}: <{tag}> = {elem.text!r}: must be a number"
                                 ) from None
            if not math.isfinite(value):
                raise InputError(f"{node.where}: <{tag}>: must be finite")
            return method, value
    return "after", 0.0


def build_tree(elem: ET.Element, parent: Node | None, depth: int, count: list[int]) -> Node:
    name = text_of(elem, "name") or elem.tag
    node = Node(elem.tag, name, elem, parent, depth)
    count[0] += 1
    if count[0] > limits.MAX_ORK_COMPONENTS:
        raise InputError(f"the design has more than {limits.MAX_ORK_COMPONENTS} components")
    if depth > limits.MAX_ORK_DEPTH:
        raise InputError(f"{node.where}: nested deeper than {limits.MAX_ORK_DEPTH} levels")
    if node.tag != "rocket":
        if node.tag in REFUSED:
            raise InputError(f"{node.where}: {REFUSED[node.tag]}")
        if node.tag not in ACCEPTED:
            raise InputError(f"{node.where}: component kind <{node.tag}> is not supported by "
                             "the importer")
        node.length = length_of(node)
    sub = elem.find("subcomponents")
    for child in (sub if sub is not None else ()):
        node.children.append(build_tree(child, node, depth + 1, count))
    return node


def place(node: Node) -> None:
    """Relative and absolute positions of ``node``'s children, then theirs (top down); an
    assembly's length is the extent of its children."""
    previous: Node | None = None
    assembly = node.tag in ("rocket", "stage")
    for child in node.children:
        method, offset = _axial(child)
        if method == "after":
            child.rel = 0.0 if previous is None else previous.rel + previous.length
        elif method == "absolute":
            child.rel = offset - node.x
        elif method == "top":
            child.rel = offset
        elif assembly:
            raise InputError(f"{child.where}: positioned from the {method} of "
                             f"{node.where}: only 'after', 'top' or 'absolute' can be placed "
                             "inside a stage")
        elif method == "middle":
            child.rel = offset + (node.length - child.length) / 2.0
        else:  # bottom
            child.rel = offset + node.length - child.length
        if abs(child.rel) < POSITION_TOLERANCE_M:
            child.rel = 0.0  # OpenRocket's own snapping
        child.x = node.x + child.rel
        if child.tag == "stage":
            place(child)
            child.length = max((c.rel + c.length for c in child.children), default=0.0)
        previous = child
    for child in node.children:
        if child.tag != "stage":
            place(child)


def fin_points(node: Node) -> list[tuple[float, float]]:
    holder = node.elem.find("finpoints")
    points = []
    for point in (holder if holder is not None else ()):
        try:
            px, py = float(point.get("x", "nan")), float(point.get("y", "nan"))
        except ValueError:
            px = py = math.nan
        if not (math.isfinite(px) and math.isfinite(py)):
            raise InputError(f"{node.where}: a fin point is not a pair of numbers")
        points.append((px, py))
    if len(points) < 3:
        raise InputError(f"{node.where}: needs at least 3 fin points")
    return points


