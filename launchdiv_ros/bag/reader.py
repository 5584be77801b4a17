"""Read a rosbag2 MCAP bag offline: no ROS runtime, decoding with mcap-ros2-support.

Accepts a bag directory (``metadata.yaml`` + ``*.mcap``), a directory left without
``metadata.yaml`` by a killed recorder, or a single ``.mcap`` file. A file with a summary is read
through its index; a file without one (the recorder was killed) is scanned record by record up to
the last complete chunk, and :attr:`BagReader.complete` is False. Anything unreadable raises
:class:`~launchdiv_ros.core.errors.BagError` naming the path and the reason.
"""

from __future__ import annotations

import os
import struct
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml
from mcap.exceptions import McapError
from mcap.reader import SeekingReader
from mcap.records import Channel, Footer, Message, Schema
from mcap.stream_reader import CRCValidationError, StreamReader
from mcap_ros2.decoder import DecoderFactory

from launchdiv_ros.bag.qos import QosProfile, parse_profiles
from launchdiv_ros.core.errors import BagError

# What a torn tail of an MCAP file can raise while being parsed.
_TORN = (McapError, CRCValidationError, struct.error, ValueError, EOFError, OSError, KeyError)


@dataclass(frozen=True)
class TopicInfo:
    """A recorded topic: name, type ``pkg/msg/Type``, offered QoS, RIHS01 hash, message count."""

    name: str
    type: str
    serialization_format: str
    offered_qos: tuple[QosProfile, ...]
    type_hash: str
    message_count: int

    @property
    def latched(self) -> bool:
        """True when every publisher offered transient local durability."""
        return bool(self.offered_qos) and all(p.latched for p in self.offered_qos)


@dataclass(frozen=True)
class BagMessage:
    """One recorded message. Times in ns since the Unix epoch; ``message`` when decoded."""

    topic: str
    type: str
    log_time_ns: int
    publish_time_ns: int
    data: bytes
    message: Any = None


@dataclass
class _File:
    path: Path
    schemas: dict[int, Schema]
    channels: dict[int, Channel]
    counts: dict[int, int]
    indexed: bool


def _open_mcap(path: Path) -> _File:
    try:
        with path.open("rb") as stream:
            reader = SeekingReader(stream)
            header = reader.get_header()
            if header.profile != "ros2":
                raise BagError(f"bag = '{path}': MCAP profile {header.profile!r}, expected 'ros2'")
            try:
                summary = reader.get_summary()
            except _TORN:
                summary = None
            if summary is not None and summary.statistics is not None:
                counts = dict(summary.statistics.channel_message_counts)
                return _File(path, dict(summary.schemas), dict(summary.channels), counts, True)
    except BagError:
        raise
    except _TORN as err:
        reason = str(err) or type(err).__name__
        raise BagError(f"bag = '{path}': not a readable MCAP file ({reason})") from None
    # No summary: a recorder killed mid-run. Scan what was flushed.
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    counts: dict[int, int] = {}
    for record in _scan(path):
        if isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel):
            channels[record.id] = record
        elif isinstance(record, Message):
            counts[record.channel_id] = counts.get(record.channel_id, 0) + 1
    return _File(path, schemas, channels, counts, False)


def _scan(path: Path) -> Iterator[Any]:
    """Every record (chunks opened) up to the first torn one."""
    with path.open("rb") as stream:
        records = StreamReader(stream, skip_magic=False, validate_crcs=True).records
        while True:
            try:
                record = next(records)
            except StopIteration:
                return
            except _TORN:
                return  # the tail after the last flush
            yield record
            if isinstance(record, Footer):
                return


class BagReader:
    """An offline reader of a rosbag2 MCAP bag (directory or ``.mcap`` file).

    Attributes:
        path: what was given. files: the MCAP files read, in order.
        metadata: the parsed ``rosbag2_bagfile_information`` or None when absent.
        complete: True when metadata.yaml exists and every file has its summary (closed cleanly).
        topics: name -> :class:`TopicInfo`.
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        if not self.path.exists():
            raise BagError(f"bag = '{self.path}': does not exist")
        self.metadata: dict[str, Any] | None = None
        if self.path.is_dir():
            meta_path = self.path / "metadata.yaml"
            if meta_path.is_file():
                self.metadata = self._load_metadata(meta_path)
                names = self.metadata.get("relative_file_paths") or []
                files = [self.path / str(name) for name in names]
            else:
                files = sorted(self.path.glob("*.mcap"))
            if not files:
                raise BagError(f"bag = '{self.path}': no .mcap file in the directory")
        else:
            files = [self.path]
        for file in files:
            if not file.is_file():
                raise BagError(f"bag = '{self.path}': listed file '{file.name}' is missing")
        if self.metadata is not None and self.metadata.get("storage_identifier") != "mcap":
            raise BagError(
                f"storage_identifier = {self.metadata.get('storage_identifier')!r}: "
                "only 'mcap' bags are read"
            )
        self.files = files
        self._files = [_open_mcap(file) for file in files]
        self.complete = self.metadata is not None and all(f.indexed for f in self._files)
        self.topics = self._topics()

    @staticmethod
    def _load_metadata(path: Path) -> dict[str, Any]:
        try:
            document = yaml.safe_load(path.read_text(encoding="utf-8"))
            info = document["rosbag2_bagfile_information"]
        except (OSError, yaml.YAMLError, KeyError, TypeError) as err:
            message = str(err).splitlines()[0] if str(err) else type(err).__name__
            raise BagError(f"bag = '{path}': not a rosbag2 metadata.yaml ({message})") from None
        if not isinstance(info, dict):
            raise BagError(f"bag = '{path}': rosbag2_bagfile_information is not a mapping")
        return info

    def _topics(self) -> dict[str, TopicInfo]:
        from_metadata: dict[str, dict[str, Any]] = {}
        if self.metadata is not None:
            for entry in self.metadata.get("topics_with_message_count") or []:
                meta = entry.get("topic_metadata", {})
                from_metadata[meta.get("name", "")] = {**meta, "count": entry.get("message_count")}
        topics: dict[str, TopicInfo] = {}
        for file in self._files:
            for channel_id, channel in file.channels.items():
                schema = file.schemas.get(channel.schema_id)
                meta = from_metadata.get(channel.topic, {})
                count = file.counts.get(channel_id, 0)
                previous = topics.get(channel.topic)
                if previous is not None:
                    count += previous.message_count
                qos_source = meta.get("offered_qos_profiles") or channel.metadata.get(
                    "offered_qos_profiles"
                )
                topics[channel.topic] = TopicInfo(
                    name=channel.topic,
                    type=meta.get("type") or (schema.name if schema else ""),
                    serialization_format=channel.message_encoding,
                    offered_qos=parse_profiles(qos_source),
                    type_hash=meta.get("type_description_hash")
                    or channel.metadata.get("topic_type_hash", ""),
                    message_count=count,
                )
        return topics

    @property
    def message_count(self) -> int:
        """Messages in the bag (all topics)."""
        return sum(topic.message_count for topic in self.topics.values())

    @property
    def start_time_ns(self) -> int | None:
        """Log time of the first message (ns), from metadata.yaml when present."""
        if self.metadata is not None:
            return int(self.metadata["starting_time"]["nanoseconds_since_epoch"])
        first = next(self.messages(), None)
        return first.log_time_ns if first else None

    def messages(
        self, topics: Iterable[str] | None = None, *, decode: bool = False
    ) -> Iterator[BagMessage]:
        """Messages in log-time order per file; ``decode=True`` fills ``message`` (no ROS)."""
        wanted = set(topics) if topics is not None else None
        factory = DecoderFactory()
        decoders: dict[tuple[int, int], Any] = {}
        for index, file in enumerate(self._files):
            for schema, channel, record in self._records(file, wanted):
                decoded = None
                if decode:
                    key = (index, channel.schema_id)
                    decoder = decoders.get(key)
                    if decoder is None:
                        decoder = self._decoder(factory, schema, channel)
                        decoders[key] = decoder
                    try:
                        decoded = decoder(record.data)
                    except Exception as err:  # any decode failure is a bad bag
                        raise BagError(
                            f"topic = '{channel.topic}': message at {record.log_time} ns does not "
                            f"decode as {schema.name if schema else '?'} ({err})"
                        ) from None
                yield BagMessage(
                    topic=channel.topic,
                    type=schema.name if schema else "",
                    log_time_ns=record.log_time,
                    publish_time_ns=record.publish_time,
                    data=bytes(record.data),
                    message=decoded,
                )

    @staticmethod
    def _decoder(factory: DecoderFactory, schema: Schema | None, channel: Channel) -> Any:
        try:
            decoder = factory.decoder_for(channel.message_encoding, schema)
        except Exception as err:  # a schema mcap_ros2 cannot parse
            raise BagError(f"topic = '{channel.topic}': schema does not parse ({err})") from None
        if decoder is None:
            raise BagError(
                f"topic = '{channel.topic}': encoding {channel.message_encoding!r} with schema "
                f"{getattr(schema, 'encoding', None)!r} cannot be decoded (need cdr + ros2msg)"
            )
        return decoder

    @staticmethod
    def _records(
        file: _File, wanted: set[str] | None
    ) -> Iterator[tuple[Schema | None, Channel, Message]]:
        if file.indexed:
            try:
                with file.path.open("rb") as stream:
                    reader = SeekingReader(stream, validate_crcs=True)
                    yield from reader.iter_messages(topics=wanted, log_time_order=True)
                return
            except _TORN as err:
                raise BagError(f"bag = '{file.path}': corrupt MCAP data ({err})") from None
        schemas: dict[int, Schema] = {}
        channels: dict[int, Channel] = {}
        for record in _scan(file.path):
            if isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, Channel):
                channels[record.id] = record
            elif isinstance(record, Message):
                channel = channels.get(record.channel_id)
                if channel is None:
                    raise BagError(f"bag = '{file.path}': message on unknown channel")
                if wanted is not None and channel.topic not in wanted:
                    continue
                yield schemas.get(channel.schema_id), channel, record


def read_topics(path: str | os.PathLike[str]) -> dict[str, TopicInfo]:
    """Shortcut: the topics of a bag."""
    return BagReader(path).topics
