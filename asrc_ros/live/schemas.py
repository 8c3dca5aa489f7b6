"""
The live view's message types, as ROS 2 ``.msg`` texts, in a rosbags typestore.

``asrc_ros/msg/Tracking`` and ``asrc_ros/msg/LawSignals`` are generated from a controller's
record (``~/state``'s names): one field per joint label and per law signal, so a plot names
``/live/tracking.e_r`` or ``/live/law.gamma``. ROS 2 field names are lower case (rosidl's
pattern, which Foxglove's and mcap's parsers enforce): ASMC's gain ``K`` is the field ``k``.
``asrc_ros/msg/ParameterChange`` is fixed; ``foxglove_msgs`` are Foxglove's
(:mod:`~asrc_ros.live.foxglove_msgs`). Every message has a ``std_msgs/Header`` or Foxglove's
timestamps, stamped with its sample's stamp. ROS-free.
"""

from __future__ import annotations

import re
from typing import Sequence

from .foxglove_msgs import MSGS as FOXGLOVE_MSGS

__all__ = ['TRACKING', 'LAW', 'CHANGE', 'FRAMES', 'SCENE', 'field_name', 'tracking_msg',
           'law_msg', 'CHANGE_MSG', 'TRACKING_FIGURES', 'Types']

TRACKING = 'asrc_ros/msg/Tracking'
LAW = 'asrc_ros/msg/LawSignals'
CHANGE = 'asrc_ros/msg/ParameterChange'
FRAMES = 'foxglove_msgs/msg/FrameTransforms'
SCENE = 'foxglove_msgs/msg/SceneUpdate'

#: rosidl's field names
_FIELD = re.compile(r'^(?!.*__)(?!.*_$)[a-z][a-z0-9_]*$')

#: the per-joint fields of a Tracking message, by group (``e_r``, ``e_dot_r``, ``tau_r`` ...)
TRACKING_JOINT = ('e', 'e_dot', 'tau')
#: its fields after the per-joint ones: the sample's, then the window's (monitor.Figures)
TRACKING_FIGURES = (
    ('float64', 'norm_e', '||e|| [rad]'),
    ('float64', 'norm_tau', '||tau|| [N m]'),
    ('float64', 'e_p', "the reference point's distance from the desired one [m] (NaN: no "
                       'mobile base)'),
    ('float64', 'window', 'seconds the figures below span'),
    ('uint32', 'window_samples', ''),
    ('float64', 'rms_ep', 'RMS E_p over the window [m]'),
    ('float64', 'rms_e', 'RMS ||e|| [rad]'),
    ('float64', 'rms_tau', 'RMS ||tau|| [N m]'),
    ('float64', 'max_tau', 'largest ||tau|| [N m]'),
    ('float64', 'saturated', 'share of samples clipped to torque_limit'),
    ('float64', 'projected', 'share of samples with an adaptive gain at its bound'),
    ('float64', 'switching_hz', "the law's branch changes per second"),
    ('uint32', 'skipped', 'samples skipped (faster than rate_hz)'),
    ('uint32', 'rejected', 'samples refused'),
)

CHANGE_MSG = """\
std_msgs/Header header
# the node's fully qualified name and the parameter's
string node
string name
# its ROS type: bool, integer, double, string, byte_array, ..., not set (deleted)
string type
# as text ('': not known)
string old_value
string new_value
# the values as numbers (NaN: not a number, or not known), for a plot
float64 old_value_double
float64 new_value_double
# who set it: "foxglove client <id>" (through asrc_live), else "parameter service"
string who
# the Foxglove client's id (-1: not through asrc_live)
int32 client_id
"""


def field_name(signal: str) -> str:
    """Return a signal's name as a ROS 2 field name (lower case, ``[a-z][a-z0-9_]*``)."""
    name = re.sub(r'_+', '_', re.sub(r'[^a-z0-9_]', '_', signal.lower())).strip('_')
    if not name or not name[0].isalpha():
        name = f's_{name}'.rstrip('_')
    assert _FIELD.match(name), name
    return name


def _fields(names: Sequence[str]) -> list[str]:
    """Return the field names of ``names``, a clash made unique by a suffix."""
    out: list[str] = []
    for name in names:
        field, k = field_name(name), 1
        while field in out:
            k += 1
            field = f'{field_name(name)}_{k}'
        out.append(field)
    return out


def tracking_msg(labels: Sequence[str]) -> str:
    """Return the ``Tracking`` .msg text for joints labelled ``labels`` (``r, l``; ``1, 2``)."""
    lines = ['std_msgs/Header header', "# the controller's time [s]", 'float64 t',
             '# per joint: e [rad], e_dot [rad/s], tau [N m]']
    lines += [f'float64 {field_name(f"{g}_{x}")}' for g in TRACKING_JOINT for x in labels]
    for kind, name, doc in TRACKING_FIGURES:
        lines += [f'# {doc}'] if doc else []
        lines.append(f'{kind} {name}')
    return '\n'.join(lines) + '\n'


def law_msg(names: Sequence[str]) -> str:
    """Return the ``LawSignals`` .msg text of the law's signals ``names``."""
    return '\n'.join(['std_msgs/Header header', "# the law's signals, in its units",
                      *(f'float64 {f}' for f in _fields(names))]) + '\n'


def law_fields(names: Sequence[str]) -> list[str]:
    """Return the field names :func:`law_msg` gives ``names``, in order."""
    return _fields(names)


class Types:
    """
    A rosbags typestore (ROS 2 Jazzy's) with Foxglove's and this package's types.

    :meth:`use` (re)defines ``Tracking`` and ``LawSignals``: a typestore cannot hold two
    definitions of a name, so new ones take a new store (a controller restarted with another
    law). ``msgdef(name)`` is the ros2msg text with its dependencies, as MCAP and Foxglove's
    schemas want it.
    """

    def __init__(self) -> None:
        self._texts: dict[str, str] = {**FOXGLOVE_MSGS, CHANGE: CHANGE_MSG}
        self._defs: dict[str, str] = {}
        self._build()

    def _build(self) -> None:
        from rosbags.typesys import Stores, get_types_from_msg, get_typestore
        store = get_typestore(Stores.ROS2_JAZZY)
        types: dict = {}
        for name, text in self._texts.items():
            types.update(get_types_from_msg(text, name))
        store.register(types)
        self.store = store
        self._defs = {}

    def use(self, definitions: dict[str, str]) -> bool:
        """Define the types ``name -> .msg text``; return whether anything changed."""
        if all(self._texts.get(name) == text for name, text in definitions.items()):
            return False
        self._texts.update(definitions)
        self._build()
        return True

    def msgdef(self, name: str) -> str:
        """Return the ros2msg definition of ``name`` with its dependencies."""
        text = self._defs.get(name)
        if text is None:
            text = self._defs[name] = self.store.generate_msgdef(name, ros_version=2)[0]
        return text

    def text(self, name: str) -> str:
        """Return the .msg text ``name`` was defined with."""
        return self._texts[name]
