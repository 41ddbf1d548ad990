"""Bag tier: the committed sample bag stays readable by both readers as the code changes.

``bags/sample_drop.mcap`` was made with ``agas sitl --seed 1 --record
bags/sample_drop.mcap`` (see bags/README.md). If a message definition of ours changes,
these tests say so; regenerate the bag with that command.
"""

from __future__ import annotations

import math
from pathlib import Path

from agas_common.conventions import (
    qualified,
    RECORDED_TOPICS,
    TOPIC_FIX,
    TOPIC_HEADING,
    TOPIC_PLAN,
    TOPIC_RISER_COMMAND,
    TOPIC_STATUS,
    TOPIC_TRUTH,
)
from agas_tools.bag import (
    drop_outcome,
    load_drop,
    parse_run_metadata,
    RUN_METADATA_NAME,
    summarize,
)
from mcap.reader import make_reader
import pytest
from rclpy.serialization import deserialize_message
from support.bags import plain, read_with_mcap, read_with_rosbags, stamp_of

SAMPLE = Path(__file__).resolve().parents[2] / 'bags' / 'sample_drop.mcap'
REGENERATE = 'agas sitl --seed 1 --record bags/sample_drop.mcap'
OUR_TYPES = ('agas_msgs/msg/PlantState', 'agas_msgs/msg/PlannedTrajectory',
             'agas_msgs/msg/RiserCommand', 'agas_msgs/msg/GuidanceStatus')


def test_the_sample_bag_is_there() -> None:
    """The committed sample exists (a missing bag fails every test here, never skips)."""
    assert SAMPLE.is_file(), f'{SAMPLE} is missing; make it with: {REGENERATE}'


def comparable(value: object) -> object:
    """Return plain(value) with NaN replaced by a marker, so that NaN fields compare equal."""
    def walk(v: object) -> object:
        if isinstance(v, float) and math.isnan(v):
            return 'NaN'
        if isinstance(v, dict):
            return {k: walk(x) for k, x in v.items()}
        if isinstance(v, list):
            return [walk(x) for x in v]
        return v
    return walk(plain(value))


@pytest.fixture(scope='module')
def by_mcap() -> list:
    return read_with_mcap(SAMPLE)


@pytest.fixture(scope='module')
def by_rosbags() -> list:
    return read_with_rosbags(SAMPLE)


def test_the_sample_is_small_and_complete():
    summary = summarize(SAMPLE)
    assert summary.file_bytes < 2_000_000
    assert summary.indexed, 'the sample bag must have its summary and index'
    run = parse_run_metadata(summary.metadata.get(RUN_METADATA_NAME, {}))
    assert run.get('seed') == 1 and run.get('source') == 'agas sitl', run


def test_both_readers_see_every_recorded_topic_with_its_type(by_mcap, by_rosbags):
    expected = {qualified(rel): type_name for rel, (type_name, _qos) in RECORDED_TOPICS.items()}
    with open(SAMPLE, 'rb') as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None
    mcap_types = {ch.topic: summary.schemas[ch.schema_id].name
                  for ch in summary.channels.values()}
    assert mcap_types == expected
    rosbags_topics = {topic for topic, _t, _m in by_rosbags}
    assert rosbags_topics == set(expected)
    # Same messages, same order, same log times from both readers.
    assert [(t, log) for t, log, _p, _m in by_mcap] == [(t, log) for t, log, _m in by_rosbags]


def test_our_message_types_decode_alike_with_both_readers_and_the_installed_types(
        by_mcap, by_rosbags):
    from agas_msgs import msg as agas_msg

    with open(SAMPLE, 'rb') as stream:
        raw: list[tuple[str, bytes]] = []
        for schema, _ch, message in make_reader(stream).iter_messages(log_time_order=True):
            assert schema is not None  # every channel of the sample has its schema
            raw.append((schema.name, message.data))
    checked = dict.fromkeys(OUR_TYPES, 0)
    for (topic, _log, _pub, from_mcap), (_t, _l, from_rosbags), (type_name, data) in zip(
            by_mcap, by_rosbags, raw):
        if type_name not in checked:
            continue
        assert comparable(from_mcap) == comparable(from_rosbags), topic
        installed = getattr(agas_msg, type_name.rsplit('/', 1)[1])
        try:
            from_rclpy = deserialize_message(data, installed)
        except Exception as exc:  # noqa: BLE001 (rclpy raises plain exceptions)
            pytest.fail(f'{type_name} of the sample bag no longer decodes with the installed '
                        f'type ({exc}); regenerate it: {REGENERATE}')
        assert comparable(from_rclpy) == comparable(from_mcap), (
            f'{type_name} of the sample bag decodes differently with the installed type; '
            f'regenerate it: {REGENERATE}')
        checked[type_name] += 1
    assert all(checked.values()), checked


def test_the_drop_in_the_sample_is_plausible(by_rosbags):
    outcome = drop_outcome(load_drop(SAMPLE))
    assert outcome is not None and outcome.landed
    assert outcome.miss_m is not None and math.isfinite(outcome.miss_m)
    assert outcome.inputs_used_command is not None and outcome.inputs_used_command >= 0
    assert outcome.inputs_used_status == outcome.inputs_used_command
    # Lockstep: one fix, one heading, one command and one status per control step, stamped
    # alike, and one truth state more (the touchdown). A step the plant re-sent at start-up
    # (until the graph heard it) counts once.
    stamps = {rel: sorted({stamp_of(m) for topic, _l, m in by_rosbags
                           if topic == qualified(rel)})
              for rel in (TOPIC_FIX, TOPIC_HEADING, TOPIC_RISER_COMMAND, TOPIC_STATUS,
                          TOPIC_TRUTH)}
    assert stamps[TOPIC_FIX] == stamps[TOPIC_HEADING] == stamps[TOPIC_RISER_COMMAND] \
        == stamps[TOPIC_STATUS] == stamps[TOPIC_TRUTH][:-1]
    truth = [m for topic, _l, m in by_rosbags if topic == qualified(TOPIC_TRUTH)]
    assert truth[-1].landed and not any(m.landed for m in truth[:-1])
    assert stamps[TOPIC_FIX] == [k * 1_000_000_000 for k in range(len(stamps[TOPIC_FIX]))]
    assert abs(truth[-1].position_enu_m.z) < 1e-6  # interpolated to the ground
    plans = [m for topic, _l, m in by_rosbags if topic == qualified(TOPIC_PLAN)]
    assert len(plans) == 1 and len(plans[0].altitude_m) > 1
