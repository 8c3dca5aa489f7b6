"""
Intra-process delivery between the nodes of one process (``asrc_composed``).

rclpy has no intra-process communication: two nodes in one process still talk through Fast
DDS, and each message costs a DDS hand-over and an executor wake-up on both sides of the loop.
ros2_control runs a 1 kHz loop as read, update, write in one thread; this does the same for
the topics between the simulator and the controller, without changing what the rest of the
graph sees.

With a :class:`Link` made for the context (``asrc_composed`` does, unless
``--intra-process off``), a message sent with :func:`sender` is handed to this process's
subscriptions of the topic made with :func:`subscription`, in the publishing thread, by value
(the serialized bytes, or a message deserialized from them), *and* goes out on DDS as ever
whenever the writer has matched a reader the link does not feed (the recorder, Foxglove,
``ros2 topic echo``, remote subscribers, a plain subscription in this process). The DDS copy
the linked subscriptions then receive as well is recognised by its bytes and dropped, so each
message arrives once; messages of other publishers arrive over DDS as before. A message byte
for byte equal to one sent in this process in the last :data:`RECENT` is taken for its DDS
copy. (The writer's sequence number would tell them apart, but rclpy hands it only to a
callback that takes a MessageInfo, which Jazzy's EventsExecutor, the 1 kHz loop's, cannot
call: it raises ``SystemError``.) With no such reader, nothing goes out on DDS: the control
pair's writers are volatile, so no reader that comes later could have had the sample, and the
publish and the take of the copy it would drop are a fifth of the process's CPU at 1 kHz.

A delivery made while another runs (the controller's command, sent while it handles the
JointState) waits until that one returns; then one more generation runs, and anything sent
after that (a lockstep simulator's next JointState, sent on its command) waits for a one-shot
timer, which the executor runs in turn with everything else: a lockstep loop does not recurse,
and services, parameters and timers run between its steps (an executor task would not: the
SingleThreadedExecutor runs its tasks before it waits again). Free-running at ``rate_hz``,
a period's JointState and the command that answers it are thus both delivered within the
simulator's tick.

Without a link, :func:`sender` is the publisher's ``publish`` and :func:`subscription` is
``create_subscription``.
"""

from __future__ import annotations

from collections import deque
from typing import Callable

from rclpy.serialization import deserialize_message, serialize_message

__all__ = ['Link', 'RECENT', 'link_of', 'sender', 'subscription', 'forget']

#: messages sent in the process whose DDS copies are still recognised (a second at 1 kHz)
RECENT = 1024

#: generations delivered in one callback (a message and its answer); the rest goes to the
#: executor, so services and timers run between them
GENERATIONS = 2

_LINKS: dict[int, 'Link'] = {}


class _Recent:
    """The bytes of the last ``size`` messages sent on a topic, with their multiplicity."""

    def __init__(self, size: int = RECENT) -> None:
        self._order: deque[bytes] = deque()
        self._count: dict[bytes, int] = {}
        self._size = size

    def add(self, raw: bytes) -> None:
        self._order.append(raw)
        self._count[raw] = self._count.get(raw, 0) + 1
        if len(self._order) > self._size:
            old = self._order.popleft()
            left = self._count[old] - 1
            if left:
                self._count[old] = left
            else:
                del self._count[old]

    def __contains__(self, raw: bytes) -> bool:
        return raw in self._count


class _Receiver:
    """One subscription's local end: its callback, given bytes or a message."""

    __slots__ = ('callback', 'msg_type', 'raw', 'sub')

    def __init__(self, callback: Callable, msg_type, raw: bool) -> None:
        self.callback, self.msg_type, self.raw, self.sub = callback, msg_type, raw, None

    def deliver(self, raw: bytes) -> None:
        self.callback(raw if self.raw else deserialize_message(raw, self.msg_type))


class Link:
    """The process's intra-process deliveries, for one context; see the module docstring."""

    def __init__(self, context=None) -> None:
        from rclpy.utilities import get_default_context
        self.context = context if context is not None else get_default_context()
        self._kick = None                     # the one-shot timer that resumes deliveries
        self._receivers: dict[str, list[_Receiver]] = {}
        self._recent: dict[str, _Recent] = {}
        self._queue: deque = deque()
        self._running = False
        self.delivered = 0                    # messages handed over in the process
        self.published = 0                    # linked messages that went out on DDS too
        self.dropped = 0                      # their DDS copies, dropped
        _LINKS[id(self.context)] = self

    def close(self) -> None:
        """Stop linking: :func:`sender` and :func:`subscription` are plain again."""
        if _LINKS.get(id(self.context)) is self:
            del _LINKS[id(self.context)]

    # -- the nodes' side ----------------------------------------------------------------

    def send(self, pub, msg) -> None:
        """Publish ``msg`` on DDS and hand it to this process's subscriptions of the topic."""
        receivers = self._receivers.get(pub.topic_name)
        if not receivers:
            pub.publish(msg)
            return
        raw = msg if isinstance(msg, bytes) else serialize_message(msg)
        # of the topic's type only (Fast DDS refuses a second type in a process; others may not)
        local = [r for r in receivers if r.msg_type is pub.msg_type]
        # a reader the link does not feed (the linked ones are matched: both nodes wait for
        # every reader the graph shows before their first message, nodes/common.unmatched)
        if pub.get_subscription_count() > len(local):
            self._recent[pub.topic_name].add(raw)
            pub.publish(raw)
            self.published += 1
        self._queue.extend((r, raw) for r in local)
        self._run()

    def receive(self, node, msg_type, topic: str, callback: Callable, qos, raw: bool = False):
        """Return a DDS subscription of ``topic``, and hand it what this process sends."""
        name = node.resolve_topic_name(topic)
        receiver = _Receiver(callback, msg_type, raw)
        recent = self._recent.setdefault(name, _Recent())

        def on_dds(data: bytes) -> None:
            if data in recent:
                self.dropped += 1               # sent in this process: delivered already
                return
            receiver.deliver(data)
        receiver.sub = node.create_subscription(msg_type, topic, on_dds, qos, raw=True)
        if self._kick is None:
            self._kick = node.create_timer(1e-9, self._resume)
            self._kick.cancel()
        self._receivers.setdefault(name, []).append(receiver)
        return receiver.sub

    def forget(self, sub) -> None:
        """Stop handing messages to ``sub`` (before it is destroyed)."""
        for receivers in self._receivers.values():
            receivers[:] = [r for r in receivers if r.sub is not sub]

    # -- delivery -----------------------------------------------------------------------

    def _run(self) -> None:
        if self._running:
            return                              # the delivery that runs takes it
        self._running = True
        try:
            for _ in range(GENERATIONS):
                batch, self._queue = self._queue, deque()
                for receiver, raw in batch:
                    self.delivered += 1
                    receiver.deliver(raw)
        finally:
            self._running = False
            if self._queue:                     # the rest when the executor comes to it
                self._kick.reset()              # (also when a callback raised)

    def _resume(self) -> None:
        self._kick.cancel()
        self._run()


def link_of(node) -> Link | None:
    """Return the link of ``node``'s context, if its process made one."""
    return _LINKS.get(id(node.context)) if _LINKS else None


def sender(node, pub) -> Callable:
    """Return the function that publishes on ``pub``: linked, or ``pub.publish``."""
    link = link_of(node)
    if link is None:
        return pub.publish
    return lambda msg: link.send(pub, msg)


def subscription(node, msg_type, topic: str, callback: Callable, qos, raw: bool = False):
    """``node.create_subscription``, linked when the process made a link."""
    link = link_of(node)
    if link is None:
        return node.create_subscription(msg_type, topic, callback, qos, raw=raw)
    return link.receive(node, msg_type, topic, callback, qos, raw)


def forget(node, sub) -> None:
    """Unlink ``sub`` before it is destroyed (nothing without a link)."""
    link = link_of(node)
    if link is not None:
        link.forget(sub)
