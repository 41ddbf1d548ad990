"""Benchmark the sim time a SIGKILLed recorder loses (`agas sitl --record`, --rate 0).

The recorder is SIGKILLed mid-drop, with and without a busy core.

A recorder that falls behind the graph loses the sim time it has not yet written, so
the plant does not integrate past a step the recorder has not acknowledged (recorder
``ack_topic``, plant ``step_ack_topic``). For each case this runs
`agas sitl --seed S --record BAG`, SIGKILLs the recorder once the bag has KILL_AT bytes,
recovers the bag (`agas bag recover`), and prints, per loop stream, the sim time between
where the plant stopped (its log: "stopped at step k (t ...)") and the stream's last
message in the recovered bag. The busy core is one `yes > /dev/null` process, started
before the run and killed by its pid after it. Run:

    source scripts/env.sh && python benchmarks/bench_recorder_kill.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import contextlib
import os
from pathlib import Path
import re
import signal
import subprocess
import sys
import tempfile
import time
from typing import Any, Iterator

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
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

TOPICS = (TOPIC_CLOCK, TOPIC_TRUTH, TOPIC_FIX, TOPIC_HEADING, TOPIC_RISER_COMMAND,
          TOPIC_STATUS)
_STARTED = re.compile(r'started bag_recorder\s+pid (\d+)')
_STOPPED = re.compile(r'stopped at step (\d+) \(t ([\d.]+) s\)')


@contextlib.contextmanager
def busy_core(on: bool) -> Iterator[None]:
    """One `yes > /dev/null` for the duration (killed by its pid)."""
    loader = subprocess.Popen(['yes'], stdout=subprocess.DEVNULL) if on else None
    try:
        yield
    finally:
        if loader is not None:
            os.kill(loader.pid, signal.SIGKILL)
            loader.wait()


def stamp_s(decoded: Any) -> float:
    """Header stamp (or Clock value) of a decoded message, s."""
    stamp = decoded.clock if hasattr(decoded, 'clock') else decoded.header.stamp
    return stamp.sec + stamp.nanosec * 1e-9


def one_kill(seed: int, kill_at: int, work: Path) -> dict[str, float]:
    """Fly, kill the recorder at ``kill_at`` bytes of bag, recover; return the losses, s."""
    for old in work.glob('*'):
        if old.is_file():
            old.unlink()
    bag, repaired, run = work / 'drop.mcap', work / 'recovered.mcap', work / 'run'
    sitl = subprocess.Popen([sys.executable, '-m', 'agas_tools.cli', 'sitl', '--seed',
                             str(seed), '--record', str(bag), '--run-dir', str(run)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert sitl.stdout is not None
    pid = None
    for line in sitl.stdout:
        match = _STARTED.search(line)
        if match:
            pid = int(match.group(1))
            break
    if pid is None:
        raise SystemExit('the recorder did not start')
    while not (bag.exists() and bag.stat().st_size >= kill_at):
        if sitl.poll() is not None:
            raise SystemExit('the drop ended before the kill: lower --kill-at')
        time.sleep(0.002)
    os.kill(pid, signal.SIGKILL)
    sitl.communicate(timeout=60)
    stopped = _STOPPED.search((run / 'logs' / 'plant_simulator.log').read_text())
    if stopped is None:
        raise SystemExit('the plant did not log where it stopped')
    plant_t_s = float(stopped.group(2))
    subprocess.run([sys.executable, '-m', 'agas_tools.cli', 'bag', 'recover', str(bag),
                    str(repaired)], check=True, stdout=subprocess.DEVNULL)
    names = {qualified(t, NAMESPACE): t for t in TOPICS}
    last = dict.fromkeys(TOPICS, 0.0)
    with open(repaired, 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _schema, channel, _message, decoded in reader.iter_decoded_messages(
                topics=list(names)):
            topic = names[channel.topic]
            last[topic] = max(last[topic], stamp_s(decoded))
    return {'plant_t_s': plant_t_s, **{t: plant_t_s - v for t, v in last.items()}}


def main() -> None:
    """Run the cases and print the losses."""
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--seed', type=int, default=9)
    parser.add_argument('--repeat', type=int, default=3)
    parser.add_argument('--kill-at', type=int, default=1_000_000, metavar='BYTES')
    args = parser.parse_args()
    print(f'load average before: {" ".join(f"{x:.2f}" for x in os.getloadavg())} '
          f'({os.cpu_count()} cores); seed {args.seed}, SIGKILL at {args.kill_at} B of bag')
    print(f'{"busy core":>9} {"run":>3} | {"plant t":>7} | ' +
          ' '.join(f'{t.split("/")[-1]:>14}' for t in TOPICS))
    worst = 0.0
    with tempfile.TemporaryDirectory(prefix='agas-bench-kill-') as tmp:
        for busy in (False, True):
            with busy_core(busy):
                for i in range(args.repeat):
                    row = one_kill(args.seed, args.kill_at, Path(tmp))
                    losses = [row[t] for t in TOPICS]
                    worst = max(worst, *losses)
                    print(f'{"yes" if busy else "no":>9} {i + 1:>3} | {row["plant_t_s"]:6.1f}s | '
                          + ' '.join(f'{v:13.1f}s' for v in losses))
    print(f'columns: sim time between where the plant stopped and the last message of each '
          f'stream in the recovered bag. worst {worst:.1f} s (goal <= 1 s: '
          f'{"met" if worst <= 1.0 else "NOT met"})')


if __name__ == '__main__':
    main()
