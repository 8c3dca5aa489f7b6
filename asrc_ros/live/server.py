"""
``asrc_live``'s Foxglove WebSocket server (``foxglove-sdk``; subprotocol ``foxglove.sdk.v1``).

:class:`LiveServer` holds the server and its channels, each a topic with its ROS type as the
schema name, ``ros2msg`` schemas and ``cdr`` messages: the bytes are logged as they came.
The SDK queues each client's messages apart (``message_backlog_size``: a client that does not
read loses its oldest data, and one whose control messages back up is disconnected), so no
client ever holds up another, nor the node logging into it.

Its callbacks run on the SDK's threads. ``on_subscribe`` and ``on_unsubscribe`` tell the node
which topics are watched (it reads a topic from DDS only while a client does); the Parameters
capability asks the node's :class:`Parameters` for the values it caches and for changes, which
the node makes through the nodes' ``set_parameters`` services and waits for with a timeout. A
client that floods requests gets empty answers beyond :data:`SETS_PER_S` sets and
:data:`GETS_PER_S` gets a second (none of them reaches the nodes), and none once the server is
stopping, so that a flood costs little and a stop waits for no node. The only module of the
package that imports ``foxglove``.
"""

from __future__ import annotations

import threading
import time
from typing import Any, Callable, Protocol

import foxglove
from foxglove.websocket import Capability

from ..core.params.errors import AsrcError

__all__ = ['LiveServer', 'Parameters', 'BACKLOG', 'SETS_PER_S', 'GETS_PER_S']

#: the messages the server queues per client (the SDK's default; half a second of the arm's)
BACKLOG = 1024
#: set and get requests a client may make per second (bursts of twice as many); the others
#: are answered with nothing
SETS_PER_S = 10.0
GETS_PER_S = 20.0


class Parameters(Protocol):
    """What the server asks the node for (from the SDK's threads)."""

    def values(self) -> list[tuple[str, int, Any]]:
        """Return every parameter served: ``(qualified name, ROS type code, value)``."""

    def set(self, client: int, changes: list[tuple[str, Any]]) -> list[tuple[str, int, Any, str]]:
        """Set ``(qualified name, value)`` pairs for Foxglove client ``client``.

        Return each one's ``(name, type, value now, the reason it was refused or '')``; block
        for at most the node's timeout.
        """


def foxglove_parameter(name: str, kind: int, value: Any) -> foxglove.Parameter:
    """Return a ROS parameter as Foxglove's (doubles typed Float64, bytes ByteArray)."""
    P = foxglove.ParameterType
    if kind == 0 or value is None:
        return foxglove.Parameter(name)
    if kind == 3:
        return foxglove.Parameter(name, value=float(value), type=P.Float64)
    if kind == 8:
        return foxglove.Parameter(name, value=[float(v) for v in value], type=P.Float64Array)
    if kind == 5:
        return foxglove.Parameter(name, value=bytes(value), type=P.ByteArray)
    return foxglove.Parameter(name, value=list(value) if kind >= 6 else value)


class _Listener:
    """The SDK's callbacks (foxglove.websocket.ServerListener), handed on to the node."""

    def __init__(self, server: 'LiveServer') -> None:
        self._server = server
        self._budget: dict[tuple, tuple[float, float]] = {}  # (client, kind) -> tokens, when

    def on_subscribe(self, client, channel) -> None:
        self._server._watch(channel.topic, +1)

    def on_unsubscribe(self, client, channel) -> None:
        self._server._watch(channel.topic, -1)

    def on_get_parameters(self, client, param_names, request_id=None):
        if not self._allowed(client.id, GETS_PER_S):
            return []
        wanted = set(param_names)
        return [foxglove_parameter(*p) for p in self._server.parameters.values()
                if not wanted or p[0] in wanted]

    def _allowed(self, client: int, per_s: float) -> bool:
        """Take a token of the client's budget (``per_s``, bursts of twice that)."""
        if self._server.closing.is_set():
            return False
        now = time.monotonic()
        key = (client, per_s)
        tokens, then = self._budget.get(key, (2.0 * per_s, now))
        tokens = min(2.0 * per_s, tokens + (now - then) * per_s)
        self._budget[key] = (tokens - 1.0 if tokens >= 1.0 else tokens, now)
        return tokens >= 1.0

    def on_set_parameters(self, client, parameters, request_id=None):
        server = self._server
        if not self._allowed(client.id, SETS_PER_S):
            return [foxglove.Parameter(p.name) for p in parameters]      # unset: not sent
        changes = [(p.name, p.get_value()) for p in parameters]
        try:
            results = server.parameters.set(client.id, changes)
        except Exception as exc:  # noqa: BLE001 - said to the client, the server goes on
            server.status(f"setting {', '.join(n for n, _ in changes)} failed: {exc}")
            return [foxglove.Parameter(p.name) for p in parameters]
        out = []
        for name, kind, value, reason in results:
            if reason and not server.closing.is_set():
                server.status(f'{name}: {reason}')
            out.append(foxglove_parameter(name, kind, value))
        return out


class LiveServer:
    """
    The WebSocket server and its channels.

    Parameters
    ----------
    host, port : str, int
        Where it listens (port 0: any free one; :attr:`port` says which).
    parameters : Parameters
        The Parameters capability's source.
    watched : callable
        Called (on an SDK thread) with a topic whenever its first client subscribes or its last
        one leaves; :meth:`watchers` then says how many watch it.
    time : bool
        Advertise the Time capability (:meth:`broadcast_time`: the simulated clock).

    """

    def __init__(self, host: str, port: int, parameters: Parameters,
                 watched: Callable[[str], None], time: bool = False) -> None:
        self.parameters = parameters
        self._watched = watched
        self._watchers: dict[str, int] = {}
        self._lock = threading.Lock()
        self._channels: dict[str, tuple[foxglove.Channel, str, bytes]] = {}
        #: set once the server stops: the callbacks answer at once, the node's waits end
        self.closing = threading.Event()
        self.context = foxglove.Context()
        capabilities = [Capability.Parameters] + ([Capability.Time] if time else [])
        try:
            self._server = foxglove.start_server(
                name='asrc_live', host=host, port=port, capabilities=capabilities,
                server_listener=_Listener(self), message_backlog_size=BACKLOG,
                context=self.context)
        except RuntimeError as exc:              # 'FoxgloveError: Failed to bind port: ...'
            reason = str(exc).split(': ')[-1].strip()
            hint = '; another asrc_live or a foxglove_bridge? give port:=N' \
                if 'in use' in reason else ''
            raise AsrcError(f'{host}:{port}: cannot listen: {reason}{hint}') from None
        self.port = self._server.port

    def _watch(self, topic: str, delta: int) -> None:
        with self._lock:
            before = self._watchers.get(topic, 0)
            now = self._watchers[topic] = max(0, before + delta)
        if (before == 0) != (now == 0):
            self._watched(topic)

    def watchers(self, topic: str) -> int:
        """Return how many clients subscribe to ``topic``."""
        with self._lock:
            return self._watchers.get(topic, 0)

    def channel(self, topic: str, schema_name: str, definition: str) -> None:
        """Make the channel of ``topic`` (again, if its schema changed)."""
        data = definition.encode()
        have = self._channels.get(topic)
        if have is not None and have[1:] == (schema_name, data):
            return
        if have is not None:
            have[0].close()
        schema = foxglove.Schema(name=schema_name, encoding='ros2msg', data=data)
        self._channels[topic] = (foxglove.Channel(topic, schema=schema, message_encoding='cdr',
                                                  context=self.context), schema_name, data)

    def has(self, topic: str) -> bool:
        """Whether ``topic`` has a channel."""
        return topic in self._channels

    def close(self, topic: str) -> None:
        """Remove the channel of ``topic`` (its topic left the graph)."""
        have = self._channels.pop(topic, None)
        if have is not None:
            have[0].close()

    def log(self, topic: str, data: bytes, log_ns: int) -> None:
        """Send a message (CDR) on ``topic``'s channel, if it has one."""
        have = self._channels.get(topic)
        if have is not None:
            have[0].log(data, log_time=log_ns)

    def publish_parameters(self, values: list[tuple[str, int, Any]]) -> None:
        """Send parameters' new values to the clients that subscribe to them."""
        self._server.publish_parameter_values([foxglove_parameter(*v) for v in values])

    def status(self, message: str) -> None:
        """Send every client an error status message."""
        self._server.publish_status(message, foxglove.StatusLevel.Error)

    def broadcast_time(self, ns: int) -> None:
        """Tell the clients the server's time (the Time capability)."""
        self._server.broadcast_time(max(0, int(ns)))

    def stop(self) -> None:
        """Close every channel and the server."""
        self.closing.set()
        for topic in list(self._channels):
            self.close(topic)
        self._server.stop()
