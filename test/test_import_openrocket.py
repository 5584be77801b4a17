"""``launchdiv import``: OpenRocket designs built here from minimal XML (test/ork_support.py).

- A design with every accepted component kind imports, validates, runs ``divergence`` and its
  file reloads to the same Vehicle; every component's mass is on some station.
- The masses: the lumped totals equal the continuous ones, and both equal closed forms on a
  design simple enough to have them (a conical shell, a tube, a mass component); overrides.
- The mapping: each nose shape the vehicle file has, conical transitions, a free-form fin that
  is a trapezoid, zip / gzip / plain XML, two stages, the materials table.
- Every refused kind exits 2 naming the component, and writes nothing.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import ork_support as ork
import pytest

from launchdiv_ros.cli import main
from launchdiv_ros.core.errors import InputError
from launchdiv_ros.core.io import load_vehicle
from launchdiv_ros.core.io.airframe import FlightChoice
from launchdiv_ros.core.io.openrocket import read_openrocket
from launchdiv_ros.core.io.writer import vehicle_differences

FLIGHT = FlightChoice(mach=0.4)


def _ork(tmp_path: Path, body: list[str], name: str = "design.ork", **kwargs) -> Path:
    return ork.write_ork(tmp_path / name, ork.design(body, **kwargs))


def _import(tmp_path: Path, body: list[str], stations: int = 12, **kwargs):
    return read_openrocket(_ork(tmp_path, body, **kwargs), stations=stations, flight=FLIGHT,
                           lambda_sweep=[1000.0, 2000.0])


@pytest.fixture(scope="module")
def full(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    folder = tmp_path_factory.mktemp("full")
    design = ork.write_ork(folder / "full.ork", ork.design(ork.full_body(),
                                                           simulations=ork.simulation(0.45)))
    out = folder / "full.yaml"
    assert main(["import", str(out), "--from", str(design), "--stations", "16"]) == 0
    return design, out


def test_full_design_imports_validates_and_reloads_to_the_same_vehicle(full, capsys) -> None:
    design, out = full
    vehicle = load_vehicle(str(out))
    again = read_openrocket(design, stations=16)
    assert vehicle_differences(vehicle, again.vehicle) == []
    assert main(["validate", str(out)]) == 0
    assert "valid" in capsys.readouterr().out
    text = out.read_text()
    # every component of the design holds mass on some station (the segment comments)
    for name in ("Nose cone", "Nose cone (aft shoulder)", "Nose cone (aft shoulder cap)",
                 "Payload tube", "Bulkhead", "Parachute", "Streamer", "Shock cord", "Payload",
                 "Coupler", "Motor tube", "Motor mount", "Aft ring", "Fore ring", "Fins",
                 "Fins (tabs)", "Fins (fillets)", "Launch lug", "Rail button", "Boattail"):
        assert f" {name}," in text or f" {name}\n" in text, name
    # the header says what was assumed and what left out
    assert "E = 7e+09 Pa for Kraft phenolic" in text
    assert "flight.mach = 0.45: the highest Mach number of the design's saved simulations" in text
    assert "motor D12 in innertube 'Motor mount'" in text
    assert vehicle.geometry.nose.shape == "tangent_ogive"
    assert [s.aft_diameter for s in vehicle.geometry.sections] == [0.08, 0.08, 0.06]
    fins = vehicle.geometry.fins
    assert (fins.count, fins.root_chord, fins.tip_chord, fins.span, fins.sweep_length) == (
        4, 0.12, 0.06, 0.08, 0.06)
    # the fin set sits at the bottom of the motor tube: 0.25 + 0.3 + 0.5 − 0.12
    assert fins.root_leading_edge_x == pytest.approx(0.93, abs=1e-12)
    # the time step resolves the first elastic period (a twentieth of it at most)
    from launchdiv_ros.core.timing import first_elastic_frequency

    period = 2 * math.pi / first_elastic_frequency(vehicle.structure)
    assert vehicle.analysis.time_step <= period / 20


def test_divergence_runs_on_the_imported_vehicle(full, capsys) -> None:
    _, out = full
    capsys.readouterr()
    assert main(["divergence", str(out), "--resolution", "coarse", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    # the auto sweep brackets the criterion's change of sign around the exact boundary
    assert doc["bracketed"]
    assert doc["stability_boundary"]["kind"] == "divergence"
    values = [r["lambda_N"] for r in doc["runs"]]
    assert values[0] < doc["stability_boundary"]["lambda_N"] < values[-1]


def test_lumped_totals_equal_closed_forms(tmp_path) -> None:
    # a conical nose shell, a tube and a mass component: every mass has a closed form
    L, R, t, rho = 0.3, 0.05, 0.002, 1000.0
    nose = ork.nose("conical", L, R, str(t), None, mat=ork.material("Polystyrene", rho))
    nose = nose.replace("<aftshoulderlength>0.05</aftshoulderlength>",
                        "<aftshoulderlength>0.0</aftshoulderlength>")
    tube = ork.body_tube("Tube", 1.0, "0.05", "0.0015", children=ork.mass_component(
        0.4, 0.2, 0.1), mat=ork.material("Fiberglass", 1800.0))
    imported = _import(tmp_path, [nose, tube], stations=10)
    h = t * math.hypot(1.0, R / L)  # the wall normal to the surface, radially
    xh = h * L / R  # where the shell stops being solid
    nose_mass = rho * math.pi * ((R / L) ** 2 * xh**3 / 3
                                 + ((R / L) * h * (L**2 - xh**2) - h * h * (L - xh)))
    tube_mass = 1800.0 * math.pi * (0.05**2 - 0.0485**2) * 1.0
    check = imported.check
    assert check.mass_kg == pytest.approx(nose_mass + tube_mass + 0.4, rel=1e-10)
    assert check.lumped_mass_kg == pytest.approx(check.mass_kg, rel=1e-12)
    assert check.lumped_centre_of_mass_m == pytest.approx(check.centre_of_mass_m, rel=1e-12)
    assert check.lumped_pitch_inertia_kg_m2 == pytest.approx(check.pitch_inertia_kg_m2,
                                                             rel=1e-10)
    structure = imported.vehicle.structure
    assert structure.total_mass == pytest.approx(check.mass_kg, rel=1e-12)
    assert structure.pitch_inertia == pytest.approx(check.pitch_inertia_kg_m2, rel=1e-10)
    # the tube's EI, E π (R⁴ − r⁴)/4, on every span that lies inside the tube
    tube_ei = 1.8e10 * math.pi * (0.05**4 - 0.0485**4) / 4
    inside = structure.x[:-1] >= L
    assert np.allclose(structure.flexural_rigidity[inside], tube_ei, rtol=1e-12)


def test_mass_and_centre_of_mass_overrides(tmp_path) -> None:
    def tube(children: str = "", extra: str = "") -> str:
        return ork.body_tube("Tube", 1.0, children=children, extra=extra)

    base = _import(tmp_path, [ork.nose(), tube(ork.mass_component(0.4, 0.2, 0.1))]).check
    # the mass component overridden: its 0.4 kg becomes 1.0
    payload = ork.mass_component(0.4, 0.2, 0.1, extra="<overridemass>1.0</overridemass>"
                                 "<overridesubcomponentsmass>false</overridesubcomponentsmass>")
    heavier = _import(tmp_path, [ork.nose(), tube(payload)]).check
    assert heavier.mass_kg == pytest.approx(base.mass_kg + 0.6, rel=1e-12)
    # the tube's mass overridden with its subcomponents: the branch (tube and payload) weighs
    # 2 kg, placed as the tube's own mass (OpenRocket's rule: at the tube's centre)
    override = ("<overridemass>2.0</overridemass>"
                "<overridesubcomponentsmass>true</overridesubcomponentsmass>")
    branch = _import(tmp_path, [ork.nose(), tube(ork.mass_component(0.4, 0.2, 0.1),
                                                 override)])
    tube_mass = 950.0 * math.pi * (0.04**2 - 0.0385**2) * 1.0
    assert branch.check.mass_kg == pytest.approx(base.mass_kg - tube_mass - 0.4 + 2.0,
                                                 rel=1e-9)
    assert "mass overridden to 2 kg (its subcomponents included)" in "\n".join(branch.notes)
    # a centre-of-mass override of the payload (from its fore end, 0.25 + 0.2 m) to 0.5 m:
    # its 0.4 kg move from x = 0.5 to 0.95, the total's centre by 0.4 × 0.45 / M
    moved = ork.mass_component(0.4, 0.2, 0.1, extra="<overridecg>0.5</overridecg>"
                               "<overridesubcomponentscg>false</overridesubcomponentscg>")
    shifted = _import(tmp_path, [ork.nose(), tube(moved)]).check
    assert shifted.mass_kg == pytest.approx(base.mass_kg, rel=1e-12)
    assert shifted.centre_of_mass_m - base.centre_of_mass_m == pytest.approx(
        0.4 * 0.45 / base.mass_kg, rel=1e-9)


@pytest.mark.parametrize(("shape", "parameter", "expected"), [
    ("conical", None, "cone"), ("ogive", 1.0, "tangent_ogive"), ("ogive", 0.0, "cone"),
    ("ellipsoid", None, "ellipsoid"), ("haack", 0.0, "von_karman"), ("power", 1.0, "cone"),
    ("parabolic", 0.0, "cone")])
def test_nose_shapes_that_map(tmp_path, shape, parameter, expected) -> None:
    imported = _import(tmp_path, [ork.nose(shape, parameter=parameter), ork.body_tube()])
    assert imported.vehicle.geometry.nose.shape == expected


@pytest.mark.parametrize(("shape", "parameter", "words"), [
    ("ogive", 0.5, "secant ogive"), ("haack", 1 / 3, "LV-Haack"), ("power", 0.5, "power series"),
    ("parabolic", 1.0, "parabolic series")])
def test_nose_shapes_that_do_not_map_are_refused(tmp_path, capsys, shape, parameter,
                                                 words) -> None:
    design = _ork(tmp_path, [ork.nose(shape, parameter=parameter, name="Tip"), ork.body_tube()])
    out = tmp_path / "out.yaml"
    assert main(["import", str(out), "--from", str(design), "--mach", "0.3"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("launchdiv: input error: nosecone 'Tip': nose shape cannot be mapped")
    assert words in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def _refused(tmp_path: Path, body: list[str], capsys, *, extra_stage=None) -> str:
    design = ork.write_ork(tmp_path / "refused.ork", ork.design(body, extra_stage=extra_stage))
    out = tmp_path / "refused.yaml"
    assert main(["import", str(out), "--from", str(design), "--mach", "0.3"]) == 2
    assert not out.exists()
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("launchdiv: input error: "), err
    return err


@pytest.mark.parametrize(("component", "words"), [
    (ork.elliptical_fins("Ellipse"), "ellipticalfinset 'Ellipse': elliptical fins cannot"),
    (ork.tube_fins("Tubes"), "tubefinset 'Tubes': tube fins cannot"),
    (ork.pod_set("Side pods"), "podset 'Side pods': pods make the vehicle non-axisymmetric"),
    (ork.freeform_fins([(0, 0), (0.05, 0.06), (0.09, 0.07), (0.1, 0.0)], name="Odd"),
     "freeformfinset 'Odd': a free-form fin set cannot be mapped"),
    (ork.freeform_fins([(0, 0), (0.02, 0.04), (0.05, 0.06), (0.08, 0.06), (0.1, 0.0)],
                       name="Five"), "freeformfinset 'Five': a free-form fin set cannot"),
    (ork.trapezoid_fins(cant=2.0, name="Canted"), "trapezoidfinset 'Canted': canted fins"),
    ("<sleeve><name>Sleeve</name></sleeve>", "sleeve 'Sleeve': component kind <sleeve> is not"),
])
def test_refused_components_are_named(tmp_path, capsys, component, words) -> None:
    err = _refused(tmp_path, [ork.nose(), ork.body_tube(children=component)], capsys)
    assert words in err


def test_refused_outlines_and_materials_are_named(tmp_path, capsys) -> None:
    booster = "<parallelstage><name>Boosters</name></parallelstage>"
    assert "parallelstage 'Boosters'" in _refused(
        tmp_path, [ork.nose(), ork.body_tube(children=booster)], capsys)
    flipped = ork.nose(name="Tail cone").replace("<isflipped>false", "<isflipped>true")
    assert "a flipped nose cone" in _refused(tmp_path, [flipped, ork.body_tube()], capsys)
    err = _refused(tmp_path, [ork.nose(), ork.body_tube(), ork.transition(
        "Ogive tail", shape="ogive", parameter=1.0)], capsys)
    assert "transition 'Ogive tail': transition shape ogive" in err
    err = _refused(tmp_path, [ork.nose(), ork.body_tube("Wide", radius="0.05")], capsys)
    assert "'Wide' starts at radius 0.05 m but 'Nose cone' ends at 0.04 m" in err
    err = _refused(tmp_path, [ork.nose(), ork.body_tube(
        "Odd", mat=ork.material("Unobtainium", 500.0))], capsys)
    assert "bodytube 'Odd': material 'Unobtainium' has no elastic modulus" in err
    two = ork.trapezoid_fins(name="Aft") + ork.trapezoid_fins(name="Canards",
                                                              where=ork.position("top", 0.0))
    err = _refused(tmp_path, [ork.nose(), ork.body_tube(children=two)], capsys)
    assert "trapezoidfinset 'Canards': a second fin set" in err


def test_unreadable_files_are_refused(tmp_path, capsys) -> None:
    out = tmp_path / "x.yaml"
    cases = {
        "not_xml.ork": b"hello",
        "doctype.ork": b'<?xml version="1.0"?><!DOCTYPE x [<!ENTITY a "b">]><openrocket/>',
        "empty_zip.ork": None,
    }
    import zipfile

    for name, data in cases.items():
        path = tmp_path / name
        if data is None:
            with zipfile.ZipFile(path, "w") as archive:
                archive.writestr("readme.txt", "nothing")
        else:
            path.write_bytes(data)
        assert main(["import", str(out), "--from", str(path), "--mach", "0.3"]) == 2, name
        err = capsys.readouterr().err
        assert str(path) in err and len(err.strip().splitlines()) == 1, err
    assert main(["import", str(out), "--from", str(tmp_path / "missing.ork")]) == 2
    assert "no such OpenRocket design" in capsys.readouterr().err
    assert not out.exists()


def test_free_form_trapezoid_equals_the_trapezoidal_fin_set(tmp_path) -> None:
    trapezoid = _import(tmp_path, [ork.nose(), ork.body_tube(children=ork.trapezoid_fins(
        3, 0.1, 0.04, 0.05, 0.06, tab=False).replace("<filletradius>0.005", "<filletradius>0"))])
    points = [(0.0, 0.0), (0.05, 0.06), (0.09, 0.06), (0.1, 0.0)]
    freeform = _import(tmp_path, [ork.nose(), ork.body_tube(children=ork.freeform_fins(
        points).replace(ork.material("Basswood", 500.0), ork.material("Plywood (birch)", 630.0))
        .replace("<thickness>0.003</thickness><crosssection>airfoil",
                 "<thickness>0.003</thickness><crosssection>square"))])
    a, b = trapezoid.vehicle.geometry.fins, freeform.vehicle.geometry.fins
    for key in ("count", "root_chord", "tip_chord", "span", "sweep_length",
                "root_leading_edge_x", "thickness"):
        assert getattr(a, key) == pytest.approx(getattr(b, key), abs=1e-12), key
    assert trapezoid.check.mass_kg == pytest.approx(freeform.check.mass_kg, rel=1e-12)


def test_zip_gzip_and_plain_xml_read_the_same(tmp_path) -> None:
    xml = ork.design([ork.nose(), ork.body_tube(children=ork.trapezoid_fins())])
    vehicles = []
    for kind in ("zip", "gzip", "plain"):
        path = ork.write_ork(tmp_path / f"{kind}.ork", xml, kind)
        vehicles.append(read_openrocket(path, stations=8, flight=FLIGHT,
                                        lambda_sweep=[100.0]).vehicle)
    assert vehicle_differences(vehicles[0], vehicles[1]) == []
    assert vehicle_differences(vehicles[0], vehicles[2]) == []


def test_two_stages_stack_as_one_body(tmp_path) -> None:
    booster = [ork.body_tube("Booster tube", 0.4, children=ork.trapezoid_fins(name="Booster fins"))]
    design = ork.write_ork(tmp_path / "two.ork", ork.design([ork.nose(), ork.body_tube()],
                                                            extra_stage=booster))
    imported = read_openrocket(design, stations=10, flight=FLIGHT, lambda_sweep=[100.0])
    geometry = imported.vehicle.geometry
    assert geometry.length == pytest.approx(0.25 + 0.6 + 0.4)
    assert geometry.fins.root_leading_edge_x == pytest.approx(1.25 - 0.12)
    assert "the 2 stages stacked as at lift-off" in "\n".join(imported.notes)


def test_materials_table_replaces_a_modulus(tmp_path) -> None:
    body = [ork.nose(), ork.body_tube("Tube", 1.0, "0.04")]
    table = tmp_path / "materials.yaml"
    table.write_text("materials:\n  - name: Kraft phenolic\n    elastic_modulus_Pa: 1.4e10\n"
                     "    source: the maker's datasheet\n")
    design = _ork(tmp_path, body)
    plain = read_openrocket(design, stations=8, flight=FLIGHT, lambda_sweep=[100.0])
    stiffer = read_openrocket(design, stations=8, flight=FLIGHT, lambda_sweep=[100.0],
                              materials=table)
    inside = plain.vehicle.structure.x[:-1] >= 0.25
    ratio = (stiffer.vehicle.structure.flexural_rigidity[inside]
             / plain.vehicle.structure.flexural_rigidity[inside])
    assert np.allclose(ratio, 2.0, rtol=1e-12)
    assert "the maker's datasheet" in stiffer.yaml_text()
    table.write_text("materials:\n  - name: X\n    elastic_modulus_Pa: 7\n")
    with pytest.raises(InputError, match=r"materials\[0\].elastic_modulus_Pa = 7: must be in"):
        read_openrocket(design, stations=8, flight=FLIGHT, materials=table)


def test_mach_number_from_the_design_or_refused(tmp_path, capsys) -> None:
    body = [ork.nose(), ork.body_tube()]
    out = tmp_path / "fast.yaml"
    # beyond every method, and in the transonic band between them (core.aero.methods)
    for mach, why in ((4.0, "above the highest valid Mach number"), (1.05, "band")):
        fast = ork.write_ork(tmp_path / "fast.ork",
                             ork.design(body, simulations=ork.simulation(mach)))
        assert main(["import", str(out), "--from", str(fast)]) == 2
        err = capsys.readouterr().err
        assert "outside the aerodynamic methods' ranges" in err and "give --mach" in err
        assert why in err, err
    none = ork.write_ork(tmp_path / "none.ork", ork.design(body))
    assert main(["import", str(out), "--from", str(none)]) == 2
    assert "give --mach" in capsys.readouterr().err
    assert main(["import", str(out), "--from", str(none), "--mach", "0.3", "--lambda",
                 "100,200", "--reference-lambda", "50", "--alpha-deg", "2", "--name",
                 "given"]) == 0
    vehicle = load_vehicle(str(out))
    assert (vehicle.name, vehicle.flight.mach, vehicle.flight.alpha_deg,
            vehicle.flight.reference_lambda, vehicle.analysis.lambda_values) == (
        "given", 0.3, 2.0, 50.0, (100.0, 200.0))
    capsys.readouterr()
    assert main(["import", str(out), "--from", str(none), "--mach", "0.3"]) == 2
    assert "exists already (give --force" in capsys.readouterr().err


def test_an_archive_that_unpacks_too_large_is_refused_before_it_is_parsed(tmp_path,
                                                                          monkeypatch) -> None:
    from launchdiv_ros.core import limits

    design = _ork(tmp_path, [ork.nose(), ork.body_tube()])
    monkeypatch.setattr(limits, "MAX_ORK_XML_BYTES", 500)  # the real limit is 256 MiB
    with pytest.raises(InputError, match=r"larger than 500 bytes .* once unpacked"):
        read_openrocket(design, flight=FLIGHT)


def test_json_summary_of_an_import(tmp_path, capsys) -> None:
    design = _ork(tmp_path, [ork.nose(), ork.body_tube(children=ork.mass_component())])
    out = tmp_path / "v.yaml"
    assert main(["import", str(out), "--from", str(design), "--mach", "0.3", "--stations", "6",
                 "--lambda", "100,200", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["config"] == str(out) and doc["stations"] == 6
    assert doc["lumped_mass_kg"] == pytest.approx(doc["mass_kg"], rel=1e-12)
    assert doc["lambda_sweep_N"] == [100.0, 200.0]
    assert any(n.startswith("assumed: E = ") for n in doc["notes"])
