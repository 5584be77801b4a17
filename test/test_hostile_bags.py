"""A corpus of hostile bags: every way a bag can be cut, corrupted or forged, and what analyze says.

Each case starts from a real synthetic sweep (bag_support.write_synthetic_sweep: 4 runs of 19
samples, t = i·1 ms for i = 0..18, one LOADS, one STATUS after each run: 85 messages) and
mutates it: bytes cut off or flipped in the file, messages dropped, duplicated, reordered or
rewritten (the bag then written again with the project's BagWriter, so only the content is
hostile), metadata.yaml deleted or replaced, a topic recorded with another type. Every case
states its exact outcome:

- AGREE: ``analyze_bag`` agrees and the CLI exits 0;
- DISAGREE: it disagrees naming exactly the runs (or sweeps) at fault, each with the text that
  says why (the missing or extra indices), and the CLI exits 1;
- ERROR: a BagError whose one-line message names the file and what is wrong, and the CLI exits
  2 with that single line on stderr.

Nothing may raise anything else (a traceback) or take more than a few seconds.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import re
import shutil
import struct
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
import yaml
from bag_support import SyntheticSweep, write_synthetic_sweep

from launchdiv_ros.bag import BagReader, BagWriter, QosProfile
from launchdiv_ros.cli import main as cli_main
from launchdiv_ros.core.errors import BagError
from launchdiv_ros.interfaces import messages, rosenv, topics
from launchdiv_ros.report.analyze import AnalysisReport, analyze_bag

rosenv.prepare()

SWEEP = SyntheticSweep()
RUNS = tuple(f"run-{i:02d}" for i in range(len(SWEEP.lambdas)))
SAMPLES = 19  # i = 0..18: end_time 18 ms at Δt = 1 ms
CASE_SECONDS = 5.0  # each case, bag building included, on a loaded 2-core machine
MAGIC = b"\x89MCAP0\r\n"
CHUNK, MESSAGE_INDEX, DATA_END, FOOTER = 0x06, 0x07, 0x0F, 0x02


# --- the source sweep and its records ----------------------------------------------------------


@dataclass(frozen=True)
class Rec:
    """One message of the sweep: topic, CDR bytes, log time (ns); run and sample index i."""

    topic: str
    data: bytes
    log_time: int
    run: str = ""
    index: int = -1


def _records(bag: Path) -> list[Rec]:
    """The messages of ``bag`` in file order, read with mcap itself (not the code under test)."""
    from mcap.reader import make_reader
    from rclpy.serialization import deserialize_message

    out = []
    with next(bag.glob("*.mcap")).open("rb") as stream:
        for _, channel, message in make_reader(stream).iter_messages(log_time_order=False):
            run, index = "", -1
            if channel.topic == topics.STATE:
                raw = messages.parse_state_cdr(message.data)
                run, index = raw.run_id, round(raw.t / SWEEP.time_step_s)
            elif channel.topic == topics.RUN_INFO:
                status = deserialize_message(message.data, topics.message_class(topics.RUN_INFO))
                run = messages.run_info_from_message(status).run_id
            out.append(Rec(channel.topic, message.data, message.log_time, run, index))
    return out


def write_bag(out: Path, records: list[Rec], *, flush_every: int | None = None,
              flush_after: tuple[int, ...] = (), compression: str = "lz4",
              types: dict[str, str] | None = None,
              definitions: dict[str, str] | None = None) -> Path:
    """Write ``records`` in their order (their log times kept) with the project's BagWriter; a
    flush (a chunk boundary) after every ``flush_every`` messages and after the k-th message
    for k in ``flush_after`` (1-based)."""
    writer = BagWriter(out, flush_period_s=1.0, compression=compression)
    for topic in dict.fromkeys(r.topic for r in records):
        spec = topics.TOPIC_QOS[topic]
        kind = (types or {}).get(topic, topics.TOPIC_TYPES[topic])
        writer.add_topic(topic, kind, [QosProfile(depth=spec.depth, durability=spec.durability)],
                         definition=(definitions or {}).get(topic))
    for k, record in enumerate(records):
        writer.write(record.topic, record.data, record.log_time)
        if (flush_every and (k + 1) % flush_every == 0) or k + 1 in flush_after:
            writer.flush()
    writer.close()
    return out


def layout(mcap: Path) -> list[tuple[int, int, int]]:
    """(offset, opcode, end offset) of every top-level record of a complete MCAP file."""
    data = mcap.read_bytes()
    out, pos = [], len(MAGIC)
    while pos < len(data) - len(MAGIC):
        opcode, length = struct.unpack_from("<BQ", data, pos)
        out.append((pos, opcode, pos + 9 + length))
        pos += 9 + length
    return out


def chunk_payload(mcap: Path, which: int) -> tuple[int, int, int]:
    """(offset of the chunk's CRC field, of its compressed payload, payload length) of the
    ``which``-th chunk."""
    data = mcap.read_bytes()
    offset = [o for o, op, _ in layout(mcap) if op == CHUNK][which]
    crc_at = offset + 9 + 24
    (name_length,) = struct.unpack_from("<I", data, crc_at + 4)
    length_at = crc_at + 8 + name_length
    (payload_length,) = struct.unpack_from("<Q", data, length_at)
    return crc_at, length_at + 8, payload_length


@dataclass(frozen=True)
class Source:
    plain: Path  # write_synthetic_sweep as it is: one lz4 chunk, closed cleanly
    chunked: Path  # the same messages, a chunk every 20 messages (5 chunks)
    records: list[Rec]


@pytest.fixture(scope="module")
def source(tmp_path_factory: pytest.TempPathFactory) -> Source:
    root = tmp_path_factory.mktemp("hostile")
    plain = write_synthetic_sweep(root / "plain", SWEEP)
    records = _records(plain)
    assert len(records) == 1 + len(RUNS) * (SAMPLES + 2)
    chunked = write_bag(root / "chunked", records, flush_every=20)
    assert sum(op == CHUNK for _, op, _ in layout(_mcap(chunked))) == 5
    assert analyze_bag(plain).agree and analyze_bag(chunked).agree
    return Source(plain, chunked, records)


def _mcap(bag: Path) -> Path:
    return next(bag.glob("*.mcap"))


# --- building the cases ------------------------------------------------------------------------


def _cut(bag: Path, out: Path, at: Callable[[Path], int], *, keep_metadata: bool = False) -> Path:
    """A copy of ``bag`` whose file is cut at byte ``at(file)`` (a killed recorder leaves no
    metadata.yaml, unless ``keep_metadata``)."""
    out.mkdir()
    source = _mcap(bag)
    (out / source.name).write_bytes(source.read_bytes()[: at(source)])
    if keep_metadata:
        shutil.copy(bag / "metadata.yaml", out / "metadata.yaml")
    return out


def _copy(bag: Path, out: Path) -> Path:
    shutil.copytree(bag, out)
    return out


def _patch(bag: Path, out: Path, edit: Callable[[bytearray, Path], None]) -> Path:
    """A copy of ``bag`` whose .mcap bytes ``edit(data, original file)`` changed in place."""
    _copy(bag, out)
    target = _mcap(out)
    data = bytearray(target.read_bytes())
    edit(data, _mcap(bag))
    target.write_bytes(bytes(data))
    return out


def _flip(positions: Callable[[Path], list[int]]) -> Callable[[bytearray, Path], None]:
    def edit(data: bytearray, original: Path) -> None:
        for position in positions(original):
            data[position] ^= 0xFF

    return edit


def _payload_middle(which: int) -> Callable[[Path], list[int]]:
    def positions(mcap: Path) -> list[int]:
        _, start, length = chunk_payload(mcap, which)
        return [start + length // 2 + k for k in range(8)]

    return positions


def _crc_field(which: int) -> Callable[[Path], list[int]]:
    return lambda mcap: [chunk_payload(mcap, which)[0]]


def _set_bytes(where: Callable[[Path], int], value: bytes) -> Callable[[bytearray, Path], None]:
    def edit(data: bytearray, original: Path) -> None:
        at = where(original)
        data[at:at + len(value)] = value

    return edit


def _compression_field(which: int) -> Callable[[Path], int]:
    return lambda mcap: chunk_payload(mcap, which)[0] + 8  # after the CRC and the name length


def _size_field(which: int) -> Callable[[Path], int]:
    return lambda mcap: chunk_payload(mcap, which)[0] - 8  # before the CRC


def _end_of(opcode: int, last: bool = True) -> Callable[[Path], int]:
    def at(mcap: Path) -> int:
        ends = [end for _, op, end in layout(mcap) if op == opcode]
        return ends[-1] if last else ends[0]

    return at


def _start_of(opcode: int, which: int = -1) -> Callable[[Path], int]:
    return lambda mcap: [o for o, op, _ in layout(mcap) if op == opcode][which]


def _inside_chunk(which: int) -> Callable[[Path], int]:
    def at(mcap: Path) -> int:
        offset, end = [(o, e) for o, op, e in layout(mcap) if op == CHUNK][which]
        return (offset + end) // 2

    return at


def _serialize(msg: Any) -> bytes:
    from rclpy.serialization import serialize_message

    return serialize_message(msg)


def _info(run: str, **changes: Any) -> messages.RunInfo:
    index = RUNS.index(run)
    info = messages.RunInfo(
        run_id=run, lambda_N=SWEEP.lambdas[index], alpha_deg=SWEEP.alpha_deg,
        time_step_s=SWEEP.time_step_s, end_time_s=SWEEP.end_time_s,
        compare_time_s=SWEEP.compare_time_s, sweep_id=SWEEP.sweep_id, run_index=index,
        run_count=len(RUNS), reference_lambda_N=SWEEP.reference_lambda,
        station_count=SWEEP.stations)
    return dataclasses.replace(info, **changes)


def _state(run: str, t: float, alpha: Any) -> bytes:
    import numpy as np

    zeros = np.zeros(len(alpha))
    return _serialize(messages.state_to_message(run, t, zeros, zeros, np.asarray(alpha),
                                                topics.station_names(len(alpha))))


def _alpha(run: str, i: int) -> Any:
    return SWEEP.history(SWEEP.lambdas[RUNS.index(run)])[1][i]


def _sample(records: list[Rec], run: str, i: int) -> Rec:
    return next(r for r in records if r.run == run and r.index == i)


def _rewrite(edit: Callable[[list[Rec]], list[Rec]], **options: Any):
    def build(src: Source, out: Path) -> Path:
        return write_bag(out, edit(list(src.records)), **options)

    return build


def _drop(keep: Callable[[Rec], bool]) -> Callable[[list[Rec]], list[Rec]]:
    return lambda records: [r for r in records if keep(r)]


def _duplicate_sample(records: list[Rec]) -> list[Rec]:
    twin = _sample(records, "run-00", 5)
    at = records.index(twin)
    return [*records[: at + 1], dataclasses.replace(twin, log_time=twin.log_time + 1),
            *records[at + 1:]]


def _insert_after(run: str, i: int, make: Callable[[Rec], Rec]) -> Callable[[list[Rec]], list[Rec]]:
    def edit(records: list[Rec]) -> list[Rec]:
        anchor = _sample(records, run, i)
        at = records.index(anchor)
        return [*records[: at + 1], make(anchor), *records[at + 1:]]

    return edit


def _replace_sample(run: str, i: int,
                    data: Callable[[], bytes]) -> Callable[[list[Rec]], list[Rec]]:
    def edit(records: list[Rec]) -> list[Rec]:
        return [dataclasses.replace(r, data=data()) if (r.run, r.index) == (run, i) else r
                for r in records]

    return edit


def _samples_first_in_file(records: list[Rec]) -> list[Rec]:
    """Each run's samples written before its run_info (log times unchanged): the order a
    recorder that drains the busy topic first leaves in the file."""
    out: list[Rec] = []
    for record in records:
        if record.topic == topics.STATE:
            info = next(k for k, r in enumerate(out)
                        if r.topic == topics.RUN_INFO and r.run == record.run)
            out.insert(info, record)
        else:
            out.append(record)
    return out


def _samples_logged_first(records: list[Rec]) -> list[Rec]:
    """Each run_info received after its run's first five samples (log time and file order):
    the two topics have no joint order."""
    out = list(records)
    for run in RUNS:
        info = next(r for r in out if r.topic == topics.RUN_INFO and r.run == run)
        fifth = _sample(out, run, 4)
        out.remove(info)
        out.insert(out.index(fifth) + 1, dataclasses.replace(info, log_time=fifth.log_time + 1))
    return out


def _shuffled_samples(records: list[Rec]) -> list[Rec]:
    """Every run's samples recorded in reverse order (file order and log times)."""
    out = list(records)
    for run in RUNS:
        positions = [k for k, r in enumerate(out) if r.run == run and r.topic == topics.STATE]
        rows = [out[k] for k in positions]
        times = [r.log_time for r in rows]
        for k, row, log_time in zip(positions, reversed(rows), times, strict=True):
            out[k] = dataclasses.replace(row, log_time=log_time)
    return out


def _announce_again(changes: dict[str, Any]) -> Callable[[list[Rec]], list[Rec]]:
    def edit(records: list[Rec]) -> list[Rec]:
        last = _sample(records, "run-01", SAMPLES - 1)
        again = Rec(topics.RUN_INFO, _serialize(messages.run_info_to_message(
            _info("run-01", **changes))), last.log_time + 1, "run-01")
        at = records.index(last)
        return [*records[: at + 1], again, *records[at + 1:]]

    return edit


def _drop_last_status(records: list[Rec]) -> list[Rec]:
    last = max(k for k, r in enumerate(records) if r.topic == topics.STATUS)
    return records[:last] + records[last + 1:]


def _metadata(edit: Callable[[dict[str, Any]], Any]) -> Callable[[Source, Path], Path]:
    def build(src: Source, out: Path) -> Path:
        _copy(src.plain, out)
        document = yaml.safe_load((out / "metadata.yaml").read_text(encoding="utf-8"))
        info = document["rosbag2_bagfile_information"]
        replaced = edit(info)
        text = yaml.safe_dump(document if replaced is None else replaced, sort_keys=False)
        (out / "metadata.yaml").write_text(text, encoding="utf-8")
        return out

    return build


def _metadata_bytes(raw: bytes) -> Callable[[Source, Path], Path]:
    def build(src: Source, out: Path) -> Path:
        _copy(src.plain, out)
        (out / "metadata.yaml").write_bytes(raw)
        return out

    return build


def _set(key: str, value: Any) -> Callable[[dict[str, Any]], None]:
    return lambda info: info.__setitem__(key, value)


def _state_type_in_metadata(info: dict[str, Any]) -> None:
    for entry in info["topics_with_message_count"]:
        if entry["topic_metadata"]["name"] == topics.STATE:
            entry["topic_metadata"]["type"] = "std_msgs/msg/String"


def _listing_directory(src: Source, out: Path) -> Path:
    _copy(src.plain, out)
    (out / "sub").mkdir()
    document = yaml.safe_load((out / "metadata.yaml").read_text(encoding="utf-8"))
    document["rosbag2_bagfile_information"]["relative_file_paths"] = ["sub"]
    (out / "metadata.yaml").write_text(yaml.safe_dump(document), encoding="utf-8")
    return out


def _listing_outside(src: Source, out: Path) -> Path:
    _copy(src.plain, out)
    outside = f"../{src.plain.name}/{_mcap(src.plain).name}"  # a real bag file, outside
    document = yaml.safe_load((out / "metadata.yaml").read_text(encoding="utf-8"))
    document["rosbag2_bagfile_information"]["relative_file_paths"] = [outside]
    (out / "metadata.yaml").write_text(yaml.safe_dump(document), encoding="utf-8")
    return out


def _zero_bytes(src: Source, out: Path) -> Path:
    out.mkdir()
    (out / "zero_0.mcap").write_bytes(b"")
    return out


def _unrelated_files(src: Source, out: Path) -> Path:
    out.mkdir()
    (out / "notes.txt").write_text("not a bag\n", encoding="utf-8")
    (out / "plot.png").write_bytes(b"\x89PNG\r\n\x1a\n")
    return out


def _fifo_bag(src: Source, out: Path) -> Path:
    os.mkfifo(out)
    return out


def _fifo_in_directory(src: Source, out: Path) -> Path:
    out.mkdir()
    os.mkfifo(out / "x_0.mcap")
    return out


def _fifo_metadata(src: Source, out: Path) -> Path:
    _copy(src.plain, out)
    (out / "metadata.yaml").unlink()
    os.mkfifo(out / "metadata.yaml")
    return out


def _directory_named_mcap(src: Source, out: Path) -> Path:
    out.mkdir()
    (out / "x_0.mcap").mkdir()
    return out


def _not_ros2_profile(src: Source, out: Path) -> Path:
    from mcap.writer import Writer

    out.mkdir()
    with (out / "other_0.mcap").open("wb") as stream:
        writer = Writer(stream)
        writer.start(profile="", library="test")
        writer.finish()
    return out


def _json_encoded_state(src: Source, out: Path) -> Path:
    """A bag whose STATE channel says its messages are JSON (schema name still JointState)."""
    from mcap.writer import Writer

    from launchdiv_ros.interfaces.msgdefs import message_definition

    out.mkdir()
    with (out / "json_0.mcap").open("wb") as stream:
        writer = Writer(stream)
        writer.start(profile="ros2", library="test")
        ids = {}
        for topic in (topics.RUN_INFO, topics.STATE, topics.STATUS):
            kind = topics.TOPIC_TYPES[topic]
            schema = writer.register_schema(kind, "ros2msg",
                                            message_definition(kind).encode("utf-8"))
            ids[topic] = writer.register_channel(
                topic, "json" if topic == topics.STATE else "cdr", schema)
        for record in src.records:
            if record.topic in ids:
                data = b'{"a": 1}' if record.topic == topics.STATE else record.data
                writer.add_message(ids[record.topic], record.log_time, data, record.log_time)
        writer.finish()
    return out


def _stale_with_hole(src: Source, out: Path) -> Path:
    """run-03 stale after 10 ms (as a monitor that timed out records it), and i = 4 lost too."""
    stale = write_synthetic_sweep(out.with_name(out.name + "_src"), SWEEP,
                                  drop_after_s={"run-03": 0.010})
    records = [r for r in _records(stale) if (r.run, r.index) != ("run-03", 4)]
    return write_bag(out, records)


def _stale_tail(src: Source, out: Path) -> Path:
    return write_synthetic_sweep(out, SWEEP, drop_after_s={"run-03": 0.010})


# --- the expected outcomes ---------------------------------------------------------------------


@dataclass(frozen=True)
class Agree:
    complete: bool = True
    note: str = ""  # a note the report must carry (a torn tail, no metadata.yaml)


@dataclass(frozen=True)
class Disagree:
    runs: dict[str, str]  # failing run -> text its reason must contain
    sweep: str = ""  # text the failing sweep's reason must contain ("" when the sweep agrees)
    missing: dict[str, list[int]] = dataclasses.field(default_factory=dict)
    note: str = ""  # a note the report must carry


@dataclass(frozen=True)
class Error:
    match: str  # regex the one-line BagError must match


LZ4_CORRUPTION = (r"_0\.mcap': chunk at byte \d+: (CRC mismatch|lz4 payload does not decompress"
                  r"|lz4 payload holds \d+ bytes, the chunk header says \d+)")

CASES: dict[str, tuple[Callable[[Source, Path], Path], Agree | Disagree | Error]] = {
    # -- cut short: a killed recorder, a copy interrupted (no metadata.yaml unless said) --
    "cut_30_bytes": (lambda s, o: _cut(s.plain, o, lambda m: m.stat().st_size - 30),
                     Agree(False, "no usable summary")),
    "cut_100_bytes": (lambda s, o: _cut(s.plain, o, lambda m: m.stat().st_size - 100),
                      Agree(False, "no usable summary")),
    "cut_30_bytes_metadata_kept": (
        lambda s, o: _cut(s.chunked, o, lambda m: m.stat().st_size - 30, keep_metadata=True),
        Agree(False, "no usable summary")),
    "cut_at_footer": (lambda s, o: _cut(s.chunked, o, _start_of(FOOTER)),
                      Agree(False, "no usable summary")),
    "cut_at_summary": (lambda s, o: _cut(s.chunked, o, _end_of(DATA_END)),
                       Agree(False, "no usable summary")),
    "cut_before_data_end": (lambda s, o: _cut(s.chunked, o, _start_of(DATA_END)),
                            Agree(False, "ends after a complete record")),
    "cut_at_last_chunk_boundary": (lambda s, o: _cut(s.chunked, o, _end_of(CHUNK)),
                                   Agree(False, "ends after a complete record")),
    "cut_inside_last_chunk": (
        lambda s, o: _cut(s.chunked, o, _inside_chunk(-1)),
        Disagree({"run-03": "missing i = 15–18"}, missing={"run-03": [15, 16, 17, 18]})),
    "cut_inside_middle_chunk": (
        lambda s, o: _cut(s.chunked, o, _inside_chunk(2)),
        Disagree({"run-01": "missing i = 17–18"}, sweep="run_index 2–3 never announced",
                 missing={"run-01": [17, 18]})),
    "cut_at_middle_chunk_boundary": (
        lambda s, o: _cut(s.chunked, o, _start_of(CHUNK, 2)),
        Disagree({"run-01": "missing i = 17–18"}, sweep="holds 2 of its 4 runs")),
    "cut_before_first_run_info": (
        lambda s, o: _cut(write_bag(o.with_name(o.name + "_full"), s.records, flush_after=(1,),
                                    flush_every=20), o, _inside_chunk(1)),
        Disagree({}, note="ends before its first complete /launchdiv/response/run_info")),
    "cut_after_header": (lambda s, o: _cut(s.chunked, o, lambda m: layout(m)[0][2]),
                         Error("holds no run")),
    "cut_inside_magic": (lambda s, o: _cut(s.plain, o, lambda m: 5),
                         Error(r"_0\.mcap': not a readable MCAP file \(no MCAP magic")),
    "zero_byte_file": (_zero_bytes, Error(r"zero_0\.mcap': is an empty file \(0 bytes\)")),
    # -- corrupted bytes --
    # A flipped byte in an lz4 block is caught by whichever check it breaks first: the block
    # no longer decodes, it decodes to another length than the chunk header's, or the CRC.
    "lz4_payload_flipped": (
        lambda s, o: _patch(s.chunked, o, _flip(_payload_middle(2))),
        Error(LZ4_CORRUPTION)),
    "lz4_payload_flipped_no_summary": (
        lambda s, o: _cut(_patch(s.chunked, o.with_name(o.name + "_full"),
                                 _flip(_payload_middle(1))), o, _end_of(CHUNK)),
        Error(LZ4_CORRUPTION)),
    "zstd_payload_flipped": (
        lambda s, o: _patch(write_bag(o.with_name(o.name + "_zstd"), s.records, flush_every=20,
                                      compression="zstd"), o, _flip(_payload_middle(1))),
        Error(r"chunk at byte \d+: (CRC mismatch|zstd payload does not decompress)")),
    "chunk_crc_mismatch": (lambda s, o: _patch(s.chunked, o, _flip(_crc_field(3))),
                           Error(r"chunk at byte \d+: CRC mismatch")),
    "chunk_compression_unknown": (
        lambda s, o: _patch(s.chunked, o, _set_bytes(_compression_field(1), b"lz5")),
        Error(r"chunk at byte \d+: chunk compression 'lz5' is not one of")),
    "chunk_size_forged_huge": (
        lambda s, o: _patch(s.chunked, o, _set_bytes(_size_field(1),
                                                     struct.pack("<Q", 1 << 62))),
        Error(r"chunk at byte \d+: chunk claims 4611686018427387904 uncompressed bytes")),
    "chunk_size_forged_small": (
        lambda s, o: _patch(s.chunked, o, _set_bytes(_size_field(1), struct.pack("<Q", 100))),
        Error(r"chunk at byte \d+: lz4 payload holds 101 bytes, the chunk header says 100")),
    "summary_corrupted": (
        lambda s, o: _patch(s.chunked, o, _flip(lambda m: [_start_of(0x08)(m) + 20])),
        Agree(False, "summary CRC mismatch")),
    "footer_magic_corrupted": (
        lambda s, o: _patch(s.chunked, o, _flip(lambda m: [m.stat().st_size - 1])),
        Agree(False, "no usable summary")),
    # -- messages dropped, duplicated, reordered, rewritten --
    "missing_t0_sample": (
        _rewrite(_drop(lambda r: (r.run, r.index) != ("run-01", 0))),
        Disagree({"run-01": "missing i = 0 (1 of 19 samples"}, missing={"run-01": [0]})),
    "missing_14_of_19_samples": (
        _rewrite(_drop(lambda r: not (r.run == "run-02" and 1 <= r.index <= 14))),
        Disagree({"run-02": "missing i = 1–14 (14 of 19 samples"},
                 missing={"run-02": list(range(1, 15))})),
    "duplicated_sample": (_rewrite(_duplicate_sample),
                          Disagree({"run-00": "duplicated i = 5"})),
    "sample_beyond_end_time": (
        _rewrite(_insert_after("run-02", 18, lambda r: Rec(
            topics.STATE, _state("run-02", 0.019, _alpha("run-02", 18)), r.log_time + 1,
            "run-02", 19))),
        Disagree({"run-02": "extra i = 19"})),
    "sample_off_the_grid": (
        _rewrite(_insert_after("run-00", 10, lambda r: Rec(
            topics.STATE, _state("run-00", 0.0105, _alpha("run-00", 10)), r.log_time + 1,
            "run-00", 10))),
        Disagree({"run-00": "1 off the step grid (t = 0.0105"})),
    "sample_not_finite": (
        _rewrite(_replace_sample("run-01", 7, lambda: _state("run-01", 0.007, [math.nan] * 5))),
        Disagree({"run-01": "missing i = 7"}, missing={"run-01": [7]})),
    "sample_wrong_station_count": (
        _rewrite(_replace_sample("run-03", 3, lambda: _state("run-03", 0.003, [0.1] * 4))),
        Disagree({"run-03": "1 malformed samples skipped"})),
    "samples_before_run_info_in_file": (_rewrite(_samples_first_in_file), Agree()),
    "samples_logged_before_run_info": (_rewrite(_samples_logged_first), Agree()),
    "samples_in_reverse_order": (_rewrite(_shuffled_samples), Agree()),
    "reordered_and_cut_short": (
        lambda s, o: _cut(write_bag(o.with_name(o.name + "_full"),
                                    _samples_logged_first(s.records), flush_every=20),
                          o, lambda m: m.stat().st_size - 30),
        Agree(False, "no usable summary")),
    "run_info_dropped": (
        _rewrite(_drop(lambda r: not (r.topic == topics.RUN_INFO and r.run == "run-01"))),
        Disagree({"run-01": "never announced"}, sweep="run_index 1 never announced")),
    "run_info_duplicated": (_rewrite(_announce_again({})), Agree()),
    "run_info_contradicted": (
        _rewrite(_announce_again({"lambda_N": 8500.0})),
        Disagree({"run-01": "announced twice on RUN_INFO with different parameters"})),
    "final_status_dropped": (_rewrite(_drop_last_status),
                             Disagree({"run-03": "monitor recorded no verdict"})),
    "last_run_dropped": (
        _rewrite(lambda rs: _drop_last_status([r for r in rs if r.run != "run-03"])),
        Disagree({}, sweep="holds 3 of its 4 runs (run_index 3 never announced)")),
    "stale_run_missing_tail": (_stale_tail, Agree()),
    "zstd_chunks": (_rewrite(lambda rs: rs, flush_every=20, compression="zstd"), Agree()),
    "uncompressed_chunks": (_rewrite(lambda rs: rs, flush_every=20, compression="none"),
                            Agree()),
    "stale_run_with_a_hole": (_stale_with_hole,
                              Disagree({"run-03": "missing i = 4, 11–18"})),
    # -- wrong types, schemas that do not parse, messages that do not decode --
    "state_recorded_as_string": (
        _rewrite(lambda rs: rs, types={topics.STATE: "std_msgs/msg/String"}),
        Error(r"topic '/launchdiv/response/state' recorded as std_msgs/msg/String, expected "
              r"sensor_msgs/msg/JointState")),
    "status_recorded_as_status": (
        _rewrite(lambda rs: rs, types={topics.STATUS: topics.DIAGNOSTIC_STATUS}),
        Error(r"topic '/launchdiv/divergence/status' recorded as diagnostic_msgs/msg/"
              r"DiagnosticStatus, expected diagnostic_msgs/msg/DiagnosticArray")),
    "schema_does_not_parse": (
        _rewrite(lambda rs: rs, definitions={topics.STATE: "this is !! not a .msg {{"}),
        Error(r"topic '/launchdiv/response/state': schema sensor_msgs/msg/JointState does not "
              r"parse")),
    "message_does_not_decode": (
        _rewrite(_replace_sample("run-00", 2, lambda: b"\x00\x01\x00\x00\x07")),
        Error(r"topic '/launchdiv/response/state': message at \d+ ns does not decode as "
              r"sensor_msgs/msg/JointState")),
    "json_encoded_state": (_json_encoded_state, Error(r"encoding 'json' .* cannot be decoded")),
    "not_ros2_profile": (_not_ros2_profile, Error(r"MCAP profile '', expected 'ros2'")),
    # -- metadata.yaml --
    "metadata_deleted": (lambda s, o: (_copy(s.plain, o) / "metadata.yaml").unlink() or o,
                         Agree(False, "no metadata.yaml")),
    "metadata_not_utf8": (_metadata_bytes(b"\xff\xfe\x00garbage\x80\x81"),
                          Error(r"metadata\.yaml': is not UTF-8 text \(byte 0xff at offset 0\)")),
    "metadata_not_yaml": (_metadata_bytes(b"rosbag2_bagfile_information: [unclosed\n"),
                          Error(r"metadata\.yaml': not a rosbag2 metadata\.yaml")),
    "metadata_a_list": (_metadata(lambda info: [1, 2, 3]),
                        Error(r"metadata\.yaml': not a rosbag2 metadata\.yaml \(a list")),
    "metadata_a_scalar": (_metadata_bytes(b"just a sentence\n"),
                          Error(r"metadata\.yaml': not a rosbag2 metadata\.yaml \(a str")),
    "metadata_empty": (_metadata_bytes(b""),
                       Error(r"metadata\.yaml': not a rosbag2 metadata\.yaml \(a NoneType")),
    "metadata_keys_not_strings": (_metadata(lambda info: {1: info, 2.5: None}),
                                  Error(r"not a rosbag2 metadata\.yaml \(a mapping without")),
    "metadata_file_path_nul": (_metadata(_set("relative_file_paths", ["a\x00.mcap"])),
                               Error(r"each entry must be a file name")),
    "metadata_info_a_list": (_metadata(lambda info: {"rosbag2_bagfile_information": [info]}),
                             Error(r"rosbag2_bagfile_information is not a mapping")),
    "metadata_file_paths_a_mapping": (
        _metadata(_set("relative_file_paths", {"a": 1})),
        Error(r"relative_file_paths = \{'a': 1\}: must be a non-empty list")),
    "metadata_file_path_an_integer": (
        _metadata(_set("relative_file_paths", [7])),
        Error(r"relative_file_paths = 7: each entry must be a file name")),
    "metadata_file_path_outside": (
        _listing_outside, Error(r"relative_file_paths = '\.\./.*': must name a file inside")),
    "metadata_file_path_absolute": (
        _metadata(_set("relative_file_paths", ["/etc/hostname"])),
        Error(r"relative_file_paths = '/etc/hostname': must name a file inside")),
    "metadata_file_path_a_directory": (
        _listing_directory, Error(r"listed file 'sub' is a directory, not an MCAP file")),
    "metadata_file_path_missing": (
        _metadata(_set("relative_file_paths", ["gone_0.mcap"])),
        Error(r"listed file 'gone_0.mcap' is missing")),
    "metadata_topic_entries_integers": (
        _metadata(_set("topics_with_message_count", [1, 2])),
        Error(r"topics_with_message_count = 1: each entry must hold topic_metadata")),
    "metadata_count_a_string": (_metadata(_set("message_count", "many")),
                                Error(r"message_count = 'many': must be an integer")),
    "metadata_sqlite_storage": (_metadata(_set("storage_identifier", "sqlite3")),
                                Error(r"storage_identifier = 'sqlite3': only 'mcap'")),
    "metadata_type_differs_from_schema": (
        _metadata(_state_type_in_metadata),
        Error(r"topic '/launchdiv/response/state': metadata\.yaml says std_msgs/msg/String, the "
              r"file's schema says sensor_msgs/msg/JointState")),
    # -- not a bag at all --
    "unrelated_files": (_unrelated_files, Error(r"no metadata\.yaml and no \.mcap file")),
    "fifo_as_bag": (_fifo_bag, Error(r"is not a bag directory or an MCAP file \(a FIFO")),
    "fifo_as_mcap": (_fifo_in_directory, Error(r"file 'x_0\.mcap' is not a regular file")),
    "fifo_as_metadata": (_fifo_metadata, Error(r"metadata\.yaml': is not a regular file")),
    "directory_named_mcap": (_directory_named_mcap,
                             Error(r"file 'x_0\.mcap' is a directory, not an MCAP file")),
}


def _within(seconds: float, call: Callable[[], Any]) -> Any:
    """``call()`` in a daemon thread: a reader blocked on a FIFO fails the test, not the run."""
    result: dict[str, Any] = {}

    def target() -> None:
        try:
            result["value"] = call()
        except BaseException as err:  # handed back to the test
            result["error"] = err

    thread = threading.Thread(target=target, daemon=True)
    thread.start()
    thread.join(seconds)
    assert not thread.is_alive(), f"still running after {seconds} s (a hang)"
    if "error" in result:
        raise result["error"]
    return result["value"]


def _failing(report: AnalysisReport) -> dict[str, str]:
    return {r.run_id: r.reason for r in report.runs if not r.agree}


@pytest.mark.parametrize("name", list(CASES))
def test_hostile_bag(name: str, source: Source, tmp_path: Path, capsys) -> None:
    build, expected = CASES[name]
    started = time.monotonic()
    bag = build(source, tmp_path / name)
    if isinstance(expected, Error):
        with pytest.raises(BagError) as caught:
            _within(CASE_SECONDS, lambda: analyze_bag(bag))
        text = str(caught.value)
        assert "\n" not in text and text.startswith(f"bag = '{bag}"), text
        assert re.search(expected.match, text), text
        assert _within(CASE_SECONDS, lambda: cli_main(["analyze", str(bag)])) == 2
        captured = capsys.readouterr()
        assert captured.out == ""
        lines = captured.err.splitlines()
        assert lines == [f"launchdiv: bag error: {text}"], captured.err
    else:
        report = _within(CASE_SECONDS, lambda: analyze_bag(bag))
        document = report.to_dict()
        json.dumps(document)  # JSON-ready
        if isinstance(expected, Agree):
            assert report.agree, _failing(report)
            assert report.complete_bag is expected.complete
            assert all(r.grid_ok for r in report.runs)
            assert not expected.note or any(expected.note in n for n in report.notes), \
                report.notes
            code = 0
        else:
            assert not report.agree
            failing = _failing(report)
            assert set(failing) == set(expected.runs), failing
            for run_id, text in expected.runs.items():
                assert text in failing[run_id], failing[run_id]
            for run_id, indices in expected.missing.items():
                (entry,) = [r for r in document["runs"] if r["run_id"] == run_id]
                assert entry["missing_indices"] == indices
                assert entry["missing_count"] == len(indices) and entry["grid_ok"] is False
            assert not expected.note or any(expected.note in n for n in report.notes), \
                report.notes
            sweeps = [s.reason for s in report.sweeps if not s.agree]
            if expected.sweep:
                assert len(sweeps) == 1 and expected.sweep in sweeps[0], sweeps
            else:
                assert sweeps == []
            code = 1
        assert _within(CASE_SECONDS, lambda: cli_main(["analyze", str(bag)])) == code
        out = capsys.readouterr().out
        assert out.splitlines()[-1].split(":")[0] == ("AGREE" if code == 0 else "DISAGREE")
        for run_id in getattr(expected, "runs", {}):
            assert any(run_id in line and "NO: " in line for line in out.splitlines()), out
    assert time.monotonic() - started < CASE_SECONDS, f"{name} took too long"


def test_the_corpus_is_large_enough() -> None:
    kinds = [type(expected) for _, expected in CASES.values()]
    assert len(CASES) >= 30
    assert {Agree, Disagree, Error} <= set(kinds)


def test_json_names_the_missing_indices(source: Source, tmp_path: Path, capsys) -> None:
    bag = CASES["missing_14_of_19_samples"][0](source, tmp_path / "gaps")
    assert cli_main(["analyze", str(bag), "--json"]) == 1
    document = json.loads(capsys.readouterr().out)
    run = next(r for r in document["runs"] if r["run_id"] == "run-02")
    assert run["agree"] is False and run["grid_ok"] is False
    assert run["missing_indices"] == list(range(1, 15)) and run["missing_count"] == 14
    assert run["expected_samples"] == SAMPLES and run["samples"] == SAMPLES - 14
    assert run["extra_indices"] == [] and run["duplicate_indices"] == []
    # the monitor's verdict matches the history that is left: only the grid check catches it
    assert run["recomputed"]["state"] == run["recorded_state"]
    assert all(r["grid_ok"] for r in document["runs"] if r["run_id"] != "run-02")
    assert document["sweeps"][0]["run_count"] == len(RUNS)
    assert document["sweeps"][0]["missing_run_indices"] == []


def test_reader_yields_a_summaryless_file_in_log_time_order(source: Source,
                                                             tmp_path: Path) -> None:
    # samples written before their run_info, chunks of 20: file order is not log-time order
    # and the chunks' time spans overlap
    records = _samples_first_in_file(source.records)
    assert [r.log_time for r in records] != sorted(r.log_time for r in records)
    full = write_bag(tmp_path / "full", records, flush_every=20)
    cut = _cut(full, tmp_path / "cut", lambda m: m.stat().st_size - 30)
    reader = BagReader(cut)
    assert not reader.complete
    times = [m.log_time_ns for m in reader.messages()]
    assert times == sorted(r.log_time for r in records)
    # the same messages as the indexed file, in the same order
    indexed = BagReader(full)
    assert indexed.complete
    assert [m.data for m in reader.messages()] == [m.data for m in indexed.messages()]
    assert [m.data for m in reader.messages([topics.RUN_INFO])] == \
        [r.data for r in source.records if r.topic == topics.RUN_INFO]
    report = analyze_bag(cut)
    assert report.agree and not report.complete_bag


REPORT_CASES = {
    # case -> figure -> the reason its "Not drawn" line must give (figures not listed are drawn)
    "samples_logged_before_run_info": {},
    "sample_wrong_station_count": {},
    "cut_inside_last_chunk": {},
    "state_recorded_as_string": {
        "fig6a_lambda_study.png": "the bag records /launchdiv/response/state as "
                                  "std_msgs/msg/String, not sensor_msgs/msg/JointState"},
    "cut_before_first_run_info": {
        "fig6a_lambda_study.png": "the bag holds no /launchdiv/response/run_info message",
        "fig6b_divergence.png": "the bag holds no /launchdiv/response/run_info message"},
}
# what the synthetic sweep never holds, whatever was done to it
NEVER_IN_THE_SWEEP = {
    "fig1_structure.png": "the bag holds no /launchdiv/vehicle/structure message",
    "fig2_modes.png": "the bag holds no /launchdiv/structure/frequencies message; the bag holds "
                      "no /launchdiv/structure/modes message",
    "fig3_mesh_cp.png": "the bag holds no /launchdiv/viz/surface message",
    "fig4_loads.png": "the /launchdiv/aero/loads message does not parse",
    "fig5_alpha_study.png": "the bag holds no α study",
}


@pytest.mark.parametrize("name", list(REPORT_CASES))
def test_report_of_a_hostile_bag_says_why_each_figure_is_missing(name: str, source: Source,
                                                                 tmp_path: Path) -> None:
    from launchdiv_ros import report
    bag = CASES[name][0](source, tmp_path / name)
    started = time.monotonic()
    files = _within(30.0, lambda: report.write_bag_report(bag, tmp_path / "report", workers=1))
    expected = {**NEVER_IN_THE_SWEEP, **REPORT_CASES[name]}
    assert set(files.missing) == set(expected)
    assert set(files.figures) == {n for n, _ in report.FIGURES} - set(expected)
    text = files.markdown.read_text(encoding="utf-8")
    lines = text.splitlines()
    for figure, caption in report.FIGURES:
        # every figure has its heading, then its image or the reason it is not drawn
        at = lines.index(f"### {caption}")
        body = lines[at + 2]
        if figure in expected:
            assert body.startswith("Not drawn: " + expected[figure]), body
            assert expected[figure] in files.missing[figure]
        else:
            assert body == f"![{caption}]({figure})"
    assert time.monotonic() - started < 20.0
