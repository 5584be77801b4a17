"""The masses of an OpenRocket design, component by component, as lumping pieces: each from
its geometry and its material's density as OpenRocket computes it, then the overrides of mass
and centre of mass (docs/vehicle-config.md, "Importing from OpenRocket / RocketPy")."""

from __future__ import annotations

import math
import re

import numpy as np

from launchdiv_ros.core.errors import InputError
from launchdiv_ros.core.io.airframe import Shell
from launchdiv_ros.core.io.fins import fin_pieces
from launchdiv_ros.core.io.lumping import Piece, PointMass, total, uniform
from launchdiv_ros.core.io.ork.outline import fin_spec, fin_tab
from launchdiv_ros.core.io.ork.tree import (
    AUTO,
    Node,
    density_of,
    flag_of,
    float_of,
    number_of,
    text_of,
)


def _tube(name: str, x0: float, length: float, outer: float, inner: float, density: float,
          count: float = 1.0, offset: float = 0.0) -> Piece:
    """A tube (inner 0: a rod) of ``count`` copies ``offset`` m off the axis in the pitch
    plane's measure (see :func:`_off_axis`)."""
    inner = min(max(inner, 0.0), outer)
    area = math.pi * (outer * outer - inner * inner)
    section = math.pi * (outer**4 - inner**4) / 4.0
    mu = count * density * area
    return uniform(name, x0, length, mu, count * density * section + mu * offset * offset)


def _off_axis(node: Node, radius: float) -> float:
    """The root-mean-square pitch-plane offset (m) of a component ``radius`` off the axis at
    its roll angle (OpenRocket's angles read as roll from the pitch plane's +z, as the fins'
    are)."""
    tag = "radialdirection" if node.elem.find("radialdirection") is not None else "angleoffset"
    angle = number_of(node, tag, 0.0)
    assert isinstance(angle, float)
    return abs(radius * math.cos(math.radians(angle)))


def _inner_radius(parent: Node | None, x: float, shells: dict[int, Shell]) -> float:
    """The inner radius (m) of the component ``parent`` at x: what ``auto`` fills."""
    if parent is None:
        return 0.0
    shell = shells.get(id(parent))
    if shell is not None:
        return float(shell.inner_radius(np.array([x]))[0])
    if parent.tag in ("innertube", "tubecoupler", "engineblock"):
        outer = _outer_radius(parent, shells)
        return max(outer - float_of(parent, "thickness", 0.0), 0.0)
    if parent.tag == "centeringring":
        return _ring_inner(parent, shells)
    return 0.0


def _outer_radius(node: Node, shells: dict[int, Shell]) -> float:
    value = number_of(node, "outerradius", auto=True)
    if value == AUTO:
        return _inner_radius(node.parent, node.x + node.length / 2.0, shells)
    assert isinstance(value, float)
    return value


def _ring_inner(node: Node, shells: dict[int, Shell]) -> float:
    value = number_of(node, "innerradius", 0.0, auto=True)
    if value != AUTO:
        assert isinstance(value, float)
        return value
    # OpenRocket: the largest inner tube among the siblings overlapping the ring
    found = 0.0
    for sibling in (node.parent.children if node.parent else []):
        if sibling.tag == "innertube" and sibling.x < node.x + node.length and \
                node.x < sibling.x + sibling.length:
            found = max(found, _outer_radius(sibling, shells))
    return min(found, _outer_radius(node, shells))


def _instances(node: Node) -> list[float]:
    """The fore ends (m) of a component's copies along the axis."""
    count = int(float_of(node, "instancecount", 1.0))
    separation = float_of(node, "instanceseparation", 0.0, minimum=-math.inf)
    return [node.x + k * separation for k in range(max(count, 1))]


_CLUSTER = re.compile(r"(\d+)-(row|ring|star|grid)")


def _cluster_count(node: Node) -> int:
    name = (text_of(node.elem, "clusterconfiguration") or "single").lower()
    if name == "single":
        return 1
    if name == "double":
        return 2
    match = _CLUSTER.fullmatch(name)
    if match is None:
        raise InputError(f"{node.where}: cluster configuration {name!r} is unknown")
    return int(match.group(1))


def _shell_extras(node: Node, shell: Shell) -> list[Piece]:
    """A nose cone's or transition's shoulders (tubes inside the next component) and caps."""
    pieces: list[Piece] = []
    ends = (("aft", shell.x1, 1.0),) if node.tag == "nosecone" else \
        (("fore", shell.x0, -1.0), ("aft", shell.x1, 1.0))
    for side, at, direction in ends:
        length = float_of(node, f"{side}shoulderlength", 0.0)
        radius = float_of(node, f"{side}shoulderradius", 0.0)
        thickness = float_of(node, f"{side}shoulderthickness", 0.0)
        if length <= 0.0 or radius <= 0.0:
            continue
        start = at if direction > 0 else at - length
        pieces.append(_tube(f"{node.name} ({side} shoulder)", start, length, radius,
                            radius - thickness, shell.density))
        if flag_of(node, f"{side}shouldercapped") and thickness > 0.0:
            cap = min(thickness, length)
            cap_start = start + length - cap if direction > 0 else start
            pieces.append(_tube(f"{node.name} ({side} shoulder cap)", cap_start, cap,
                                max(radius - thickness, 0.0), 0.0, shell.density))
    return pieces


def _own_pieces(node: Node, shells: dict[int, Shell], fins_done: list[Node],
                notes: list[str]) -> list[Piece]:
    """The mass of the component itself (its children not included), as pieces."""
    tag, name, x, length = node.tag, node.name, node.x, node.length
    shell = shells.get(id(node))
    if shell is not None:
        return [shell.mass_piece(), *_shell_extras(node, shell)]
    if tag in ("trapezoidfinset", "freeformfinset"):
        spec = fin_spec(node)
        density, _ = density_of(node)
        body = _inner_or_outer_radius(node.parent, x, shells)
        tab = fin_tab(node, spec)
        fillet = float_of(node, "filletradius", 0.0)
        fillet_density = density_of(node, "filletmaterial")[0] if fillet > 0.0 else 0.0
        fins_done.append(node)
        return fin_pieces(spec, density, body, tab=tab, fillet_radius=fillet,
                          fillet_density=fillet_density)
    if tag == "innertube":
        outer = _outer_radius(node, shells)
        count = _cluster_count(node)
        if count > 1:
            notes.append(f"mapped: {node.where}: a cluster of {count} tubes, their mass on the "
                         "axis (their offsets add a few mm² × m to the pitch inertia, left out)")
        piece = _tube(name, x, length, outer, outer - float_of(node, "thickness"),
                      density_of(node)[0], count)
        return [piece]
    if tag in ("tubecoupler", "engineblock"):
        outer = _outer_radius(node, shells)
        return [_tube(name, x, length, outer, outer - float_of(node, "thickness"),
                      density_of(node)[0])]
    if tag in ("centeringring", "bulkhead"):
        outer = _outer_radius(node, shells)
        inner = _ring_inner(node, shells) if tag == "centeringring" else 0.0
        density = density_of(node)[0]
        return [_tube(f"{name} #{k + 1}" if k else name, start, length, outer, inner, density)
                for k, start in enumerate(_instances(node))]
    if tag == "launchlug":
        outer = float_of(node, "radius")
        density = density_of(node)[0]
        body = _inner_or_outer_radius(node.parent, x, shells, outer_surface=True)
        offset = _off_axis(node, body + outer)
        return [_tube(name, start, length, outer, outer - float_of(node, "thickness"), density,
                      1.0, offset) for start in _instances(node)]
    if tag == "railbutton":
        density = density_of(node)[0]
        outer = float_of(node, "outerdiameter") / 2.0
        inner = float_of(node, "innerdiameter", 0.0) / 2.0
        height = float_of(node, "height", 0.0)
        base = float_of(node, "baseheight", 0.0)
        flange = float_of(node, "flangeheight", 0.0)
        screw = float_of(node, "screwheight", 0.0)
        volume = (math.pi * outer**2 * (flange + base) + math.pi * inner**2
                  * max(height - flange - base, 0.0) + 2.0 / 3.0 * math.pi * outer**2 * screw)
        return [PointMass(name, start + outer, density * volume)
                for start in _instances(node)]
    if tag in ("masscomponent", "parachute", "streamer", "shockcord"):
        mass = _recovery_mass(node)
        radius_value = number_of(node, "packedradius", 0.0, auto=True)
        radius = (_inner_radius(node.parent, x + length / 2.0, shells)
                  if radius_value == AUTO else float(radius_value))
        offset = abs(float_of(node, "radialposition", 0.0, minimum=-math.inf))
        offset = _off_axis(node, offset) if offset else 0.0
        if length <= 0.0:
            return [PointMass(name, x, mass, mass * offset * offset)]
        mu = mass / length
        return [uniform(name, x, length, mu, mu * (radius * radius / 4.0 + offset * offset))]
    return []  # stages and the rocket hold no mass of their own


def _recovery_mass(node: Node) -> float:
    if node.tag == "masscomponent":
        return float_of(node, "mass", 0.0)
    density, _ = density_of(node)
    if node.tag == "parachute":
        diameter = float_of(node, "diameter", 0.0)
        lines = float_of(node, "linecount", 0.0) * float_of(node, "linelength", 0.0)
        line_density = density_of(node, "linematerial")[0] if lines > 0.0 else 0.0
        return density * math.pi * diameter * diameter / 4.0 + lines * line_density
    if node.tag == "streamer":
        return density * float_of(node, "striplength", 0.0) * float_of(node, "stripwidth", 0.0)
    return density * float_of(node, "cordlength", 0.0)  # shock cord: a line material


def _inner_or_outer_radius(parent: Node | None, x: float, shells: dict[int, Shell], *,
                           outer_surface: bool = True) -> float:
    shell = shells.get(id(parent)) if parent is not None else None
    if shell is None:
        raise InputError(f"a fin set or launch lug must sit on a body component, not on "
                         f"{parent.where if parent else 'the rocket'}")
    at = np.clip(np.array([x]), shell.x0, shell.x1)
    return float(shell.radius(at)[0] if outer_surface else shell.inner_radius(at)[0])


# --- overrides ----------------------------------------------------------------------------------


def _override_flags(node: Node) -> tuple[bool, bool]:
    legacy = flag_of(node, "overridesubcomponents")
    mass = (flag_of(node, "overridesubcomponentsmass")
            if node.elem.find("overridesubcomponentsmass") is not None else legacy)
    cg = (flag_of(node, "overridesubcomponentscg")
          if node.elem.find("overridesubcomponentscg") is not None else legacy)
    return mass, cg


def _shift_to(pieces: list[Piece], target: float) -> list[Piece]:
    moved = total(pieces)
    if not moved.mass > 0.0:
        return pieces
    dx = target - moved.centre
    return [p.shifted(dx) for p in pieces]


def masses_of(node: Node, shells: dict[int, Shell], fins_done: list[Node], notes: list[str]
            ) -> list[Piece]:
    """The pieces of ``node`` and everything under it, OpenRocket's overrides applied: a mass
    override scales the component's own mass (with "subcomponents", it replaces the mass of the
    whole branch, placed where the component's own mass is, or where the branch's is for an
    assembly); a centre-of-mass override moves the mass rigidly so that its centre is there
    (with "subcomponents", the branch's too)."""
    own = _own_pieces(node, shells, fins_done, notes)
    sub: list[Piece] = []
    for child in node.children:
        sub += masses_of(child, shells, fins_done, notes)
    with_sub_mass, with_sub_cg = _override_flags(node)
    if node.elem.find("overridemass") is not None:
        target = float_of(node, "overridemass")
        if with_sub_mass:
            if total(own).mass > 0.0:
                own, sub = [p.scaled(target / total(own).mass) for p in own], []
            elif total(sub).mass > 0.0:
                sub = [p.scaled(target / total(sub).mass) for p in sub]
            else:
                own = [_placeholder(node, target)]
        elif total(own).mass > 0.0:
            own = [p.scaled(target / total(own).mass) for p in own]
        else:
            own = [_placeholder(node, target)]
        notes.append(f"mapped: {node.where}: mass overridden to {target:g} kg"
                     + (" (its subcomponents included)" if with_sub_mass else ""))
    if node.elem.find("overridecg") is not None:
        target = node.x + float_of(node, "overridecg", minimum=-math.inf)
        own = _shift_to(own, target)
        if with_sub_cg:
            sub = _shift_to(sub, target)
        notes.append(f"mapped: {node.where}: centre of mass overridden to x = {target:.6g} m, "
                     "its mass moved there rigidly (its own inertia kept)")
    return own + sub


def _placeholder(node: Node, mass: float) -> Piece:
    """An overridden mass on a component with none of its own: spread over its length."""
    if node.length > 0.0:
        return uniform(node.name, node.x, node.length, mass / node.length, 0.0)
    return PointMass(node.name, node.x, mass)
