"""Foxglove tier: Foxglove's own readers (node) decode everything we write and stream.

One drop is flown with ``agas sitl --record --foxglove`` for the module while Foxglove's
WebSocket client (``@foxglove/ws-protocol``) watches the live server; then every message
of the fresh bag, of the committed sample, of ``agas bag recover`` output and of an
``agas replay --out`` bag is decoded with ``@mcap/core``, ``@foxglove/rosmsg`` and
``@foxglove/rosmsg2-serialization`` (tools/foxglove-check, pinned by its lock file).
"""

from __future__ import annotations

from dataclasses import dataclass
import os
from pathlib import Path
import socket
import subprocess
import sys
from typing import Any

from agas_common.conventions import qualified, RECORDED_TOPICS
from agas_tools.processes import ManagedProcess
import pytest
from support.foxglove import check_bags, live_report, start_live_check
from support.recording import poll

ROOT = Path(__file__).resolve().parents[2]
SAMPLE = ROOT / 'bags' / 'sample_drop.mcap'
SEED = 2
RATE = 25.0
"""Sim seconds per wall second of the watched drop: about 6 s of flight to watch."""
RUN_TIMEOUT_S = 180.0
EXPECTED_TOPICS = sorted(qualified(t) for t in RECORDED_TOPICS)


def free_port() -> int:
    """A TCP port nobody listens on now (the OS picks it)."""
    with socket.socket() as sock:
        sock.bind(('127.0.0.1', 0))
        return int(sock.getsockname()[1])


@dataclass(frozen=True)
class WatchedDrop:
    """A drop recorded and streamed live, and what Foxglove's client saw of it."""

    bag: Path
    work: Path
    live: dict[str, Any]
    live_code: int


@pytest.fixture(scope='module')
def watched_drop(tmp_path_factory: pytest.TempPathFactory) -> WatchedDrop:
    """Fly drop SEED recorded and on a Foxglove server, with Foxglove's client connected."""
    work = tmp_path_factory.mktemp('watched_drop')
    bag, port = work / 'drop.mcap', free_port()
    live_log = work / 'live.jsonl'
    client = start_live_check(f'ws://127.0.0.1:{port}', EXPECTED_TOPICS, RUN_TIMEOUT_S,
                              live_log)
    sitl = ManagedProcess('agas_sitl', [sys.executable, '-m', 'agas_tools.cli', 'sitl',
                                        '--seed', str(SEED), '--record', str(bag),
                                        '--foxglove', '--foxglove-port', str(port),
                                        '--rate', str(RATE), '--run-dir', str(work / 'run')],
                          dict(os.environ), log_path=work / 'sitl.log')
    try:
        poll(lambda: sitl.poll() is not None, RUN_TIMEOUT_S, 'agas sitl to land')
        assert sitl.poll() == 0, sitl.log_tail(30)
        poll(lambda: client.poll() is not None, RUN_TIMEOUT_S,
             "Foxglove's client to decode every topic")
    finally:
        sitl.stop()
        if client.poll() is None:
            client.kill()
        client.wait(timeout=10.0)
    return WatchedDrop(bag, work, live_report(live_log), int(client.returncode))


def assert_fully_decoded(report: dict[str, Any], topics: list[str]) -> None:
    """Every message decoded, and each of ``topics`` has some."""
    assert report['errors'] == [], report['errors']
    assert report['messages'] > 0
    assert report['decoded'] == report['messages']
    empty = [t for t in topics if report['topics'].get(t, {}).get('decoded', 0) == 0]
    assert empty == [], f'no decoded message on {empty}'


def test_foxglove_client_decodes_every_topic_of_the_live_server(watched_drop):
    live = watched_drop.live
    assert watched_drop.live_code == 0, live
    assert live['missing'] == [] and live['errors'] == [], live
    for topic in EXPECTED_TOPICS:
        channel = live['channels'][topic]
        assert (channel['encoding'], channel['schemaEncoding']) == ('cdr', 'ros2msg'), topic
        assert channel['type'] == RECORDED_TOPICS[
            next(t for t in RECORDED_TOPICS if qualified(t) == topic)][0]
    assert live['time_messages'] > 0, 'no sim time broadcast (time capability)'


def test_foxglove_decodes_every_message_of_a_fresh_sitl_bag(watched_drop):
    (report,) = check_bags(watched_drop.bag)
    assert_fully_decoded(report, EXPECTED_TOPICS)


def test_foxglove_decodes_every_message_of_the_sample_bag():
    (report,) = check_bags(SAMPLE)
    assert_fully_decoded(report, EXPECTED_TOPICS)


def agas(*args: str | Path) -> subprocess.CompletedProcess[str]:
    """Run the ``agas`` command line as its own process, as a user does."""
    return subprocess.run([sys.executable, '-m', 'agas_tools.cli', *map(str, args)],
                          capture_output=True, text=True, timeout=RUN_TIMEOUT_S)


def test_foxglove_decodes_every_message_of_a_recovered_bag(watched_drop, tmp_path):
    """A recorder killed mid-drop: the file is cut; `agas bag recover` rebuilds it."""
    data = watched_drop.bag.read_bytes()
    cut = tmp_path / 'cut.mcap'
    cut.write_bytes(data[:len(data) * 2 // 3])
    recovered = tmp_path / 'recovered.mcap'
    result = agas('bag', 'recover', cut, recovered)
    assert result.returncode == 0, result.stdout + result.stderr
    full, rebuilt = check_bags(watched_drop.bag, recovered)
    assert_fully_decoded(rebuilt, [])
    assert 0 < rebuilt['messages'] < full['messages']


def test_foxglove_decodes_every_message_of_a_replayed_bag(watched_drop, tmp_path):
    out = tmp_path / 'replayed.mcap'
    result = agas('replay', watched_drop.bag, '--check', '--out', out)
    assert result.returncode == 0, result.stdout + result.stderr
    (report,) = check_bags(out)
    assert_fully_decoded(report, [])
    assert report['messages'] > 0
