"""A recorded bag as run histories: what `launchdiv analyze` judges and the report draws.

One pass over the bag, through the nodes' trust rule (:mod:`launchdiv_ros.bag.trust`), whatever
the order of its messages (two topics have no joint order: a sample recorded before its run info
counts like any other). Every sample is kept under its frame id as recorded, a sample that does
not parse as None (its index is then missing when the run is checked); every run info is kept
as first announced, a run announced again with other parameters is a conflict; the monitor's last
status of each sweep gives the recorded verdicts; the latched inputs keep their last message. A
topic recorded with another type than the contract's is not read: decoded as that type it would be
garbage (:attr:`RecordedBag.wrong_types` says why). Nothing here imports ROS.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import astuple, dataclass, field, replace
from typing import Any

from launchdiv_ros.bag.reader import BagReader
from launchdiv_ros.bag.trust import TrustedReader
from launchdiv_ros.core.errors import InputError
from launchdiv_ros.interfaces import messages, topics

# What a decoded message of the right type name but an unexpected content raises when read.
UNREADABLE = (InputError, ValueError, TypeError, AttributeError, KeyError, IndexError,
              OverflowError)
# Messages of one topic that do not parse get a note each up to this many, then one count.
MAX_NOTES_PER_TOPIC = 5
# The latched inputs of a run (their last message is what the runs used).
INPUTS = (topics.STRUCTURE, topics.FREQUENCIES, topics.MODES, topics.LOADS, topics.REFERENCE,
          topics.VIZ_SURFACE)
RUN_TOPICS = (topics.RUN_INFO, topics.STATE, topics.STATUS)


def why(err: BaseException) -> str:
    """An error's message on one line."""
    return " ".join(str(err).split()) or type(err).__name__


def _info_key(info: messages.RunInfo) -> str:
    # repr keeps NaN equal to NaN (reference_lambda_N is NaN when not given)
    return repr(astuple(info))


@dataclass
class RecordedBag:
    """What a bag holds (see the module docstring). Times s, angles rad, λ N."""

    reader: BagReader
    infos: dict[str, messages.RunInfo] = field(default_factory=dict)
    order: list[str] = field(default_factory=list)  # run ids, as first announced
    conflicts: dict[str, str] = field(default_factory=dict)  # run id -> why it is not judged
    samples: dict[str, list[messages.StateSample | None]] = field(default_factory=dict)
    verdicts: dict[str, messages.RunVerdict] = field(default_factory=dict)
    sweeps: dict[str, messages.SweepVerdict] = field(default_factory=dict)
    latest: dict[str, Any] = field(default_factory=dict)  # latched input -> its last message
    wrong_types: dict[str, str] = field(default_factory=dict)  # topic -> why it is not read
    notes: list[str] = field(default_factory=list)
    malformed: dict[str, int] = field(default_factory=dict)  # topic -> messages skipped

    @property
    def vehicle(self) -> str:
        """The vehicle name the run infos carry ("" when none)."""
        return next((info.vehicle for info in self.infos.values() if info.vehicle), "")

    def skip(self, topic: str, log_time_ns: int, err: BaseException) -> None:
        count = self.malformed.get(topic, 0)
        self.malformed[topic] = count + 1
        if count < MAX_NOTES_PER_TOPIC:
            self.notes.append(f"malformed {topic} message at {log_time_ns} ns skipped: "
                              f"{why(err)}")


def read_bag(bag: str | BagReader, wanted: Iterable[str] = (*RUN_TOPICS, *INPUTS)
             ) -> RecordedBag:
    """Read ``wanted`` topics of a bag (a path or an open reader) into a RecordedBag."""
    reader = bag if isinstance(bag, BagReader) else BagReader(bag)
    recorded = RecordedBag(reader)
    contract = {name: spec.type for name, spec in topics.CONTRACT.items()}
    readable = []
    for topic in wanted:
        try:
            reader.check_types({topic: contract[topic]})
        except InputError:
            recorded.wrong_types[topic] = (f"the bag records {topic} as "
                                           f"{reader.topics[topic].type}, not {contract[topic]}")
            recorded.notes.append(f"{recorded.wrong_types[topic]}: not read")
            continue
        readable.append(topic)
    trusted = TrustedReader.open(reader)
    for item in trusted.messages(readable, decode=True):
        msg = item.message
        try:
            if item.topic == topics.STATE:
                history = recorded.samples.setdefault(str(msg.header.frame_id), [])
                try:
                    history.append(messages.state_from_message(msg))
                except UNREADABLE as err:
                    history.append(None)  # its index is then missing: the run fails
                    recorded.skip(item.topic, item.log_time_ns, err)
            elif item.topic == topics.RUN_INFO:
                info = messages.run_info_from_message(msg)
                known = recorded.infos.get(info.run_id)
                if known is None:
                    recorded.order.append(info.run_id)
                    recorded.infos[info.run_id] = info
                elif _info_key(known) != _info_key(info):
                    # the same run id announced with other parameters: which samples belong to
                    # which announcement cannot be told, so the run is not judged
                    recorded.conflicts[info.run_id] = (
                        "announced twice on RUN_INFO with different parameters")
            elif item.topic == topics.STATUS:
                sweep = messages.sweep_from_message(msg)
                recorded.sweeps[sweep.sweep_id] = sweep  # the last one holds the final verdicts
                for verdict in sweep.runs:
                    recorded.verdicts[verdict.run_id] = verdict
            else:
                recorded.latest[item.topic] = msg
        except UNREADABLE as err:
            recorded.skip(item.topic, item.log_time_ns, err)
    for topic, count in recorded.malformed.items():
        if count > MAX_NOTES_PER_TOPIC:
            recorded.notes.append(f"{count} malformed {topic} messages skipped in all")
    recorded.notes.extend(trusted.notes())
    for run_id, history in recorded.samples.items():
        info = recorded.infos.get(run_id)
        if info is not None and info.start_stamp_ns:
            # the stamps count from the run's start stamp: t is the time since the gust
            history[:] = [None if s is None else replace(s, t=info.time_of(s.stamp_ns))
                          for s in history]
        if run_id not in recorded.infos:
            recorded.notes.append(f"{len(history)} state samples of run {run_id!r}, never "
                                  f"announced on {topics.RUN_INFO}: not judged")
    return recorded
