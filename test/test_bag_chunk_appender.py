"""The bag writer's direct chunk appender writes the bytes mcap's own add_message would."""

from __future__ import annotations

import random
from pathlib import Path

import pytest
from mcap.reader import make_reader

from launchdiv_ros.bag import BagWriter

STATE = "/launchdiv/response/state"
INFO = "/launchdiv/response/run_info"


def _messages(count: int) -> list[tuple[str, bytes, int, int | None, int]]:
    rng = random.Random(7)
    t = 1_700_000_000_000_000_000
    out = []
    for i in range(count):
        t += rng.randint(-2000, 90_000)  # some log times go backwards (receive order)
        data = rng.randbytes(rng.randint(0, 3000))
        out.append((INFO if i % 9 == 0 else STATE, data, t, t - 7 if i % 2 else None,
                    (i * 977) + (1 << 33 if i % 5 == 0 else 0)))  # sequence wraps to 32 bits
    return out


def _write(out: Path, fast: bool, messages: list,
           compression: str = "lz4") -> tuple[bytes, str]:
    writer = BagWriter(out, "bag", chunk_size=64 * 1024, flush_period_s=1.0,
                       compression=compression)
    assert (writer._appender is not None) is True  # mcap 1.x: the fast path is in use
    if not fast:
        writer._appender = None
    writer.add_topic(STATE, "sensor_msgs/msg/JointState")
    writer.add_topic(INFO, "diagnostic_msgs/msg/DiagnosticStatus")
    for k, message in enumerate(messages):
        writer.write(*message)
        if k == len(messages) // 3:
            writer.flush()  # a chunk ended early, as the flush timer does
    writer.close()
    return writer.mcap_path.read_bytes(), writer.metadata_path.read_text()


def test_appender_output_is_byte_identical_to_add_message(tmp_path: Path) -> None:
    messages = _messages(1500)
    fast = _write(tmp_path / "fast", True, messages)
    slow = _write(tmp_path / "slow", False, messages)
    assert fast[0] == slow[0]
    assert fast[1] == slow[1]
    with open(tmp_path / "fast" / "bag_0.mcap", "rb") as f:
        reader = make_reader(f)
        read = [(c.topic, m.data, m.log_time, m.sequence) for _, c, m in reader.iter_messages(
            log_time_order=False)]
        summary = reader.get_summary()
    assert read == [(t, d, lt, s & 0xFFFFFFFF) for t, d, lt, _, s in messages]
    assert summary is not None and len(summary.chunk_indexes) > 2
    assert summary.statistics.message_start_time == min(m[2] for m in messages)
    assert summary.statistics.message_end_time == max(m[2] for m in messages)


def _chunks(path: Path) -> list:
    from mcap.records import Chunk
    from mcap.stream_reader import StreamReader

    with open(path, "rb") as f:
        return [r for r in StreamReader(f, emit_chunks=True).records if isinstance(r, Chunk)]


@pytest.mark.parametrize("compression", ["lz4", "zstd"])
def test_compressed_chunks_hold_the_appended_records(tmp_path: Path, compression: str) -> None:
    """Both codecs: every chunk decompresses to its stated size, and mcap's reader gives back
    every message, in order, from the appended records."""
    import lz4.frame
    import zstandard

    messages = _messages(600)
    _write(tmp_path / "bag", True, messages, compression=compression)
    chunks = _chunks(tmp_path / "bag" / "bag_0.mcap")
    assert chunks and all(c.compression == compression for c in chunks)
    for chunk in chunks:
        raw = (lz4.frame.decompress(chunk.data) if compression == "lz4"
               else zstandard.ZstdDecompressor().decompress(chunk.data))
        assert len(raw) == chunk.uncompressed_size
    with open(tmp_path / "bag" / "bag_0.mcap", "rb") as f:
        read = [m.data for _, _, m in make_reader(f).iter_messages(log_time_order=False)]
    assert read == [data for _, data, _, _, _ in messages]
