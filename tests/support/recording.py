"""Start the recorder and the fake drop as processes of a sandbox, and wait on conditions."""

from __future__ import annotations

from pathlib import Path
import time
from typing import Any, Callable

from agas_tools.processes import ManagedProcess
from agas_tools.recorder_node import recorder_arguments
import pytest
from support.ros import RosSandbox, wait_for

FAKE_DROP = Path(__file__).resolve().parent / 'fake_drop.py'
RUN = {'seed': 42, 'parameters': {'control_period_s': 1.0, 'dt_s': 0.05},
       'scenario': 'fake drop'}


def poll(condition: Callable[[], bool], timeout_s: float, what: str,
         watch: tuple[ManagedProcess, ...] = ()) -> None:
    """Wait for ``condition`` (checked every 50 ms); fail early if a watched process died."""
    def check() -> bool:
        for proc in watch:
            if proc.poll() is not None and not condition():
                pytest.fail(f'{proc.name} exited with {proc.poll()} while waiting for '
                            f'{what}:\n{proc.log_tail()}')
        return condition()

    wait_for(check, timeout_s, spin=lambda: time.sleep(0.05), what=what)


def start_recorder(sandbox: RosSandbox, bag: Path, **options: Any) -> ManagedProcess:
    """Start the recorder node as its own process."""
    return sandbox.start_python('recorder', '-m', 'agas_tools.recorder_node',
                                *recorder_arguments(bag, run=RUN, use_sim_time=True,
                                                    **options))


def start_fake_drop(sandbox: RosSandbox, log: Path, steps: int, rate_hz: float
                    ) -> ManagedProcess:
    """Start the fake drop publisher as its own process."""
    return sandbox.start_python('fake_drop', str(FAKE_DROP), '--log', str(log),
                                '--steps', str(steps), '--rate-hz', str(rate_hz))
