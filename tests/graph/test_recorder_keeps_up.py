"""Node-graph tier: at the default ``--rate 0`` the graph never runs ahead of its recording.

``agas sitl --record`` has the plant wait for the recorder's acknowledgement of each step
(the recorder's ``ack_topic``, the plant's ``step_ack_topic``). A recorder SIGKILLed
mid-drop therefore loses at most one step (1 s) of sim time: the recovered bag holds every
loop stream up to one control period before where the plant was when it stopped (the
plant logs that step when the supervisor stops it).
"""

from __future__ import annotations

import os
from pathlib import Path
import re
import signal
import time

from agas_common.conventions import (
    NAMESPACE,
    qualified,
    TOPIC_CLOCK,
    TOPIC_FIX,
    TOPIC_HEADING,
    TOPIC_RISER_COMMAND,
    TOPIC_STATUS,
    TOPIC_TRUTH,
)
from agas_tools import cli
import pytest
from support.bags import read_with_mcap, stamp_of
from support.graph import SitlProcess

MAX_LOSS_S = 1.0
KILL_AFTER_BYTES = 1_000_000
"""SIGKILL the recorder once its bag has this much (near t = 115 s of the 194 s of seed 9)."""
LOOP_TOPICS = (TOPIC_CLOCK, TOPIC_TRUTH, TOPIC_FIX, TOPIC_HEADING, TOPIC_RISER_COMMAND,
               TOPIC_STATUS)
_STOPPED = re.compile(r'stopped at step (\d+) \(t ([\d.]+) s\)')


def test_a_sigkilled_recorder_loses_at_most_one_second_of_sim_time(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """SIGKILL the recorder near t = 115 s: every step stream recovered to 1 s before."""
    bag, repaired, run = tmp_path / 'drop.mcap', tmp_path / 'recovered.mcap', tmp_path / 'run'
    sitl = SitlProcess('--seed', '9', '--record', str(bag), '--run-dir', str(run),
                       cwd=tmp_path)
    try:
        sitl.wait_for_line(r'started plant_simulator', timeout_s=60.0)
        deadline = time.monotonic() + 60.0
        while not (bag.exists() and bag.stat().st_size >= KILL_AFTER_BYTES):
            assert sitl.popen.poll() is None, 'agas sitl ended before the kill'
            assert time.monotonic() < deadline, f'the bag did not reach {KILL_AFTER_BYTES} B'
            time.sleep(0.005)  # polling the file size (the condition), not a stand-in
        os.kill(sitl.pids['bag_recorder'], signal.SIGKILL)
    except BaseException:
        sitl.kill()
        raise
    code, out, err = sitl.finish(timeout_s=30.0)
    assert code == 1 and 'bag_recorder' in err and 'SIGKILL' in err, out + err

    stopped = _STOPPED.search((run / 'logs' / 'plant_simulator.log').read_text())
    assert stopped is not None, 'the plant did not log where it stopped'
    plant_t_s = float(stopped.group(2))
    assert 'touchdown' not in out and plant_t_s < 150.0, 'the kill was not mid-drop'

    assert cli.main(['bag', 'recover', str(bag), str(repaired)]) == 0
    capsys.readouterr()
    loop = {qualified(topic, NAMESPACE): topic for topic in LOOP_TOPICS}
    last_s = dict.fromkeys(LOOP_TOPICS, 0.0)
    for topic, _log, _pub, decoded in read_with_mcap(repaired):
        if topic in loop:
            last_s[loop[topic]] = max(last_s[loop[topic]], stamp_of(decoded) / 1e9)
    lost = {topic: plant_t_s - last for topic, last in last_s.items()}
    print(f'plant stopped at t {plant_t_s:.1f} s; sim time lost per stream: {lost}')
    assert max(lost.values()) <= MAX_LOSS_S, lost
