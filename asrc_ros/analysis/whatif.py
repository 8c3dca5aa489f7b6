"""
The what-if replay: the torques other gains would have commanded on a recorded run.

:func:`whatif` feeds every recorded ``/joint_states`` sample of a bag, offline (no ROS graph,
deterministic), to the :class:`asrc_ros.core.loop.session.ControlSession` that ``asrc_controller``
runs, and writes a new bag of the recorded samples and the answers; ``asrc_whatif`` is its
command line, which describes the new bag.
"""

from __future__ import annotations

import math
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

from .. import contract as c
from ..bagio import BagError, open_bag, rosbags_qos
from ..contract import WHATIF_KEY, stamp_label
from ..core.params.errors import AsrcError
from ..core.loop.session import ControlSession
from .bag import read_metadata, recorded_params

__all__ = ['whatif', 'recorded_parameters', 'Summary', 'Topics', 'WhatIfError', 'tau_columns']


class Topics:
    """The run's topics in the namespace of the bag's joint_states (``/robot1/...``)."""

    def __init__(self, joint_topic: str, topics=()) -> None:
        ns = joint_topic[:-len(c.JOINT_STATES.name)].rstrip('/')
        self.joints = joint_topic
        # a mobile base's wheel_torques, or a manipulator's joint_torques
        command = c.JOINT_TORQUES if f'{ns}/{c.JOINT_TORQUES.name}' in topics else \
            c.WHEEL_TORQUES
        self.torque = f'{ns}/{command.name}'
        self.word = c.label_of(command)
        self.state = f'{ns}/{c.node_topic(c.CONTROLLER_NODE, c.STATE)}'
        self.desired = f'{ns}/{c.DESIRED.name}'
        self.truth = f'{ns}/{c.GROUND_TRUTH.name}'

    @classmethod
    def of(cls, topics) -> 'Topics':
        """From a bag's topic names: the one ``.../joint_states``."""
        found = sorted(t for t in topics if t == '/' + c.JOINT_STATES.name or
                       t.endswith('/' + c.JOINT_STATES.name))
        if len(found) != 1:
            raise WhatIfError(f'need one .../{c.JOINT_STATES.name} topic, the bag has '
                              f'{found or "none"} (topics: {" ".join(sorted(topics))})')
        return cls(found[0], topics)


def _key(stamp) -> str:
    """Return a sample's key: its stamp as a command's label writes it, ``sec.nanosec``."""
    return stamp_label(stamp).partition(' ')[2]


def tau_columns(names: Sequence[str]) -> list[int]:
    """Where a controller state's joint torques are (``tau_r``, ``tau_l`` ...)."""
    return [i for i, name in enumerate(names) if name.startswith('tau_')]


class WhatIfError(AsrcError):
    """The what-if replay cannot be made; the message says why."""


@dataclass
class Summary:
    """What a what-if replay did and how its torques compare with the recorded ones."""

    out: str
    controller: str
    samples: int = 0
    repeats: int = 0
    rejected: int = 0
    matched: int = 0
    rms_tau_recorded: float = math.nan
    rms_tau_whatif: float = math.nan
    max_tau_difference: float = math.nan
    recorded_from: str = ''
    _recorded: dict[str, dict[str, tuple[float, ...]]] = field(
        default_factory=dict, repr=False)
    _whatif: dict[str, tuple[float, ...]] = field(default_factory=dict, repr=False)

    def note_recorded(self, kind: str, msg, units_per_nm: float) -> None:
        """Keep the torque (the paper's units) of a recorded sample, once per sample.

        Of a ~/state sample (``kind`` 'state') or of a recorded command answering a sample (not a
        watchdog zero; N m on the wire, times ``units_per_nm``).
        """
        if kind == 'state':
            label = _key(msg.header.stamp)
            at = tau_columns(msg.name)
            if not at or len(msg.position) != len(msg.name):
                return
            tau = tuple(float(msg.position[i]) for i in at)
        else:
            label = msg.layout.dim[0].label if len(msg.layout.dim) else ''
            word, _, label = label.partition(' ')
            if word not in ('wheel', 'joint') or not label or not len(msg.data):
                return
            tau = tuple(float(x) * units_per_nm for x in msg.data)
        self._recorded.setdefault(kind, {}).setdefault(label, tau)

    def finish(self) -> None:
        """Return the RMS |tau| of both, over each's answered samples, and their largest gap.

        The recorded torques are the recorded ~/state's (every sample, as asrc_analyze reads
        them), else the recorded wheel_torques' (a recorder may miss the first commands),
        both in the paper's units.
        """
        def rms(taus) -> float:
            taus = list(taus)
            return math.sqrt(sum(sum(x * x for x in tau) for tau in taus) / len(taus)) \
                if taus else math.nan
        self.recorded_from = next((t for t in ('state', 'torque') if self._recorded.get(t)), '')
        recorded = self._recorded.get(self.recorded_from, {})
        self.rms_tau_recorded = rms(recorded.values())
        self.rms_tau_whatif = rms(self._whatif.values())
        both = [k for k in self._whatif if k in recorded]
        self.matched = len(both)
        if both:
            self.max_tau_difference = max(
                max(abs(w - r) for w, r in zip(self._whatif[k], recorded[k])) for k in both)

    def as_dict(self) -> dict[str, Any]:
        """Return the public fields, NaN (nothing to compare) as None."""
        return {k: None if isinstance(v, float) and math.isnan(v) else v
                for k, v in vars(self).items() if not k.startswith('_')}


class _Out:
    """The new bag: its connections and the rosbags serializer."""

    def __init__(self, path: Path, copied: list, topics: 'Topics',
                 names: Sequence[str]) -> None:
        from rosbags.rosbag2 import StoragePlugin, Writer
        from rosbags.typesys import Stores, get_typestore

        self.names = list(names)
        self.ts = get_typestore(Stores.ROS2_JAZZY)
        self.writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        add = self.writer.add_connection
        self.copies = {c.id: add(c.topic, c.msgtype, typestore=self.ts,
                                 offered_qos_profiles=list(c.ext.offered_qos_profiles))
                       for c in copied}

        def topic(name: str, of: c.Topic):
            return add(name, of.type, typestore=self.ts,
                       offered_qos_profiles=[rosbags_qos(of.qos)])
        self.torque = topic(topics.torque, c.WHEEL_TORQUES)
        self.word = topics.word
        self.state = topic(topics.state, c.STATE)
        self.desired = topic(topics.desired, c.DESIRED)

    def write_answer(self, t_ns: int, header, tau, state: list[float] | None,
                     joints: Sequence[str]) -> None:
        """Write the command answering the sample stamped ``header.stamp``.

        Unless it is a repeat (``state`` None), also the controller's ~/state and ~/desired for it.
        """
        import numpy as np

        T = self.ts.types
        write, ser = self.writer.write, self.ts.serialize_cdr
        n = len(tau)
        layout = T['std_msgs/msg/MultiArrayLayout'](
            dim=[T['std_msgs/msg/MultiArrayDimension'](
                label=stamp_label(header.stamp, self.word), size=n, stride=n)],
            data_offset=0)
        torque = T['std_msgs/msg/Float64MultiArray'](layout=layout,
                                                     data=np.array(tau, dtype=float))
        write(self.torque, t_ns, bytes(ser(torque, torque.__msgtype__)))
        if state is None:
            return
        empty = np.array([], dtype=float)

        def joint_state(names, position, velocity=empty):
            return T['sensor_msgs/msg/JointState'](
                header=T['std_msgs/msg/Header'](stamp=header.stamp, frame_id=''),
                name=list(names), position=np.array(position, dtype=float),
                velocity=np.array(velocity, dtype=float), effort=empty)
        msg = joint_state(self.names, state)
        write(self.state, t_ns, bytes(ser(msg, msg.__msgtype__)))
        desired = joint_state(joints, state[1:1 + n], state[1 + n:1 + 2 * n])  # t, q^d, ...
        write(self.desired, t_ns, bytes(ser(desired, desired.__msgtype__)))


def whatif(bag: Path, params: dict[str, dict[str, Any]], out: Path,
           note: dict[str, Any] | None = None, prog: str = 'asrc_whatif') -> Summary:
    """Replay ``bag``'s /joint_states through the controller of ``params``; write ``out``.

    ``note`` is stored in the new bag's metadata; ``prog`` names the reader in its errors.
    """
    try:
        session = ControlSession(params['asrc_controller'])
    except AsrcError as exc:
        raise WhatIfError(str(exc)) from None
    if out.exists():
        raise WhatIfError(f'--out {out}: exists already, not overwriting')
    try:
        reader = open_bag(bag, prog)
    except BagError as exc:
        raise WhatIfError(str(exc)) from None
    try:
        try:
            topics = Topics.of({conn.topic for conn in reader.connections})
        except WhatIfError as exc:
            raise WhatIfError(f'{bag}: {exc}') from None
        summary = _replay(reader, session, topics, out, note or {}, _parameters(bag, params))
    except BaseException:
        shutil.rmtree(out, ignore_errors=True)
        raise
    finally:
        reader.close()
    if not summary.samples:
        shutil.rmtree(out, ignore_errors=True)
        raise WhatIfError(f'{bag}: no usable {topics.joints} sample ({session.rejected} '
                          f'refused; the last: {session.reason})')
    return summary


def _parameters(bag: Path, params: dict[str, dict[str, Any]]) -> str:
    """Return the new bag's parameter snapshot, as asrc_recorder stores one.

    The what-if controller, and the simulator the run was recorded with (else the one of
    ``params``).
    """
    from ..core.config.files import safe_dump

    try:
        sim = recorded_params(read_metadata(bag)).get('asrc_simulator')
    except BagError:
        sim = None
    return safe_dump({'asrc_controller': {'ros__parameters': params['asrc_controller']},
                      'asrc_simulator': {'ros__parameters':
                                         sim or params.get('asrc_simulator', {})}},
                     sort_keys=True)


def _replay(reader, session: ControlSession, topics: Topics, out: Path,
            note: dict[str, Any], parameters: str) -> Summary:
    from ..core.config.files import safe_dump
    from rosbags.rosbag2 import ReaderError

    copied = [conn for conn in reader.connections if conn.topic in (topics.joints,
                                                                    topics.truth)]
    kinds = {topics.torque: 'torque', topics.state: 'state'}
    recorded = [conn for conn in reader.connections if conn.topic in kinds]
    bag = _Out(out, copied, topics, session.signal_names)
    summary = Summary(out=str(out), controller=session.law.kind)
    joints = session.sampler.joints
    units = session.config.session.command_units_per_nm
    tau_at = tau_columns(session.signal_names)
    try:
        bag.writer.set_custom_data(WHATIF_KEY, safe_dump(
            {**note, 'source': str(reader.paths[0])}, sort_keys=False))
        bag.writer.set_custom_data(c.PARAMETERS_KEY, parameters)   # asrc_analyze reads it
        for conn, t_ns, raw in reader.messages(connections=copied + recorded):
            if conn.topic in kinds:
                summary.note_recorded(kinds[conn.topic], reader.deserialize(raw, conn.msgtype),
                                      units)
                continue
            bag.writer.write(bag.copies[conn.id], t_ns, raw)
            if conn.topic != topics.joints:
                continue
            msg = reader.deserialize(raw, conn.msgtype)
            out = session.on_message(msg)
            if out.kind == 'repeat':
                bag.write_answer(t_ns, msg.header, out.tau, None, joints)
                summary.repeats += 1
            elif out.kind == 'command':
                record = session.record()
                bag.write_answer(t_ns, msg.header, out.tau, record, joints)
                summary.samples += 1
                summary._whatif[_key(msg.header.stamp)] = tuple(record[i] for i in tau_at)
    except ReaderError as exc:
        raise WhatIfError(f'{reader.paths[0]}: truncated or damaged ({exc}); '
                          'try asrc_recover') from None
    finally:
        bag.writer.close()
    summary.rejected = session.rejected
    summary.finish()
    return summary


def recorded_parameters(bag: Path) -> dict[str, dict[str, Any]]:
    """Return the recorded run's own parameters (stored by ``asrc_recorder``).

    In metadata.yaml.
    """
    from ..core.config.schema import CONTROLLER
    try:
        stored = recorded_params(read_metadata(bag)) if (bag / 'metadata.yaml').is_file() \
            else {}
    except BagError as exc:
        raise WhatIfError(str(exc)) from None
    if 'asrc_controller' not in stored:
        raise WhatIfError(f'{bag}: no recorded asrc_controller parameters; give --params-file '
                          'FILE (e.g. asrc1)')
    names = {spec.name for spec in CONTROLLER}
    return {'asrc_controller': {k: v for k, v in stored['asrc_controller'].items()
                                if k in names},
            'asrc_simulator': dict(stored.get('asrc_simulator', {}))}
