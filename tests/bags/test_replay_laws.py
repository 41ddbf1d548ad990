"""Bags tier: a drop flown with another guidance law records it, and replays with it.

One drop is flown with ``agas sitl --law wind_hold`` and recorded. Checked: the law's name,
parameters and version are in the bag's ``agas_run`` metadata and in every
``GuidanceStatus`` (with the law's diagnostics); ``agas replay --check`` with no law
option replays with the recorded law and every command matches; ``--law`` replays the same
sensors with another law (the example plug-in package), whose name the new statuses carry.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
import subprocess
import sys

from agas_common.conventions import TOPIC_STATUS
from agas_tools.bag import parse_run_metadata, RUN_METADATA_NAME
from agas_tools.processes import ManagedProcess
from mcap.reader import make_reader
import pytest
from support.bags import read_with_mcap
from support.recording import poll

SEED = 2
LAW = 'wind_hold'


@pytest.fixture(scope='module')
def law_bag(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    """Drop SEED flown with LAW and recorded by ``agas sitl``."""
    work = tmp_path_factory.mktemp('law_drop')
    bag, result = work / 'drop.mcap', work / 'sitl.json'
    proc = ManagedProcess('agas_sitl', [sys.executable, '-m', 'agas_tools.cli', 'sitl',
                                        '--seed', str(SEED), '--law', LAW, '--law-param',
                                        'alpha=0.12', '--record', str(bag), '--json',
                                        str(result), '--run-dir', str(work / 'run')],
                          dict(os.environ), log_path=work / 'sitl.log')
    try:
        poll(lambda: proc.poll() is not None, 120.0, 'agas sitl to land and close its bag')
        assert proc.poll() == 0, proc.log_tail(30)
    finally:
        proc.stop()
    return bag, json.loads(result.read_text())


def statuses(bag: Path) -> list:
    return [m for topic, _log, _pub, m in read_with_mcap(bag)
            if topic.endswith('/' + TOPIC_STATUS)]


def replay(*args: str | Path) -> tuple[int, str]:
    proc = subprocess.run([sys.executable, '-m', 'agas_tools.cli', 'replay', *map(str, args)],
                          capture_output=True, text=True, timeout=120.0)
    return proc.returncode, proc.stdout + proc.stderr


def test_the_law_is_recorded_in_the_run_metadata_and_every_status(law_bag) -> None:
    """agas_run and each GuidanceStatus name the law, its parameters and its version."""
    bag, _ = law_bag
    with open(bag, 'rb') as stream:
        records = {m.name: m.metadata for m in make_reader(stream).iter_metadata()}
    run = parse_run_metadata(records[RUN_METADATA_NAME])
    assert (run['law'], run['law_params']) == (LAW, {'alpha': '0.12'})
    assert run['law_version'].startswith('agas_guidance==')
    assert run['guidance_parameters']['law'] == LAW
    decided = [s for s in statuses(bag) if s.diagnostic_names]
    assert len(decided) == len(statuses(bag)) > 100
    for status in decided:
        assert (status.law, status.law_params) == (LAW, 'alpha=0.12')
        assert status.law_version == run['law_version']
        assert 'wind_east_m_s' in status.diagnostic_names
        assert len(status.diagnostic_values) == len(status.diagnostic_names)
    winds = [s.diagnostic_values[list(s.diagnostic_names).index('wind_east_m_s')]
             for s in decided]
    assert all(math.isfinite(w) for w in winds)


def test_replay_check_replays_with_the_recorded_law(law_bag) -> None:
    """No --law: the bag's law and parameters; every command equal to the recorded one."""
    bag, result = law_bag
    code, out = replay(bag, '--check')
    assert code == 0, out
    assert f'check passed: all {result["steps"]} commands equal the recorded ones' in out


def test_replay_with_another_law_flies_that_law_on_the_same_sensors(law_bag, tmp_path) -> None:
    """--law example_proportional: the plug-in decides; its statuses say so."""
    bag, result = law_bag
    out_bag = tmp_path / 'replayed.mcap'
    code, out = replay(bag, '--law', 'example_proportional', '--law-param', 'deadband_m=25',
                       '--out', out_bag)
    assert code == 0, out
    replayed = statuses(out_bag)
    assert len(replayed) == result['steps']
    assert {(s.law, s.law_params, s.law_version) for s in replayed} == {
        ('example_proportional', 'deadband_m=25', 'agas-example-law==0.1.0')}
    code, out = replay(bag, '--law', 'nope')
    assert code == 2 and "unknown guidance law 'nope'" in out
