"""Helpers for tests over real DDS: a private domain, node processes, bounded spinning."""

from __future__ import annotations

import itertools
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import rclpy
import yaml
from rclpy.executors import SingleThreadedExecutor

# one ROS_DOMAIN_ID per test (and per pytest process), so runs never cross
_DOMAINS = itertools.count(20 + (os.getpid() % 8) * 20)


class RosSession:
    """A private domain: an rclpy context for the test and a launcher for node processes."""

    @staticmethod
    def next_domain() -> int:
        """A domain id no other test of this run uses."""
        return next(_DOMAINS)

    def __init__(self) -> None:
        self.domain = self.next_domain()
        self.env = dict(os.environ, ROS_DOMAIN_ID=str(self.domain),
                        ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=self.domain)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.node = rclpy.create_node(f'test_{self.domain}', context=self.context)
        self.executor.add_node(self.node)
        self.procs: list[subprocess.Popen] = []
        self._tmp = tempfile.TemporaryDirectory(prefix='asrc_test_')

    def params_file(self, params: dict) -> Path:
        path = Path(self._tmp.name) / f'params_{len(self.procs)}.yaml'
        path.write_text(yaml.safe_dump(
            {node: {'ros__parameters': values} for node, values in params.items()}))
        return path

    def launch(self, module: str, params: dict | None = None) -> subprocess.Popen:
        cmd = [sys.executable, '-m', module]
        if params:
            cmd += ['--ros-args', '--params-file', str(self.params_file(params))]
        log = open(Path(self._tmp.name) / f'{module}.{len(self.procs)}.log', 'w')
        proc = subprocess.Popen(cmd, env=self.env, stdout=log, stderr=subprocess.STDOUT)
        proc.log_path = log.name  # type: ignore[attr-defined]
        self.procs.append(proc)
        return proc

    def spin_until(self, predicate, timeout: float, what: str) -> None:
        """Spin until ``predicate()``; fail with ``what`` after ``timeout`` seconds."""
        deadline = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > deadline:
                logs = ''.join(Path(p.log_path).read_text()[-800:] for p in self.procs)
                raise AssertionError(f'timed out after {timeout:g} s waiting for {what}\n{logs}')
            self.executor.spin_once(timeout_sec=0.02)

    def spin_for(self, seconds: float) -> None:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.01)

    def call(self, make_future, what: str = 'a service reply', attempts: int = 4,
             timeout: float = 3.0):
        """
        A service call, sent again if no reply comes within ``timeout``.

        Fast DDS drops a reply whose response writer has not yet matched the client ("failed
        to send response (timeout): client will not receive response"), which happens right
        after discovery; a second request, once matching is complete, is answered.
        """
        for _ in range(attempts):
            future = make_future()
            deadline = time.monotonic() + timeout
            while not future.done() and time.monotonic() < deadline:
                self.executor.spin_once(timeout_sec=0.02)
            if future.done():
                return future.result()
            future.cancel()
        raise AssertionError(f'no reply to {what} after {attempts} attempts')

    def close(self) -> None:
        for proc in self.procs:
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        for proc in self.procs:
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
        self._tmp.cleanup()
