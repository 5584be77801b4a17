"""QoS profiles as rosbag2 stores them, with no ROS runtime.

rosbag2 (metadata version 9, Jazzy) stores every publisher's offered profile: policies as
lower-case names (``keep_last``, ``reliable``, ``transient_local``, ``automatic``), durations as
``{sec, nsec}``. The MCAP channel carries the same list as YAML text (key
``offered_qos_profiles``); ``metadata.yaml`` carries it as a YAML sequence. Durations are in ns
here; rmw's "infinite" is 2**63 − 1 ns and "unspecified" is 0.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import yaml

from launchdiv_ros.core.errors import BagError

INFINITE_NS = 2**63 - 1
_NS_PER_S = 1_000_000_000

# rmw enum values (rmw/types.h); rosbag2 before version 9 wrote the integers.
HISTORY = ("system_default", "keep_last", "keep_all", "unknown")
RELIABILITY = ("system_default", "reliable", "best_effort", "unknown", "best_available")
DURABILITY = ("system_default", "transient_local", "volatile", "unknown", "best_available")
LIVELINESS = ("system_default", "automatic", "", "manual_by_topic", "unknown", "best_available")


@dataclass(frozen=True)
class QosProfile:
    """One offered QoS profile. Durations in ns (0 unspecified, INFINITE_NS infinite)."""

    history: str = "keep_last"
    depth: int = 10
    reliability: str = "reliable"
    durability: str = "volatile"
    deadline_ns: int = 0
    lifespan_ns: int = 0
    liveliness: str = "automatic"
    liveliness_lease_duration_ns: int = 0
    avoid_ros_namespace_conventions: bool = False

    @property
    def latched(self) -> bool:
        """True for transient local durability (a late joiner gets the last messages)."""
        return self.durability == "transient_local"

    def to_rosbag2(self) -> dict[str, Any]:
        """The mapping rosbag2 version 9 writes for this profile."""

        def duration(ns: int) -> dict[str, int]:
            return {"sec": ns // _NS_PER_S, "nsec": ns % _NS_PER_S}

        return {
            "history": self.history,
            "depth": int(self.depth),
            "reliability": self.reliability,
            "durability": self.durability,
            "deadline": duration(self.deadline_ns),
            "lifespan": duration(self.lifespan_ns),
            "liveliness": self.liveliness,
            "liveliness_lease_duration": duration(self.liveliness_lease_duration_ns),
            "avoid_ros_namespace_conventions": bool(self.avoid_ros_namespace_conventions),
        }

    @classmethod
    def from_rosbag2(cls, item: Mapping[str, Any]) -> QosProfile:
        """Parse one profile as rosbag2 writes it (names, or the integers of version < 9)."""
        try:

            def policy(key: str, names: Sequence[str]) -> str:
                value = item[key]
                if isinstance(value, int) and not isinstance(value, bool):
                    return names[value] if 0 <= value < len(names) and names[value] else "unknown"
                return str(value).lower()

            def duration(key: str) -> int:
                value = item[key]
                return int(value["sec"]) * _NS_PER_S + int(value["nsec"])

            return cls(
                history=policy("history", HISTORY),
                depth=int(item["depth"]),
                reliability=policy("reliability", RELIABILITY),
                durability=policy("durability", DURABILITY),
                deadline_ns=duration("deadline"),
                lifespan_ns=duration("lifespan"),
                liveliness=policy("liveliness", LIVELINESS),
                liveliness_lease_duration_ns=duration("liveliness_lease_duration"),
                avoid_ros_namespace_conventions=bool(item["avoid_ros_namespace_conventions"]),
            )
        except (KeyError, TypeError, ValueError) as err:
            shown = dict(item) if isinstance(item, Mapping) else item
            raise BagError(f"offered_qos_profiles = {shown!r}: not a QoS profile ({err})") from None


def dump_profiles(profiles: Iterable[QosProfile]) -> list[dict[str, Any]]:
    """Profiles as the YAML sequence of metadata.yaml (version 9)."""
    return [profile.to_rosbag2() for profile in profiles]


def dump_profiles_text(profiles: Iterable[QosProfile]) -> str:
    """Profiles as YAML text, the MCAP channel metadata ``offered_qos_profiles``."""
    dumped = dump_profiles(profiles)
    if not dumped:
        return ""
    return yaml.safe_dump(dumped, default_flow_style=False, sort_keys=False).strip()


def parse_profiles(value: str | Sequence[Mapping[str, Any]] | None) -> tuple[QosProfile, ...]:
    """Profiles from YAML text (channel metadata, metadata.yaml < v9) or a parsed sequence."""
    if not value:
        return ()
    if isinstance(value, str):
        try:
            value = yaml.safe_load(value)
        except yaml.YAMLError as err:
            raise BagError(f"offered_qos_profiles: not YAML ({err})".splitlines()[0]) from None
        if not value:
            return ()
    if not isinstance(value, Sequence):
        raise BagError(f"offered_qos_profiles = {value!r}: must be a sequence of profiles")
    return tuple(QosProfile.from_rosbag2(item) for item in value)


def profile_as_dict(profile: QosProfile) -> dict[str, Any]:
    """Plain mapping of the dataclass (for JSON reports)."""
    return asdict(profile)
