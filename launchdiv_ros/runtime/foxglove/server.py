"""A Foxglove WebSocket server carrying ROS 2 CDR messages, one channel per topic (foxglove-sdk).

Ground-station tooling (Foxglove, Lichtblick, any client of the ``foxglove.sdk.v1`` subprotocol)
sees the run live. Each ROS topic becomes one Foxglove channel with message encoding ``cdr`` and a
``ros2msg`` schema holding the full concatenated definition (the one rosbag2 writes,
:func:`launchdiv_ros.interfaces.msgdefs.message_definition`), so a client decodes the bytes
exactly as a ROS 2 bag reader does. Nothing is decoded or re-encoded on the way.

Transient-local topics (the whole contract: the state stream too) keep their last ``depth``
messages; a client that subscribes later gets them re-sent first, as a late DDS subscriber would
(a client already subscribed to that channel sees those messages again: the SDK sends a channel's
messages to all its subscribers). The server binds 127.0.0.1 unless a host is given: exposing the
stream beyond the machine is the user's explicit choice.

With ``ground_station`` the server also offers the protocol's services and parameters
(capabilities ``services``, ``parameters``; requests and replies in JSON): the live bridge's
ground station (:mod:`.ground_station`) hands them in with :meth:`FoxgloveBridge.serve`.
"""

from __future__ import annotations

import collections
import ipaddress
import threading
import time
from dataclasses import dataclass, field
from typing import Any, Protocol

from launchdiv_ros.core.errors import ConfigError
from launchdiv_ros.interfaces import topics

DEFAULT_PORT = 8765
DEFAULT_HOST = "127.0.0.1"
SUBPROTOCOL = "foxglove.sdk.v1"
# The message encoding of service requests and replies: JSON, which Foxglove's and Lichtblick's
# service-call panels write (they enable calls only for an encoding the server lists).
SERVICE_ENCODING = "json"


class ParameterHandler(Protocol):
    """What answers a client's getParameters / setParameters (foxglove.websocket.Parameter
    lists). It must return, never raise, and answer within a short bound: it runs on the SDK's
    thread of the client's connection, one of the few threads that serve every client.

    No Python thread may call the server's ``publish_parameter_values``: the SDK calls the
    listener holding its parameter-subscription lock (a client subscribing or leaving), and that
    call waits for the same lock holding the GIL, a deadlock of the whole process. The SDK sends
    a set's answer to the subscribed clients itself."""

    def get_parameters(self, names: list[str]) -> list[Any]: ...

    def set_parameters(self, parameters: list[Any]) -> list[Any]: ...


@dataclass
class _Topic:
    name: str
    type_name: str
    latched: bool
    depth: int
    channel: Any
    history: collections.deque[tuple[bytes, int]] = field(default_factory=collections.deque)


def check_host(host: str) -> str:
    """A host the server can bind: an IP address or ``localhost``; ConfigError otherwise."""
    if host == "localhost":
        return host
    try:
        ipaddress.ip_address(host)
    except ValueError:
        raise ConfigError("--host", host,
                          "must be an IP address (e.g. 127.0.0.1, 0.0.0.0)") from None
    return host


def check_port(port: int) -> int:
    """0 (any free port) … 65535; ConfigError otherwise."""
    if isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= 65535:
        raise ConfigError("--foxglove", port, "must be a TCP port 0..65535 (0 = any free port)")
    return port


class FoxgloveBridge:
    """A Foxglove WebSocket server carrying ROS 2 CDR messages, one channel per topic.

    Thread-safe: :meth:`publish` may be called from DDS callbacks while clients come and go.
    ``port=0`` binds any free port; :attr:`port` says which after :meth:`start`.
    """

    def __init__(self, *, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT,
                 name: str = "launchdiv", ground_station: bool = False) -> None:
        self.host = check_host(host)
        self.requested_port = check_port(port)
        self.name = name
        self.ground_station = ground_station
        self._parameters: ParameterHandler | None = None
        self._topics: dict[str, _Topic] = {}
        self._lock = threading.Lock()
        self._server: Any = None
        self._context: Any = None
        self.published = 0

    # -- lifecycle ---------------------------------------------------------------------------
    def start(self) -> int:
        """Start the server; returns the bound port."""
        import foxglove
        from foxglove.websocket import Capability, ServerListener

        bridge = self

        class _Listener(ServerListener):
            def on_subscribe(self, client: Any, channel: Any) -> None:
                bridge._resend_latched(channel.topic)

            def on_get_parameters(self, client: Any, param_names: list[str],
                                  request_id: str | None = None) -> list[Any]:
                handler = bridge._parameters
                return [] if handler is None else handler.get_parameters(list(param_names))

            def on_set_parameters(self, client: Any, parameters: list[Any],
                                  request_id: str | None = None) -> list[Any]:
                handler = bridge._parameters
                return [] if handler is None else handler.set_parameters(list(parameters))

        interactive: dict[str, Any] = {}
        if self.ground_station:
            interactive = {"capabilities": [Capability.Services, Capability.Parameters],
                           "supported_encodings": [SERVICE_ENCODING]}
        self._context = foxglove.Context()
        try:
            self._server = foxglove.start_server(
                name=self.name, host=self.host, port=self.requested_port,
                context=self._context, server_listener=_Listener(),
                message_backlog_size=1 << 16, **interactive,
            )
        except RuntimeError as err:  # the SDK's FoxgloveError: a port in use, a bad address
            raise ConfigError("--foxglove", f"{self.host}:{self.requested_port}",
                              f"cannot listen there ({err})") from None
        return self.port

    @property
    def port(self) -> int:
        if self._server is None:
            raise RuntimeError("FoxgloveBridge.start() first")
        return int(self._server.port)

    @property
    def url(self) -> str:
        return f"ws://{self.host}:{self.port}"

    def stop(self) -> None:
        self._parameters = None
        if self._server is not None:
            self._server.stop()
            self._server = None

    # -- services, parameters, status (ground_station) -------------------------------------
    def serve(self, services: list[Any] | None = None,
              parameters: ParameterHandler | None = None) -> None:
        """Offer ``services`` (foxglove.websocket.Service, JSON requests) and answer parameter
        requests with ``parameters`` (None: no parameters, an empty answer). Needs
        ``ground_station`` and :meth:`start`."""
        if self._server is None or not self.ground_station:
            raise RuntimeError("FoxgloveBridge(ground_station=True).start() first")
        if services:
            self._server.add_services(list(services))
        self._parameters = parameters

    def publish_status(self, message: str, level: str = "warning", status_id: str = "") -> None:
        """A status message (``info``, ``warning`` or ``error``) to every client; a message with
        the same ``status_id`` replaces the previous one."""
        from foxglove.websocket import StatusLevel

        if self._server is not None:
            self._server.publish_status(message, {"info": StatusLevel.Info,
                                                  "warning": StatusLevel.Warning,
                                                  "error": StatusLevel.Error}[level],
                                        status_id or None)

    def __enter__(self) -> FoxgloveBridge:
        if self._server is None:
            self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # -- channels ----------------------------------------------------------------------------
    def advertise(self, topic: str, type_name: str, *, latched: bool = False, depth: int = 1,
                  schema_text: str | None = None, metadata: dict[str, str] | None = None) -> None:
        """Open the channel of ``topic`` (idempotent). ``schema_text`` defaults to the installed
        ros2msg definition of ``type_name`` (``pkg/msg/Type``); a bag passes its own."""
        import foxglove

        from launchdiv_ros.interfaces import msgdefs

        if self._context is None:
            raise RuntimeError("FoxgloveBridge.start() first")
        with self._lock:
            if topic in self._topics:
                return
            ros_type = msgdefs.ros_type_name(type_name)
            text = schema_text if schema_text is not None else msgdefs.message_definition(ros_type)
            schema = foxglove.Schema(name=ros_type, encoding="ros2msg", data=text.encode())
            meta = {"durability": "transient_local" if latched else "volatile",
                    **(metadata or {})}
            channel = foxglove.Channel(topic, schema=schema, message_encoding="cdr",
                                       context=self._context, metadata=meta)
            self._topics[topic] = _Topic(topic, ros_type, latched, max(1, int(depth)), channel,
                                         collections.deque(maxlen=max(1, int(depth))))

    def advertise_contract(self) -> None:
        """Advertise every topic of the launchdiv contract (names, types, latching)."""
        for spec in topics.CONTRACT.values():
            self.advertise(spec.name, spec.type, latched=spec.latched, depth=spec.qos.depth)

    @property
    def topics(self) -> dict[str, str]:
        """Advertised topics and their ``pkg/msg/Type``."""
        with self._lock:
            return {name: t.type_name for name, t in self._topics.items()}

    def publish(self, topic: str, data: bytes, log_time_ns: int | None = None) -> None:
        """Forward one CDR-serialized message (bytes as DDS carries them) to subscribed clients."""
        stamp = time.time_ns() if log_time_ns is None else int(log_time_ns)
        with self._lock:
            entry = self._topics.get(topic)
            if entry is None:
                raise KeyError(f"topic {topic!r} not advertised")
            if entry.latched:
                entry.history.append((bytes(data), stamp))
        entry.channel.log(bytes(data), log_time=stamp)
        self.published += 1

    def _resend_latched(self, topic: str) -> None:
        with self._lock:
            entry = self._topics.get(topic)
            backlog = list(entry.history) if entry is not None and entry.latched else []
        # Every subscriber of the channel gets the copies; for a latched topic (the last state)
        # a repeat is harmless, a miss would leave a late client without the mesh or the modes.
        for data, stamp in backlog:
            entry.channel.log(data, log_time=stamp)  # type: ignore[union-attr]
