"""The lumping of an imported airframe (core/io/lumping.py) and the materials table.

- A uniform rod lumps to the model of docs/conventions.md §2: N equal lumps at the segment
  centres, m = m̄L/N, J = m L²/(12 N²).
- A mass is split by the overlap of its length with each segment; a point mass on a segment
  edge belongs to the segment aft of it; totals are kept; an empty segment and a station off
  the body are refused.
- The spans' EI is the harmonic mean of EI(x) (springs in series).
- The shipped materials table has every material the brief names, each with a source.
"""

from __future__ import annotations

import numpy as np
import pytest

from launchdiv_ros.core.errors import InputError
from launchdiv_ros.core.io.lumping import PointMass, Stiffness, lump, span_rigidities, uniform
from launchdiv_ros.core.io.materials import DEFAULT_TABLE, load_materials


def test_uniform_rod_is_the_conventions_lumped_beam() -> None:
    length, per_length, n = 2.0, 3.0, 8
    lumped = lump([uniform("rod", 0.0, length, per_length, 0.0)], length, n)
    m = per_length * length / n
    assert np.allclose(lumped.x, (np.arange(n) + 0.5) * length / n, rtol=0, atol=1e-15)
    assert np.allclose(lumped.mass, m, rtol=1e-14)
    assert np.allclose(lumped.rotary_inertia, m * length**2 / (12 * n * n), rtol=1e-12)
    assert lumped.check.worst_relative_difference < 1e-13


def test_masses_split_by_overlap_and_point_masses_on_edges() -> None:
    # a 0.3 m long 1.2 kg piece over segments [0, 0.5) and [0.5, 1.0): 0.8 kg and 0.4 kg
    pieces = [uniform("tube", 0.0, 1.0, 0.1, 0.0), uniform("payload", 0.3, 0.3, 4.0, 0.0),
              PointMass("edge", 0.5, 2.0, 0.01)]
    lumped = lump(pieces, 1.0, 2)
    assert lumped.mass[0] == pytest.approx(0.05 + 0.8, rel=1e-14)
    assert lumped.mass[1] == pytest.approx(0.05 + 0.4 + 2.0, rel=1e-14)  # the edge mass aft
    assert lumped.names == (("tube", "payload"), ("tube", "payload", "edge"))
    first = (0.05 * 0.25 + 0.8 * 0.4) / 0.85
    assert lumped.x[0] == pytest.approx(first, rel=1e-14)
    check = lumped.check
    assert check.lumped_mass_kg == pytest.approx(check.mass_kg, rel=1e-15)
    assert check.lumped_pitch_inertia_kg_m2 == pytest.approx(check.pitch_inertia_kg_m2,
                                                             rel=1e-12)


def test_empty_segment_and_mass_off_the_body_are_refused() -> None:
    with pytest.raises(InputError, match=r"station segment 1 \(\[0.5, 1\] m\) holds no mass"):
        lump([uniform("nose part", 0.0, 0.5, 1.0, 0.0)], 1.0, 2)
    with pytest.raises(InputError, match=r"station 1 would sit at x = 2.99888 m, off the body"):
        lump([uniform("tube", 0.0, 1.0, 0.01, 0.0), PointMass("far", 3.0, 10.0)], 1.0, 2)


def test_span_rigidity_is_the_harmonic_mean() -> None:
    def rigidity(x: np.ndarray) -> np.ndarray:
        return np.where(x < 1.0, 100.0, 300.0)

    spans = span_rigidities(Stiffness(rigidity, (1.0,)), np.array([0.0, 2.0, 3.0]))
    assert spans[0] == pytest.approx(2.0 / (1.0 / 100.0 + 1.0 / 300.0), rel=1e-14)
    assert spans[1] == pytest.approx(300.0, rel=1e-14)
    with pytest.raises(InputError, match="no airframe shell carries bending"):
        span_rigidities(Stiffness(lambda x: np.where(x < 1.0, 100.0, 0.0), (1.0,)),
                        np.array([0.0, 2.0]))


def test_shipped_materials_table() -> None:
    table = load_materials()
    for name in ("Aluminum", "Aluminium 7075-T6", "Aluminum 2024-T3", "Carbon fibre",
                 "Fiberglass", "Kraft phenolic", "Cardboard", "Blue tube", "Steel"):
        found = table.find(name)
        assert found is not None, name
        assert found.source and 1e9 <= found.elastic_modulus_Pa <= 3e11, name
    assert all(m.source for m in table.entries)
    assert DEFAULT_TABLE.is_file()
