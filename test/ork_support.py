"""OpenRocket designs (.ork) built from minimal XML, for the importer's tests.

Each component is a small XML fragment in OpenRocket's own element names (SI units, angles in
degrees); :func:`design` puts them in a rocket, :func:`write_ork` zips it as ``rocket.ork`` the
way OpenRocket saves a design.
"""

from __future__ import annotations

import gzip
import zipfile
from pathlib import Path


def material(name: str = "Cardboard", density: float = 680.0, kind: str = "bulk",
             tag: str = "material") -> str:
    return f'<{tag} type="{kind}" density="{density}">{name}</{tag}>'


def nose(shape: str = "ogive", length: float = 0.25, radius: float = 0.04,
         thickness: str = "0.002", parameter: float | None = 1.0, extra: str = "",
         mat: str | None = None, name: str = "Nose cone") -> str:
    param = "" if parameter is None else f"<shapeparameter>{parameter}</shapeparameter>"
    return (f"<nosecone><name>{name}</name><finish>normal</finish>"
            f"{mat or material('Polystyrene', 1050.0)}<length>{length}</length>"
            f"<thickness>{thickness}</thickness><shape>{shape}</shape>"
            f"<shapeclipped>false</shapeclipped>{param}<aftradius>{radius}</aftradius>"
            f"<aftshoulderradius>0.038</aftshoulderradius>"
            f"<aftshoulderlength>0.05</aftshoulderlength>"
            f"<aftshoulderthickness>0.002</aftshoulderthickness>"
            f"<aftshouldercapped>true</aftshouldercapped><isflipped>false</isflipped>"
            f"{extra}</nosecone>")


def body_tube(name: str = "Body tube", length: float = 0.6, radius: str = "auto 0.04",
              thickness: str = "0.0015", children: str = "", mat: str | None = None,
              extra: str = "") -> str:
    sub = f"<subcomponents>{children}</subcomponents>" if children else ""
    return (f"<bodytube><name>{name}</name><finish>normal</finish>"
            f"{mat or material('Kraft phenolic', 950.0)}<length>{length}</length>"
            f"<thickness>{thickness}</thickness><radius>{radius}</radius>{extra}{sub}"
            "</bodytube>")


def transition(name: str = "Boattail", length: float = 0.08, fore: str = "auto 0.04",
               aft: str = "0.03", shape: str = "conical", parameter: float | None = None,
               thickness: str = "0.002") -> str:
    param = "" if parameter is None else f"<shapeparameter>{parameter}</shapeparameter>"
    return (f"<transition><name>{name}</name><finish>normal</finish>"
            f"{material('Fiberglass', 1850.0)}<length>{length}</length>"
            f"<thickness>{thickness}</thickness><shape>{shape}</shape>{param}"
            f"<foreradius>{fore}</foreradius><aftradius>{aft}</aftradius>"
            "<foreshoulderradius>0.0</foreshoulderradius>"
            "<foreshoulderlength>0.0</foreshoulderlength>"
            "<foreshoulderthickness>0.0</foreshoulderthickness>"
            "<foreshouldercapped>false</foreshouldercapped>"
            "<aftshoulderradius>0.0</aftshoulderradius><aftshoulderlength>0.0</aftshoulderlength>"
            "<aftshoulderthickness>0.0</aftshoulderthickness>"
            "<aftshouldercapped>false</aftshouldercapped></transition>")


def position(method: str, value: float) -> str:
    return (f'<axialoffset method="{method}">{value}</axialoffset>'
            f'<position type="{method}">{value}</position>')


def trapezoid_fins(count: int = 4, root: float = 0.12, tip: float = 0.06, sweep: float = 0.06,
                   height: float = 0.08, thickness: float = 0.003, rotation: float = 0.0,
                   cant: float = 0.0, where: str | None = None, name: str = "Fins",
                   tab: bool = True) -> str:
    tabs = ('<tabheight>0.01</tabheight><tablength>0.08</tablength>'
            '<tabposition relativeto="center">0.0</tabposition>'
            '<tabposition relativeto="middle">0.0</tabposition>') if tab else ""
    return (f"<trapezoidfinset><name>{name}</name>"
            f"<instancecount>{count}</instancecount><fincount>{count}</fincount>"
            f'<angleoffset method="fixed">{rotation}</angleoffset><rotation>{rotation}</rotation>'
            f"{where or position('bottom', 0.0)}<finish>normal</finish>"
            f"{material('Plywood (birch)', 630.0)}<thickness>{thickness}</thickness>"
            f"<crosssection>square</crosssection><cant>{cant}</cant>{tabs}"
            f"<filletradius>0.005</filletradius>"
            f"{material('Cardboard', 680.0, tag='filletmaterial')}"
            f"<rootchord>{root}</rootchord><tipchord>{tip}</tipchord>"
            f"<sweeplength>{sweep}</sweeplength><height>{height}</height></trapezoidfinset>")


def freeform_fins(points: list[tuple[float, float]], count: int = 3,
                  name: str = "Freeform fins") -> str:
    pts = "".join(f'<point x="{x}" y="{y}"/>' for x, y in points)
    return (f"<freeformfinset><name>{name}</name><instancecount>{count}</instancecount>"
            f"<fincount>{count}</fincount><rotation>0.0</rotation>{position('bottom', 0.0)}"
            f"<finish>normal</finish>{material('Basswood', 500.0)}<thickness>0.003</thickness>"
            f"<crosssection>airfoil</crosssection><cant>0.0</cant><filletradius>0.0</filletradius>"
            f"{material('Cardboard', 680.0, tag='filletmaterial')}"
            f"<finpoints>{pts}</finpoints></freeformfinset>")


def elliptical_fins(name: str = "Elliptical fins") -> str:
    return (f"<ellipticalfinset><name>{name}</name><fincount>3</fincount>"
            f"<rotation>0.0</rotation>{position('bottom', 0.0)}{material()}"
            "<thickness>0.003</thickness><crosssection>square</crosssection><cant>0.0</cant>"
            "<rootchord>0.1</rootchord><height>0.05</height></ellipticalfinset>")


def tube_fins(name: str = "Tube fins") -> str:
    return (f"<tubefinset><name>{name}</name><instancecount>6</instancecount>"
            f"{position('bottom', 0.0)}{material()}<radius>auto</radius><length>0.1</length>"
            "<thickness>0.002</thickness></tubefinset>")


def pod_set(name: str = "Pods") -> str:
    return (f"<podset><name>{name}</name><instancecount>2</instancecount>"
            f"{position('bottom', 0.0)}<subcomponents>{body_tube('Pod body', 0.2, '0.01')}"
            "</subcomponents></podset>")


def inner_tube(name: str = "Motor mount", length: float = 0.2, motor: bool = True) -> str:
    mount = ("<motormount><ignitionevent>automatic</ignitionevent><ignitiondelay>0.0"
             "</ignitiondelay><overhang>0.005</overhang><motor configid=\"c1\"><type>single"
             "</type><manufacturer>Estes</manufacturer><designation>D12</designation>"
             "<diameter>0.024</diameter><length>0.07</length><delay>5.0</delay></motor>"
             "</motormount>") if motor else ""
    return (f"<innertube><name>{name}</name>{position('bottom', 0.0)}"
            f"{material('Kraft phenolic', 950.0)}<length>{length}</length>"
            "<radialposition>0.0</radialposition><radialdirection>0.0</radialdirection>"
            "<outerradius>0.0125</outerradius><thickness>0.0008</thickness>"
            "<clusterconfiguration>single</clusterconfiguration><clusterscale>1.0"
            f"</clusterscale><clusterrotation>0.0</clusterrotation>{mount}</innertube>")


def centering_ring(offset: float, name: str = "Centering ring") -> str:
    return (f"<centeringring><name>{name}</name><instancecount>1</instancecount>"
            f"{position('bottom', offset)}{material('Plywood (birch)', 630.0)}"
            "<length>0.006</length><radialposition>0.0</radialposition>"
            "<radialdirection>0.0</radialdirection><outerradius>auto</outerradius>"
            "<innerradius>auto</innerradius></centeringring>")


def engine_block() -> str:
    return (f"<engineblock><name>Engine block</name>{position('top', 0.0)}"
            f"{material('Cardboard', 680.0)}<length>0.005</length>"
            "<outerradius>0.0117</outerradius><thickness>0.003</thickness></engineblock>")


def coupler(offset: float = 0.0) -> str:
    return (f"<tubecoupler><name>Coupler</name>{position('bottom', offset)}"
            f"{material('Kraft phenolic', 950.0)}<length>0.1</length>"
            "<radialposition>0.0</radialposition><radialdirection>0.0</radialdirection>"
            "<outerradius>auto</outerradius><thickness>0.0015</thickness></tubecoupler>")


def bulkhead() -> str:
    return (f"<bulkhead><name>Bulkhead</name><instancecount>1</instancecount>"
            f"<instanceseparation>0.0</instanceseparation>{position('top', 0.01)}"
            f"{material('Plywood (birch)', 630.0)}<length>0.006</length>"
            "<radialposition>0.0</radialposition><radialdirection>0.0</radialdirection>"
            "<outerradius>auto</outerradius></bulkhead>")


def mass_component(mass: float = 0.15, offset: float = 0.05, length: float = 0.05,
                   name: str = "Payload", extra: str = "") -> str:
    return (f"<masscomponent><name>{name}</name>{position('top', offset)}"
            f"<packedlength>{length}</packedlength><packedradius>0.02</packedradius>"
            "<radialposition>0.0</radialposition><radialdirection>0.0</radialdirection>"
            f"<mass>{mass}</mass><masscomponenttype>masscomponent</masscomponenttype>{extra}"
            "</masscomponent>")


def parachute() -> str:
    return (f"<parachute><name>Parachute</name>{position('top', 0.12)}"
            "<packedlength>0.04</packedlength><packedradius>auto</packedradius><cd>auto</cd>"
            f"{material('Ripstop nylon', 0.067, 'surface')}<deployevent>ejection</deployevent>"
            "<diameter>0.5</diameter><linecount>6</linecount><linelength>0.4</linelength>"
            f"{material('Elastic cord (round 2 mm, 1/16 in)', 0.0018, 'line', 'linematerial')}"
            "</parachute>")


def streamer() -> str:
    return (f"<streamer><name>Streamer</name>{position('top', 0.2)}"
            "<packedlength>0.02</packedlength><packedradius>0.01</packedradius>"
            f"{material('Ripstop nylon', 0.067, 'surface')}<striplength>0.5</striplength>"
            "<stripwidth>0.05</stripwidth></streamer>")


def shock_cord() -> str:
    return (f"<shockcord><name>Shock cord</name>{position('top', 0.17)}"
            "<packedlength>0.02</packedlength><packedradius>0.01</packedradius>"
            "<cordlength>1.0</cordlength>"
            f"{material('Elastic cord (flat 6 mm, 1/4 in)', 0.0043, 'line')}</shockcord>")


def launch_lug() -> str:
    return (f"<launchlug><name>Launch lug</name><instancecount>1</instancecount>"
            f"<instanceseparation>0.0</instanceseparation>"
            f'<angleoffset method="relative">90.0</angleoffset><radialdirection>90.0'
            f"</radialdirection>{position('middle', 0.0)}<finish>normal</finish>"
            f"{material('Cardboard', 680.0)}<radius>0.0035</radius><length>0.04</length>"
            "<thickness>0.0005</thickness></launchlug>")


def rail_button() -> str:
    return (f"<railbutton><name>Rail button</name><instancecount>2</instancecount>"
            f"<instanceseparation>0.3</instanceseparation>"
            f'<angleoffset method="relative">180.0</angleoffset>{position("middle", 0.0)}'
            f"<finish>normal</finish>{material('Delrin', 1420.0)}"
            "<outerdiameter>0.0097</outerdiameter><innerdiameter>0.008</innerdiameter>"
            "<height>0.0097</height><baseheight>0.002</baseheight>"
            "<flangeheight>0.002</flangeheight><screwheight>0.0</screwheight></railbutton>")


def full_body() -> list[str]:
    """Every accepted component kind once: nose cone (with a capped shoulder), a payload tube
    with a bulkhead, parachute, streamer, shock cord and mass component, a coupler, the motor
    tube with an inner tube, centering rings, an engine block, fins (with tabs and fillets), a
    launch lug and rail buttons, and a conical boattail."""
    payload = body_tube("Payload tube", 0.3, children=bulkhead() + parachute() + streamer()
                        + shock_cord() + mass_component() + coupler(-0.05))
    motor_children = (inner_tube() + centering_ring(0.0, "Aft ring")
                      + centering_ring(-0.15, "Fore ring") + trapezoid_fins() + launch_lug()
                      + rail_button())
    motor_tube = body_tube("Motor tube", 0.5, children=motor_children)
    return [nose(), payload, motor_tube, transition()]


def design(body: list[str], name: str = "Test rocket", extra_stage: list[str] | None = None,
           simulations: str = "", rocket_extra: str = "") -> str:
    """The XML of a design: one stage holding ``body`` (and a second, aft, stage)."""
    stages = f"<stage><name>Sustainer</name><subcomponents>{''.join(body)}</subcomponents></stage>"
    if extra_stage is not None:
        stages += (f"<stage><name>Booster</name><subcomponents>{''.join(extra_stage)}"
                   "</subcomponents></stage>")
    return ("<?xml version='1.0' encoding='utf-8'?>\n"
            '<openrocket version="1.9" creator="launchdiv tests">'
            f"<rocket><name>{name}</name>{rocket_extra}<subcomponents>{stages}"
            f"</subcomponents></rocket><simulations>{simulations}</simulations></openrocket>")


def simulation(maxmach: float = 0.45, name: str = "Simulation 1") -> str:
    return (f'<simulation status="loaded"><name>{name}</name><flightdata maxaltitude="300" '
            f'maxmach="{maxmach}"><databranch name="Sim" types="Time"><datapoint>0</datapoint>'
            "</databranch></flightdata></simulation>")


def write_ork(path: Path, xml: str, kind: str = "zip") -> Path:
    """Write ``xml`` as an OpenRocket file: ``zip`` (rocket.ork inside, as OpenRocket saves),
    ``gzip`` or ``plain``."""
    data = xml.encode("utf-8")
    if kind == "zip":
        with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
            archive.writestr("rocket.ork", data)
    elif kind == "gzip":
        path.write_bytes(gzip.compress(data))
    else:
        path.write_bytes(data)
    return path
