"""Bag-tier fixtures: one recorded fake drop shared by the tests of the session."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

from agas_tools.processes import acquire_domain_id
import pytest
from support.bags import read_sent_log, Sent
from support.recording import poll, start_fake_drop, start_recorder
from support.ros import RosSandbox


@dataclass(frozen=True)
class RecordedDrop:
    """A fake drop recorded with stop_when_landed."""

    bag: Path
    sent: list[Sent]
    recorder_exit_code: int
    recorder_log: str


@pytest.fixture(scope='session')
def recorded_drop(tmp_path_factory: pytest.TempPathFactory) -> Iterator[RecordedDrop]:
    """Record the 200-step fake drop (100 steps/s) until the recorder stops by itself."""
    work = tmp_path_factory.mktemp('recorded_drop')
    bag, log = work / 'drop.mcap', work / 'sent.jsonl'
    lease = acquire_domain_id()
    sandbox = RosSandbox(lease.domain_id, work)
    try:
        recorder = start_recorder(sandbox, bag, stop_when_landed=True)
        publisher = start_fake_drop(sandbox, log, steps=200, rate_hz=100.0)
        poll(lambda: recorder.poll() is not None, 40.0,
             'the recorder to stop by itself after the landing', watch=(publisher,))
        code = recorder.poll()
        assert code is not None
        sent, done = read_sent_log(log)
        assert done, f'the fake drop did not finish:\n{publisher.log_tail()}'
        tail = recorder.log_tail(50)
    finally:
        sandbox.stop_all()
        lease.release()
    yield RecordedDrop(bag, sent, int(code), tail)
