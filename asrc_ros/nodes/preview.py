r"""
The controller's ``~/preview``: what candidate values would do, before they are set.

A ``rcl_interfaces/srv/SetParameters`` service, so ``ros2 service call`` and any parameter
client can ask::

    ros2 service call /asrc_controller/preview rcl_interfaces/srv/SetParameters \
      "{parameters: [{name: asrc.varpi, value: {type: 3, double_value: 0.1}}]}"

The values are checked as ``ros2 param set`` checks them (the same refusal, word for word) and
never set. From the state after the controller's last sample it predicts the next
``preview.horizon`` seconds on a plant model (:mod:`asrc_ros.core.loop.preview`), with the
candidate values and with the current ones, and answers one line (every result ``successful``, the
line its ``reason``): the predicted RMS E_p (or ``||e||``), RMS and largest ``||tau||``, the share
of saturated samples, the torques' sign changes per second. Both predicted paths go out on
``~/preview/current`` and ``~/preview/candidate`` (nav_msgs/Path: a mobile base's reference point
in ``odom``, an arm's tip in ``base_link``), for the live view.

A request never holds up a control sample: a hidden node of the controller's process
(``_<controller>_preview``, which ``ros2 node list`` shows with ``--all``) serves it on an
executor and a thread of its own; the controller's state is copied between two samples; the
predictions run in a child process at a lower priority (``nice`` 10), started by the first
request, which also serializes the paths (:mod:`asrc_ros.predictor`).
"""

from __future__ import annotations

import threading

import rclpy
from nav_msgs.msg import Path
from rcl_interfaces.msg import SetParametersResult
from rcl_interfaces.srv import SetParameters
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.parameter import Parameter

from .. import contract as c
from ..core.params.errors import AsrcError
from ..core.loop.preview import summary
from ..predictor import Predictor
from .common import WRITER_QOS

__all__ = ['PreviewServer']


class PreviewServer:
    """``~/preview`` of ``controller`` (an :class:`~asrc_ros.nodes.controller.AsrcController`)."""

    def __init__(self, controller) -> None:
        self._ctrl = controller
        name = controller.get_name()
        fqn = controller.get_fully_qualified_name()
        # a node of its own, not remapped by the process's arguments (__node would rename
        # it as the controller), on an executor and a thread of its own
        self._node = rclpy.create_node(f'_{name}_preview', namespace=controller.get_namespace(),
                                       context=controller.context, use_global_arguments=False,
                                       start_parameter_services=False)
        self._paths = {which: self._node.create_publisher(
            Path, f'{fqn}/{t.name[2:]}', WRITER_QOS[t.qos])
            for which, t in zip(('current', 'candidate'), c.PREVIEW_PATHS)}
        self._service = self._node.create_service(SetParameters, f'{fqn}/{c.PREVIEW[2:]}',
                                                  self._on_request)
        self._predictor = Predictor()
        self._executor = SingleThreadedExecutor(context=controller.context)
        self._executor.add_node(self._node)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, name='preview', daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop.is_set() and self._ctrl.context.ok():
            try:
                self._executor.spin_once(timeout_sec=0.1)
            except (KeyboardInterrupt, ExternalShutdownException):
                break
            except Exception:               # noqa: BLE001 - the context went down under us
                if self._stop.is_set() or not self._ctrl.context.ok():
                    break
                raise

    def _on_request(self, request, response):
        params = [Parameter.from_parameter_msg(p) for p in request.parameters]
        n = max(1, len(params))
        try:
            job = self._ctrl.preview_job(params)
        except AsrcError as exc:
            return self._answer(response, n, False, str(exc))
        if isinstance(job, SetParametersResult):          # refused, as ros2 param set would
            return self._answer(response, n, False, job.reason)
        (state, t, stamp), model, horizon, candidate, mobile = job
        try:
            reply = self._predictor.predict(state, model, horizon, candidate,
                                            'odom' if mobile else 'base_link')
        except OSError as exc:
            return self._answer(response, n, False, f'preview: cannot start its process: {exc}')
        except AsrcError as exc:
            return self._answer(response, n, False, f'preview failed: {exc}')
        asked = ', '.join(f'{p.name}={p.value}' for p in params)
        line = (f'preview from t = {t:.3f} s (stamp {stamp // 10 ** 9}.'
                f'{stamp % 10 ** 9:09d}), {horizon:g} s ahead on {model["plant"]}: ')
        if reply.candidate is not None:
            line += f'{asked} -> {summary(reply.candidate, mobile)}; '
        line += f'current -> {summary(reply.current, mobile)}'
        self._paths['current'].publish(reply.current_path)      # serialized by the worker
        if reply.candidate_path is not None:
            self._paths['candidate'].publish(reply.candidate_path)
        return self._answer(response, n, True, line)

    @staticmethod
    def _answer(response, n: int, ok: bool, reason: str):
        response.results = [SetParametersResult(successful=ok, reason=reason)
                            for _ in range(n)]
        return response

    def close(self) -> None:
        """Stop the thread and the child process; destroy the node."""
        self._stop.set()
        self._thread.join(2.0)
        self._predictor.close()
        self._executor.remove_node(self._node)
        self._executor.shutdown(timeout_sec=0.5)
        self._node.destroy_node()
