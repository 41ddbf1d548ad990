"""Benchmark: bag recorder throughput and what a SIGKILL loses (prints its figures).

Runs the recorder node and the fake drop (tests/support/fake_drop.py, 6 small messages
per step) as processes on a private ROS domain, at ``--rate-hz`` steps per second for
``--seconds``, then either stops the recorder with SIGINT (throughput: messages recorded
of those sent) or, with ``--kill``, with SIGKILL (messages lost and the age of the oldest
lost one). Run:
    source scripts/env.sh && python benchmarks/bench_recorder.py [--rate-hz 350] [--kill]
"""

from __future__ import annotations

import argparse
from pathlib import Path
import signal
import sys
import tempfile
import time

from agas_common.conventions import qualified
from agas_tools.bag import read_messages, recover
from agas_tools.processes import acquire_domain_id, isolated_ros_env, ManagedProcess
from agas_tools.recorder_node import recorder_arguments

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'tests'))
from support.bags import read_sent_log  # noqa: E402


def cpu_s(pid: int) -> float:
    """User + system CPU time of a live process, s."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / 100.0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n', 1)[0])
    parser.add_argument('--rate-hz', type=float, default=350.0, help='steps per second')
    parser.add_argument('--seconds', type=float, default=5.0)
    parser.add_argument('--kill', action='store_true', help='SIGKILL instead of SIGINT')
    args = parser.parse_args()
    work = Path(tempfile.mkdtemp(prefix='bench_recorder_'))
    bag, log = work / 'bench.mcap', work / 'sent.jsonl'
    with acquire_domain_id() as lease:
        env = isolated_ros_env(lease.domain_id)
        recorder = ManagedProcess('recorder', [sys.executable, '-m', 'agas_tools.recorder_node',
                                               *recorder_arguments(bag, use_sim_time=True)],
                                  env, log_path=work / 'recorder.log')
        steps = int(args.rate_hz * args.seconds)
        publisher = ManagedProcess('fake_drop', [
            sys.executable, str(ROOT / 'tests' / 'support' / 'fake_drop.py'), '--log', str(log),
            '--steps', str(steps * 10), '--rate-hz', str(args.rate_hz)], env,
            log_path=work / 'fake_drop.log')
        try:
            deadline = time.monotonic() + 30.0 + args.seconds
            while time.monotonic() < deadline:
                sent, _ = read_sent_log(log)
                if sent and sent[-1].sent_s - sent[0].sent_s >= args.seconds:
                    break
                time.sleep(0.05)
            cpu = cpu_s(recorder.pid)
            stopped_at = time.time()
            if args.kill:
                recorder.popen.send_signal(signal.SIGKILL)
                recorder.popen.wait()
            else:
                publisher.stop()
                recorder.stop(timeout_s=10.0)
        finally:
            publisher.stop()
            recorder.stop()
    sent, _ = read_sent_log(log)
    sent = [s for s in sent if s.sent_s < stopped_at]
    span = sent[-1].sent_s - sent[0].sent_s
    if args.kill:
        recovered_path = work / 'recovered.mcap'
        recover(bag, recovered_path)
        bag = recovered_path
    keys = {(m.topic, m.publish_time_ns) for m in read_messages(bag)}
    lost = [s for s in sent if (qualified(s.topic), s.stamp_ns) not in keys]
    print(f'sent {len(sent)} messages in {span:.2f} s ({len(sent) / span:.0f} msg/s); '
          f'recorded {len(sent) - len(lost)}; recorder CPU {cpu:.2f} s '
          f'({100 * cpu / span:.0f} % of one core, incl. start-up)')
    if args.kill:
        oldest = max((stopped_at - s.sent_s for s in lost), default=0.0)
        print(f'SIGKILL: lost {len(lost)} messages, the oldest sent {oldest:.3f} s before it')
    print(f'files in {work}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
