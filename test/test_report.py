"""The report: figures exist, are real PNGs and not blank; the data behind them is the analysis'.

The in-process path takes ``core.pipeline.run_divergence`` on the sample vehicle (real TMM modal
basis; the stand-in station loads of test/aeroelastic_cases so the test does not wait on a panel
solve). The bag path records those same results as the nodes publish them (the project's bag
writer, the messages module's conversions) and rebuilds the report from the bag alone: every
number it shows must equal the in-process analysis (λ_div, margin, Δφ per run, frequencies,
structure, α study) and the surface Cp must survive the colour encoding of the markers.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from samples import LEGACY_SAMPLE as SAMPLE_VEHICLE

from launchdiv_ros import report
from launchdiv_ros.core.aero.surface import SurfaceCp
from launchdiv_ros.core.io import load_vehicle
from launchdiv_ros.interfaces import markers as viz
from launchdiv_ros.interfaces import messages, rosenv, topics

rosenv.prepare()

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def analysis():
    from aeroelastic_cases import loads as stand_in_loads

    from launchdiv_ros.core.aero.mesh import Resolution, mesh_vehicle
    from launchdiv_ros.core.modal import modal_basis
    from launchdiv_ros.core.pipeline import Prepared, run_divergence

    vehicle = load_vehicle(str(SAMPLE_VEHICLE))
    s = vehicle.structure
    cn = np.zeros(s.x.size)
    cn[0], cn[1], cn[-1] = 1.2, 0.8, 8.0
    prepared = Prepared(loads=stand_in_loads(s.x, cn, d_ref=vehicle.reference.diameter),
                        basis=modal_basis(s, count=vehicle.analysis.modes))
    # with these stand-in loads Δφ changes sign between 32 and 40 kN (the boundary is ≈ 46 kN)
    lambdas = [8000.0, 16000.0, 24000.0, 32000.0, 40000.0, 48000.0]
    result = run_divergence(vehicle, lambda_values=lambdas, prepared=prepared)
    mesh = mesh_vehicle(vehicle.geometry, Resolution.preset("coarse"))
    # A smooth stand-in Cp field (the round trip through the markers is what is tested here).
    c = mesh.centroids
    cp = 1.0 - 2.25 * np.sin(np.pi * c[:, 0] / c[:, 0].max()) ** 2 + 3.0 * c[:, 2]
    surface = SurfaceCp(np.asarray(mesh.vertices), np.asarray(mesh.panels),
                               np.asarray(mesh.component), cp, vehicle.flight.mach,
                               vehicle.flight.alpha_deg, vehicle.reference.diameter,
                               vehicle.reference.area)
    return vehicle, result, surface


def _record(out: Path, vehicle, result, surface) -> Path:
    """Write the bag the graph would: latched inputs, every run's states, the monitor's status."""
    from rclpy.serialization import serialize_message

    from launchdiv_ros.bag import BagWriter, QosProfile

    writer = BagWriter(out, flush_period_s=0.5)
    for topic, kind in {**topics.TOPIC_TYPES, **topics.AUX_TOPIC_TYPES}.items():
        spec = topics.TOPIC_QOS[topic]
        writer.add_topic(topic, kind, [QosProfile(depth=spec.depth, durability=spec.durability)])
    clock = [1_700_000_000 * 10**9]

    def put(topic: str, msg) -> None:
        clock[0] += 100_000
        writer.write(topic, serialize_message(msg), clock[0])

    basis, loads = result.prepared.basis, result.prepared.loads
    put(topics.STRUCTURE, messages.structure_to_message(vehicle.structure))
    put(topics.LOADS, messages.loads_to_message(loads))
    put(topics.FREQUENCIES, messages.frequencies_to_message(basis.frequencies))
    put(topics.MODES, messages.modes_to_message(basis))
    put(topics.VIZ_SURFACE, viz.surface_markers(
        surface.vertices, surface.panels, surface.cp, component=surface.component,
        mach=surface.mach, alpha_deg=surface.alpha_deg,
        reference_length=surface.reference_length, reference_area=surface.reference_area))
    names = topics.station_names(vehicle.structure.x.size)
    a = vehicle.analysis
    from launchdiv_ros.core.divergence import SweepRun
    from launchdiv_ros.core.pipeline import run_response

    study_lambda = report.alpha_study_lambda(result)
    plans = [("sweep-main", result.sweep, list(result.sweep.runs))]
    for k, sweep in enumerate(result.alpha_study.sweeps):
        degrees = math.degrees(sweep.alpha0_rad)
        if not math.isclose(degrees, result.alpha_deg):
            run = next(r for r in sweep.runs if r.lambda_N == study_lambda)
            response = run_response(vehicle, study_lambda, degrees, prepared=result.prepared)
            plans.append((f"sweep-alpha-{k}", sweep,
                          [SweepRun(study_lambda, run.criterion, response)]))
    for sweep_id, sweep, runs in plans:
        verdicts = []
        for index, run in enumerate(runs):
            info = messages.RunInfo(
                run_id=f"{sweep_id}-{index:02d}", lambda_N=run.lambda_N,
                alpha_deg=math.degrees(sweep.alpha0_rad), time_step_s=a.time_step,
                end_time_s=a.end_time, compare_time_s=a.compare_time, sweep_id=sweep_id,
                run_index=index, run_count=len(runs), reference_lambda_N=result.reference_lambda,
                station_count=len(names), vehicle=vehicle.name)
            put(topics.RUN_INFO, messages.run_info_to_message(info))
            resp = run.response
            for i, t in enumerate(resp.time):
                put(topics.STATE, messages.state_to_message(
                    info.run_id, float(t), resp.deflection[i], resp.velocity[i],
                    resp.local_incidence[i], names))
            verdicts.append(messages.RunVerdict.from_criterion(info, run.criterion,
                                                               resp.time.size, 0))
        bracketed = sweep.lambda_div is not None and sweep_id == "sweep-main"
        put(topics.STATUS, messages.status_to_message(messages.SweepVerdict(
            sweep_id=sweep_id, lambda_div_N=sweep.lambda_div if bracketed else math.nan,
            margin_percent=sweep.margin_percent if bracketed else math.nan, bracketed=bracketed,
            reference_lambda_N=result.reference_lambda,
            alpha_deg=math.degrees(sweep.alpha0_rad), runs_done=len(runs), run_count=len(runs),
            complete=True, state=topics.SWEEP_COMPLETE, runs=tuple(verdicts)), vehicle.name))
    writer.close()
    return out


@pytest.fixture(scope="module")
def from_bag(analysis, tmp_path_factory):
    vehicle, result, surface = analysis
    bag = _record(tmp_path_factory.mktemp("report") / "bag", vehicle, result, surface)
    return bag, report.report_data_from_bag(bag)


def test_bag_report_numbers_equal_the_analysis(analysis, from_bag) -> None:
    vehicle, result, _ = analysis
    _, data = from_bag
    assert result.sweep.bracketed, "the test needs a bracketed sweep to compare λ_div"
    # the λ_div the figure marks and the report prints is the computed one (recorded exactly)
    assert data.sweep.lambda_div == result.sweep.lambda_div
    assert data.sweep.margin_percent == result.sweep.margin_percent
    assert [r.lambda_N for r in data.sweep.runs] == [r.lambda_N for r in result.sweep.runs]
    for got, want in zip(data.sweep.runs, result.sweep.runs, strict=True):
        assert got.criterion.delta_phi == pytest.approx(want.criterion.delta_phi, abs=1e-15)
        assert got.stable == want.stable
        # the plotted histories are the computed ones (stamps quantised to 1 ns)
        np.testing.assert_allclose(got.response.time, want.response.time, atol=1e-9)
        np.testing.assert_array_equal(got.response.local_incidence, want.response.local_incidence)
    np.testing.assert_array_equal(data.basis.frequencies, result.prepared.basis.frequencies)
    np.testing.assert_array_equal(data.basis.deflection, result.prepared.basis.deflection)
    np.testing.assert_array_equal(data.structure.mass, vehicle.structure.mass)
    np.testing.assert_array_equal(data.structure.flexural_rigidity,
                                  vehicle.structure.flexural_rigidity)
    np.testing.assert_array_equal(data.loads.cn_alpha, result.prepared.loads.cn_alpha)
    assert data.loads.reference_length == vehicle.reference.diameter
    # the exact boundary recomputed from the recorded loads and modes equals the in-process one
    assert data.boundary.lambda_N == pytest.approx(result.boundary.lambda_N, rel=1e-9)
    assert data.boundary.kind == result.boundary.kind
    # the α study: every α at one λ; Δφ scales with α0 (linear response)
    alphas = sorted(math.degrees(r.alpha0_rad) for r in data.alpha_runs)
    assert alphas == pytest.approx(sorted(vehicle.analysis.alpha_study_deg))
    ratios = []
    for resp in data.alpha_runs:
        want = next(run for sweep in result.alpha_study.sweeps for run in sweep.runs
                    if sweep.alpha0_rad == pytest.approx(resp.alpha0_rad)
                    and run.lambda_N == resp.lambda_N)
        from launchdiv_ros.core.divergence import slope_criterion

        again = slope_criterion(resp.time, resp.local_incidence, resp.alpha0_rad,
                                vehicle.analysis.compare_time)
        assert again.delta_phi == pytest.approx(want.criterion.delta_phi, abs=1e-15)
        ratios.append(want.criterion.delta_phi / resp.alpha0_rad)
    assert np.ptp(ratios) < 1e-9 * max(abs(r) for r in ratios)


def test_surface_cp_survives_the_markers(analysis, from_bag) -> None:
    _, _, surface = analysis
    _, data = from_bag
    order = viz.surface_order(surface.component)
    span = float(np.ptp(surface.cp))
    # colours are float32: Cp back to a few parts in 1e7 of its range
    np.testing.assert_allclose(data.surface.cp, surface.cp[order], atol=1e-6 * span, rtol=0)
    np.testing.assert_array_equal(data.surface.component, surface.component[order])
    np.testing.assert_allclose(data.surface.mesh().corners, surface.vertices[surface.panels][order],
                               atol=1e-12)


def _assert_real_figure(path: Path) -> None:
    import matplotlib.image

    raw = path.read_bytes()
    assert raw[:8] == PNG_SIGNATURE, path.name
    assert 15_000 < len(raw) < 5_000_000, (path.name, len(raw))
    pixels = matplotlib.image.imread(path)
    assert pixels.shape[0] >= 300 and pixels.shape[1] >= 400, (path.name, pixels.shape)
    # not blank: a white canvas has zero variance; a drawn figure has lines and text
    assert float(np.var(pixels[..., :3])) > 1e-3, path.name


def test_blank_image_would_be_caught(tmp_path: Path) -> None:
    import matplotlib.pyplot as plt

    figure = plt.figure(figsize=(6, 4))
    figure.savefig(tmp_path / "blank.png")
    plt.close(figure)
    with pytest.raises(AssertionError):
        _assert_real_figure(tmp_path / "blank.png")


@pytest.mark.parametrize("source", ["bag", "pipeline"])
def test_report_writes_every_figure_and_the_tables(source, analysis, from_bag,
                                                   tmp_path: Path) -> None:
    vehicle, result, surface = analysis
    data = from_bag[1] if source == "bag" else report.report_data_from_pipeline(
        vehicle, result, surface=surface)
    calls: list[tuple[int, int]] = []
    files = report.write_report(data, tmp_path, progress=lambda d, n: calls.append((d, n)))
    assert files.missing == {}, files.missing
    assert sorted(files.figures) == sorted(name for name, _ in report.FIGURES)
    for path in files.figures.values():
        _assert_real_figure(path)
    assert calls[-1] == (len(report.FIGURES), len(report.FIGURES))
    text = files.markdown.read_text(encoding="utf-8")
    assert f"λ_div = {result.sweep.lambda_div:.6g} N" in text
    assert f"{result.sweep.margin_percent:+.3g} %" in text
    for run in result.sweep.runs:  # Table 1: one row per λ with its Δφ
        assert f"| {run.lambda_N:g} |" in text and f"{run.criterion.delta_phi:+.4f}" in text
    for w in result.prepared.basis.frequencies[2:]:  # the frequency table
        assert f"| {w:.5g} |" in text
    assert f"**λ = {result.boundary.lambda_N:.6g} N** ({result.boundary.kind}" in text
    for name, _ in report.FIGURES:
        assert f"]({name})" in text


def test_bag_without_structure_or_surface_says_so(analysis, tmp_path: Path) -> None:
    """A figure from a bag uses only what the bag holds: no structure topic, no Fig. 1."""
    from rclpy.serialization import serialize_message

    from launchdiv_ros.bag import BagWriter, QosProfile

    _, result, _ = analysis
    writer = BagWriter(tmp_path / "bag")
    writer.add_topic(topics.FREQUENCIES, topics.FLOAT64_MULTI_ARRAY,
                     [QosProfile(depth=1, durability="transient_local")])
    writer.add_topic(topics.MODES, topics.FLOAT64_MULTI_ARRAY,
                     [QosProfile(depth=1, durability="transient_local")])
    writer.write(topics.FREQUENCIES, serialize_message(
        messages.frequencies_to_message(result.prepared.basis.frequencies)), 1)
    writer.write(topics.MODES, serialize_message(
        messages.modes_to_message(result.prepared.basis)), 2)
    writer.close()
    data = report.report_data_from_bag(tmp_path / "bag")
    files = report.write_report(data, tmp_path / "out")
    assert set(files.figures) == {"fig2_modes.png"}
    assert topics.STRUCTURE in files.missing["fig1_structure.png"]
    assert topics.VIZ_SURFACE in files.missing["fig3_mesh_cp.png"]
    assert "Not drawn" in files.markdown.read_text(encoding="utf-8")


def test_analyze_cli_writes_the_report(from_bag, tmp_path: Path, capsys) -> None:
    import json

    from launchdiv_ros.cli import main

    bag, data = from_bag
    code = main(["analyze", str(bag), "--report", str(tmp_path / "rep"), "--json"])
    document = json.loads(capsys.readouterr().out)  # still exactly one JSON document
    assert code == 0 and document["agree"] is True
    assert document["report"]["missing"] == {}
    assert sorted(document["report"]["figures"]) == sorted(name for name, _ in report.FIGURES)
    text = (tmp_path / "rep" / "report.md").read_text(encoding="utf-8")
    assert f"λ_div = {data.sweep.lambda_div:.6g} N" in text


def test_parallel_and_serial_reports_draw_the_same_figures(from_bag, tmp_path: Path) -> None:
    """The figure pool (forkserver/spawn workers fed picklable tasks) writes the same figures,
    pixel for pixel, as drawing them one after the other in this process."""
    import matplotlib.image

    bag, data = from_bag
    serial = report.write_report(data, tmp_path / "serial", workers=1)
    calls: list[tuple[int, int]] = []
    parallel = report.write_bag_report(bag, tmp_path / "parallel", workers=2,
                                       progress=lambda d, n: calls.append((d, n)))
    assert list(parallel.figures) == list(serial.figures) == [name for name, _ in report.FIGURES]
    assert parallel.missing == serial.missing == {}
    assert [d for d, _ in calls] == list(range(1, len(report.FIGURES) + 1))
    for name, path in parallel.figures.items():
        _assert_real_figure(path)
        np.testing.assert_array_equal(matplotlib.image.imread(path),
                                      matplotlib.image.imread(serial.figures[name]), name)
    assert parallel.markdown.read_text(encoding="utf-8") == \
        serial.markdown.read_text(encoding="utf-8")


def test_a_pool_that_fails_leaves_the_figures_to_this_process(from_bag, tmp_path: Path) -> None:
    _, data = from_bag
    pool = report.figure_pool(2)
    assert pool is not None, "this platform should have a process pool"
    pool.shutdown()  # every submit now fails: the report must still be complete
    files = report.write_report(data, tmp_path, pool=pool)
    assert files.missing == {} and len(files.figures) == len(report.FIGURES)


def test_robust_colour_range_ignores_the_extremes() -> None:
    from launchdiv_ros.plots.mesh import robust_range

    values = np.arange(101.0)  # percentile p of 0 … 100 is p itself (linear interpolation)
    values[0] = -1e6  # one stagnation-like outlier must not set the range
    low, high, clipped = robust_range(values, (2.0, 98.0))
    assert (low, high) == pytest.approx((2.0, 98.0), abs=1e-12)
    assert clipped == 4  # -1e6 and 1 below; 99 and 100 above
    assert robust_range(np.full(5, 3.0)) == (3.0, 4.0, 0)  # constant field: a unit range
    assert robust_range([np.nan, np.nan]) == (0.0, 1.0, 0)


def test_every_figure_has_a_task_a_drawing_order_and_a_reason(tmp_path: Path) -> None:
    """No figure is dropped silently: each has a task or the reason it has none, a place in the
    pool's order, and a heading followed by its image or its reason in report.md."""
    names = [name for name, _ in report.FIGURES]
    assert sorted(report._COST_ORDER) == sorted(names)
    empty = report.ReportData(title="empty", source="nothing", structure=None, basis=None,
                              loads=None, surface=None, sweep=None,
                              absent={"surface": f"the bag holds no {topics.VIZ_SURFACE} message"})
    tasks = report.figure_tasks(empty)
    assert sorted(tasks) == sorted(names)
    assert all(isinstance(reason, str) and reason for reason in tasks.values())
    files = report.write_report(empty, tmp_path, workers=1)
    assert files.figures == {} and set(files.missing) == set(names)
    lines = files.markdown.read_text(encoding="utf-8").splitlines()
    for name, caption in report.FIGURES:
        at = lines.index(f"### {caption}")
        assert lines[at + 2] == f"Not drawn: {tasks[name]}."
    assert f"Not drawn: the bag holds no {topics.VIZ_SURFACE} message." in lines
    assert any(line.startswith("Not available: ") for line in lines)  # the boundary says why


def test_a_figure_that_fails_to_draw_says_why(from_bag, tmp_path: Path, monkeypatch) -> None:
    _, data = from_bag

    def broken(*args):
        raise ValueError("no finite value to plot")

    from launchdiv_ros.report import figures

    monkeypatch.setattr(figures, "_plot_structure", broken)
    files = report.write_report(data, tmp_path, workers=1)
    assert files.missing == {
        "fig1_structure.png": "drawing failed (ValueError: no finite value to plot)"}
    assert not (tmp_path / "fig1_structure.png").exists()
    assert "Not drawn: drawing failed (ValueError: no finite value to plot)." in \
        files.markdown.read_text(encoding="utf-8")
