"""Bag tier: a SIGKILLed recorder loses at most its last second; ``agas bag recover`` repairs it.

The fake drop publishes 200 steps/s (1200 messages/s) from its own process and logs the
wall time of every send; the recorder is killed with SIGKILL mid-run.
"""

from __future__ import annotations

import os
from pathlib import Path
import signal
import time

from agas_common.conventions import qualified
from agas_tools import cli
from agas_tools.bag import has_summary, scan
from mcap.exceptions import McapError
from mcap.reader import make_reader
import pytest
from rosbags.highlevel import AnyReader, AnyReaderError
from support.bags import read_sent_log, read_with_mcap, read_with_rosbags, stamp_of
from support.recording import poll, start_fake_drop, start_recorder

RUN_BEFORE_KILL_S = 2.5
MAX_LOSS_S = 1.0


def mcap_summary(path: Path) -> object | None:
    """Return the summary mcap's default (seeking) reader finds (None: none, or unreadable)."""
    with open(path, 'rb') as stream:
        try:
            return make_reader(stream).get_summary()
        except McapError:
            return None


def test_sigkill_loses_at_most_the_last_second_and_recover_rebuilds_the_bag(
        ros_sandbox, tmp_path, capsys):
    bag, log, repaired = tmp_path / 'killed.mcap', tmp_path / 'sent.jsonl', tmp_path / 'ok.mcap'
    recorder = start_recorder(ros_sandbox, bag)
    publisher = start_fake_drop(ros_sandbox, log, steps=100_000, rate_hz=200.0)

    def publishing_for_s() -> float:
        sent, _done = read_sent_log(log)
        return sent[-1].sent_s - sent[0].sent_s if sent else 0.0

    poll(lambda: publishing_for_s() >= RUN_BEFORE_KILL_S, 30.0,
         f'the fake drop to publish for {RUN_BEFORE_KILL_S} s', watch=(recorder, publisher))
    killed_at_s = time.time()
    os.kill(recorder.pid, signal.SIGKILL)
    poll(lambda: recorder.poll() is not None, 5.0, 'the killed recorder to exit')
    assert recorder.poll() == -signal.SIGKILL
    publisher.stop(timeout_s=3.0)
    sent, _done = read_sent_log(log)

    # The killed file has no summary: the default readers refuse it or find no index.
    assert not has_summary(bag)
    assert mcap_summary(bag) is None
    with pytest.raises(AnyReaderError):
        AnyReader([bag]).open()

    assert cli.main(['bag', 'recover', str(bag), str(repaired)]) == 0
    report = capsys.readouterr().out
    recovered = read_with_mcap(repaired)
    assert f'recovered {len(recovered)} messages on 7 topics' in report

    # Complete now: indexed, and rosbags reads the same messages.
    assert has_summary(repaired)
    assert len(read_with_rosbags(repaired)) == len(recovered)

    keys = {(topic, stamp_of(decoded)) for topic, _log, _pub, decoded in recovered}
    sent_keys = {(qualified(s.topic), s.stamp_ns) for s in sent}
    assert keys <= sent_keys, 'the recovered bag holds messages nobody sent'
    before_kill = [s for s in sent if s.sent_s < killed_at_s]
    lost = [s for s in before_kill if (qualified(s.topic), s.stamp_ns) not in keys]
    oldest_lost_s = max((killed_at_s - s.sent_s for s in lost), default=0.0)
    print(f'SIGKILL after {RUN_BEFORE_KILL_S} s at 1200 msg/s: recovered {len(recovered)}, '
          f'lost {len(lost)} of {len(before_kill)} messages sent before the kill, '
          f'the oldest sent {oldest_lost_s:.3f} s before it')
    assert oldest_lost_s <= MAX_LOSS_S

    # Same channels (QoS, type hash) and metadata (agas_run) as the recorder wrote.
    original, rebuilt = scan(bag), scan(repaired)
    assert {c.topic: c.metadata for c in original.channels.values()} == \
        {c.topic: c.metadata for c in rebuilt.channels.values()}
    assert {s.name: s.data for s in original.schemas.values()} == \
        {s.name: s.data for s in rebuilt.schemas.values()}
    run = {m.name: m.metadata for m in rebuilt.metadata}['agas_run']
    assert run == {m.name: m.metadata for m in original.metadata}['agas_run']
    assert run['seed'] == '42'
