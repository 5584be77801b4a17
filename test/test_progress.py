"""Progress: the core callbacks count the real work, and the bar is drawn only on a terminal."""

from __future__ import annotations

import io

import numpy as np
import pytest

from launchdiv_ros.cli.progress import Progress, nested, progress_enabled


class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_enabled_only_on_a_terminal_and_never_with_json(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("LAUNCHDIV_PROGRESS", raising=False)
    assert progress_enabled(stream=_Tty())
    assert not progress_enabled(stream=io.StringIO())  # a pipe or a log file
    assert not progress_enabled(json_output=True, stream=_Tty())
    monkeypatch.setenv("LAUNCHDIV_PROGRESS", "0")
    assert not progress_enabled(stream=_Tty())
    monkeypatch.setenv("LAUNCHDIV_PROGRESS", "1")
    assert progress_enabled(stream=io.StringIO())
    assert not progress_enabled(json_output=True)


def test_bar_draws_on_its_stream_and_silent_when_disabled() -> None:
    stream = _Tty()
    with Progress("λ sweep", enabled=True, stream=stream) as bar:
        for done in range(1, 4):
            bar.callback(done, 3)
    assert "λ sweep" in stream.getvalue() and "3/3" in stream.getvalue()
    quiet = Progress("λ sweep", enabled=False, stream=_Tty())
    assert quiet.callback is None  # core gets None: no calls at all
    quiet(1, 3)
    assert quiet.stream.getvalue() == ""


def test_nested_maps_inner_loops_onto_one_bar() -> None:
    seen: list[tuple[int, int]] = []
    for k in range(2):
        inner = nested(lambda d, n: seen.append((d, n)), k, 2)
        for done in (1, 2):
            inner(done, 2)
    assert seen == [(250, 1000), (500, 1000), (750, 1000), (1000, 1000)]


def test_run_divergence_reports_every_gust_response() -> None:
    from aeroelastic_cases import stand_in_prepared
    from samples import LEGACY_SAMPLE as SAMPLE_VEHICLE

    from launchdiv_ros.core.io import load_vehicle
    from launchdiv_ros.core.pipeline import run_divergence

    vehicle = load_vehicle(str(SAMPLE_VEHICLE))
    lambdas = [20000.0, 30000.0, 40000.0]
    calls: list[tuple[int, int]] = []
    report = run_divergence(vehicle, lambdas, prepared=stand_in_prepared(vehicle),
                            progress=lambda d, n: calls.append((d, n)))
    total = len(lambdas) * (1 + len(vehicle.analysis.alpha_study_deg))
    assert calls == [(k, total) for k in range(1, total + 1)]
    quiet = run_divergence(vehicle, lambdas, prepared=stand_in_prepared(vehicle))
    np.testing.assert_array_equal([r.delta_phi for r in quiet.sweep.runs],
                                  [r.delta_phi for r in report.sweep.runs])


def test_panel_solve_reports_the_influence_rows() -> None:
    from samples import LEGACY_SAMPLE as SAMPLE_VEHICLE

    from launchdiv_ros.core.aero import solver, vehicle_mesh
    from launchdiv_ros.core.io import load_vehicle

    mesh = vehicle_mesh(load_vehicle(str(SAMPLE_VEHICLE)).geometry, "coarse")
    solver.clear_cache()
    calls: list[tuple[int, int]] = []
    flow = solver.solve_flow(mesh, 0.3, 0.05, progress=lambda d, n: calls.append((d, n)))
    done = [d for d, _ in calls]
    total = calls[-1][1]
    # every row once: strictly increasing up to the half system (symmetry) or the full one
    assert done == sorted(set(done)) and done[-1] == total
    assert total in (mesh.panel_count, mesh.panel_count // 2)
    calls.clear()
    again = solver.solve_flow(mesh, 0.3, 0.05, progress=lambda d, n: calls.append((d, n)))
    assert calls == []  # a cache hit does no work and reports none
    np.testing.assert_array_equal(again.cp, flow.cp)
