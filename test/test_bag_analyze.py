"""launchdiv analyze: offline recomputation of Δφ and λ_div from a recorded sweep.

The bags are written with the project's writer from a sweep whose history is linear in time, so
Δφ(λ) = k·(λ − λ0)·t_c and λ_div = λ0 in closed form; the recorded verdicts are the core's.
"""

from __future__ import annotations

import dataclasses
import json
import math
from itertools import pairwise

import pytest
from bag_support import SyntheticSweep, write_synthetic_sweep

from launchdiv_ros.cli import main as cli_main
from launchdiv_ros.core.errors import BagError
from launchdiv_ros.interfaces import messages, topics
from launchdiv_ros.report.analyze import analyze_bag

SWEEP = SyntheticSweep()


@pytest.fixture(scope="module")
def good_bag(tmp_path_factory: pytest.TempPathFactory):
    return write_synthetic_sweep(tmp_path_factory.mktemp("analyze") / "good", SWEEP)


def test_recomputed_verdicts_match_closed_form_and_recording(good_bag) -> None:
    report = analyze_bag(good_bag)
    assert report.agree
    assert report.complete_bag
    assert [r.lambda_N for r in report.runs] == list(SWEEP.lambdas)
    for run in report.runs:
        assert run.recomputed is not None
        expected = SWEEP.expected_delta_phi(run.lambda_N)
        # closed form of the linear history, to round-off of a few ulps of α0 ≈ 0.087 rad
        assert run.recomputed.delta_phi == pytest.approx(expected, abs=1e-15)
        assert run.recomputed.stable == (expected < 0.0)
        assert run.recorded_state == run.recomputed.state
        assert run.delta_phi_difference_rad == 0.0  # same floats, same function: bit for bit
    (sweep,) = report.sweeps
    assert sweep.sweep_id == SWEEP.sweep_id
    assert sweep.lambda_div_N == pytest.approx(SWEEP.lambda0, rel=1e-12)
    assert sweep.recorded_lambda_div_N == sweep.lambda_div_N


@pytest.mark.parametrize("stamping", ["clock", "legacy"])
def test_stamps_from_a_clock_and_older_run_infos_give_the_same_verdicts(
        tmp_path, stamping: str) -> None:
    """Stamps counting from each run's start stamp (the response node's: an epoch clock, runs
    one after the other) and a bag of an older version (stamps from 0, run infos without the
    start key) recompute to the same Δφ, bit for bit, as the stamps-from-0 bag."""
    step_ns = round(SWEEP.time_step_s * 1e9)
    run_ns = round(SWEEP.end_time_s * 1e9) + step_ns
    starts = [1_765_000_000_123_456_789 + k * run_ns for k in range(len(SWEEP.lambdas))]
    bag = write_synthetic_sweep(
        tmp_path / stamping, SWEEP, start_stamps_ns=starts if stamping == "clock" else None,
        legacy_run_info=stamping == "legacy")
    report = analyze_bag(bag)
    reference = analyze_bag(write_synthetic_sweep(tmp_path / "from0", SWEEP))
    assert report.agree, report.to_dict()
    for run, expected in zip(report.runs, reference.runs, strict=True):
        assert run.grid_ok and run.missing_count == 0
        assert run.recomputed.delta_phi == expected.recomputed.delta_phi
    assert report.sweeps[0].lambda_div_N == reference.sweeps[0].lambda_div_N
    if stamping == "clock":  # the stamps really are the clock's, increasing across the runs
        from launchdiv_ros.bag import BagReader

        stamps = [m.message.header.stamp.sec * 10**9 + m.message.header.stamp.nanosec
                  for m in BagReader(bag).messages([topics.STATE], decode=True)]
        assert stamps[0] == starts[0] and all(b > a for a, b in pairwise(stamps))


def _flip_run(verdict: messages.SweepVerdict, index: int, **changes) -> messages.SweepVerdict:
    runs = list(verdict.runs)
    runs[index] = dataclasses.replace(runs[index], **changes)
    return dataclasses.replace(verdict, runs=tuple(runs))


def test_tampered_delta_phi_is_detected(tmp_path) -> None:
    def tamper(verdict: messages.SweepVerdict) -> messages.SweepVerdict:
        run = verdict.runs[1]
        return _flip_run(verdict, 1, delta_phi_rad=run.delta_phi_rad * (1 + 1e-6))

    bag = write_synthetic_sweep(tmp_path / "tampered", SWEEP, tamper=tamper)
    report = analyze_bag(bag)
    assert not report.agree
    bad = [r.run_id for r in report.runs if not r.agree]
    assert bad == ["run-01"]
    assert report.runs[1].delta_phi_difference_rad == pytest.approx(
        abs(SWEEP.expected_delta_phi(SWEEP.lambdas[1])) * 1e-6, rel=1e-6
    )


def test_tampered_verdict_and_lambda_div_are_detected(tmp_path, capsys) -> None:
    def tamper(verdict: messages.SweepVerdict) -> messages.SweepVerdict:
        flipped = _flip_run(verdict, 2, state="stable")
        return dataclasses.replace(flipped, lambda_div_N=verdict.lambda_div_N + 1.0)

    bag = write_synthetic_sweep(tmp_path / "flipped", SWEEP, tamper=tamper)
    assert cli_main(["analyze", str(bag), "--json"]) == 1
    document = json.loads(capsys.readouterr().out)
    assert document["agree"] is False
    assert [r["agree"] for r in document["runs"]] == [True, True, False, True]
    assert document["sweeps"][0]["agree"] is False
    assert document["sweeps"][0]["lambda_div_N"] == pytest.approx(SWEEP.lambda0, rel=1e-12)


def test_stale_run_agrees_only_when_the_history_stops(tmp_path) -> None:
    # run-03 (unstable) loses its samples after 10 ms < t_c: stale in the monitor and offline
    bag = write_synthetic_sweep(tmp_path / "stale", SWEEP, drop_after_s={"run-03": 0.010})
    report = analyze_bag(bag)
    assert report.agree, [r.reason for r in report.runs]
    assert report.runs[3].recorded_state == "stale" and report.runs[3].recomputed is None
    # λ_div comes from the runs that completed: run-01 stable, run-02 unstable still bracket it
    assert report.sweeps[0].lambda_div_N == pytest.approx(SWEEP.lambda0, rel=1e-12)


def test_cli_text_and_exit_codes(good_bag, tmp_path, capsys) -> None:
    assert cli_main(["analyze", str(good_bag)]) == 0
    out = capsys.readouterr().out
    assert "AGREE" in out and "run-03" in out
    assert cli_main(["analyze", str(tmp_path / "missing")]) == 2
    assert "bag error" in capsys.readouterr().err
    garbage = tmp_path / "garbage"
    garbage.mkdir()
    (garbage / "garbage_0.mcap").write_bytes(b"not an mcap file at all")
    assert cli_main(["analyze", str(garbage)]) == 2
    err = capsys.readouterr().err
    assert "not a readable MCAP" in err and len(err.strip().splitlines()) == 1


def test_truncated_bag_is_analyzed_to_its_last_flush(good_bag, tmp_path) -> None:
    # What a SIGKILL leaves: the file cut inside its summary, no metadata.yaml.
    cut = tmp_path / "cut"
    cut.mkdir()
    source = next(good_bag.glob("*.mcap")).read_bytes()
    (cut / "cut_0.mcap").write_bytes(source[: len(source) - 200])
    report = analyze_bag(cut)
    assert not report.complete_bag
    assert report.agree


def test_bag_without_runs_is_refused(tmp_path) -> None:
    from launchdiv_ros.bag import BagWriter

    with BagWriter(tmp_path / "empty") as writer:
        writer.add_topic("/launchdiv/divergence/unstable", "std_msgs/msg/Bool")
    with pytest.raises(BagError, match="holds no run"):
        analyze_bag(tmp_path / "empty")
    assert math.isfinite(SWEEP.lambda0)


def test_bag_where_no_run_was_judged_is_not_agreement(tmp_path, capsys) -> None:
    # every run stale before t_c: nothing was judged, offline nor online
    cuts = {f"run-{i:02d}": 0.005 for i in range(len(SWEEP.lambdas))}
    bag = write_synthetic_sweep(tmp_path / "all_stale", SWEEP, drop_after_s=cuts)
    report = analyze_bag(bag)
    assert all(r.agree for r in report.runs)  # each run alone: stale in both
    assert report.judged_runs == 0
    assert not report.agree
    assert any("no run was judged" in note for note in report.notes)
    assert cli_main(["analyze", str(bag)]) == 1
    assert "no run was judged" in capsys.readouterr().out
    assert cli_main(["analyze", str(bag), "--json"]) == 1
    document = json.loads(capsys.readouterr().out)
    assert document["agree"] is False and document["judged_runs"] == 0
