"""Isolated ROS 2 contexts and processes for tests.

Each test that touches ROS gets its own ROS_DOMAIN_ID (a lock held for the test)
and localhost-only discovery; every process it starts is stopped, by pid, at the
end of the test, and the test checks that the pid is gone.
"""

from __future__ import annotations

from pathlib import Path
import sys
import time
from typing import Callable, Iterator

from agas_tools.processes import (
    acquire_domain_id,
    isolated_ros_env,
    ManagedProcess,
    pid_alive,
    ros_environ,
)
import pytest


class RosSandbox:
    """An isolated domain plus the processes started in it."""

    def __init__(self, domain_id: int, log_dir: Path) -> None:
        self.domain_id = domain_id
        self.env = isolated_ros_env(domain_id)
        self.log_dir = log_dir
        self.processes: list[ManagedProcess] = []

    def start(self, name: str, cmd: list[str]) -> ManagedProcess:
        proc = ManagedProcess(name, cmd, self.env, log_path=self.log_dir / f'{name}.log')
        self.processes.append(proc)
        return proc

    def start_python(self, name: str, *args: str) -> ManagedProcess:
        return self.start(name, [sys.executable, *args])

    def stop_all(self) -> None:
        for proc in self.processes:
            proc.stop(timeout_s=3.0)
        for proc in self.processes:
            assert not pid_alive(proc.pid), f'{proc.name} (pid {proc.pid}) survived its test'


@pytest.fixture
def ros_sandbox(tmp_path: Path) -> Iterator[RosSandbox]:
    """A private ROS domain for one test; also sets it for rclpy in the test process."""
    lease = acquire_domain_id()
    sandbox = RosSandbox(lease.domain_id, tmp_path)
    try:
        with ros_environ(sandbox.env, ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE')):
            try:
                yield sandbox
            finally:
                sandbox.stop_all()
    finally:
        lease.release()


def wait_for(condition: Callable[[], bool], timeout_s: float, spin: Callable[[], None],
             what: str) -> None:
    """Spin until condition() holds; fail with ``what`` after timeout_s."""
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            pytest.fail(f'timed out after {timeout_s} s waiting for {what}')
        spin()
