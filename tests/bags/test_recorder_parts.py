"""Bag tier: the recorder's pure parts (stamps, sim log time, landing stop, QoS adaptation)."""

from __future__ import annotations

import json

from agas_common.conventions import GRAPH_TOPICS, QOS_LOCKSTEP, QOS_PLAN, QOS_SENSOR
from agas_tools.recorder_node import (
    adapted_qos,
    LandingWatch,
    last_step_recorded,
    leading_stamp_ns,
    recorder_arguments,
    sim_log_time_ns,
)
import pytest
import rclpy
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
from rclpy.serialization import serialize_message
from support import fake_drop


@pytest.mark.parametrize('relative', sorted(GRAPH_TOPICS))
def test_stamp_is_read_from_the_serialized_bytes_of_every_graph_type(relative):
    messages = dict(fake_drop.step_messages(37)) | {'guidance/plan': fake_drop.plan()}
    msg = messages[relative]
    assert leading_stamp_ns(serialize_message(msg)) == fake_drop.stamp_ns(msg)


@pytest.mark.parametrize('sim_now, stamp, expected', [
    (10, 10, 10),     # tick already taken
    (10, 11, 11),     # stamped with the next tick, still in flight: its own stamp
    (10, 12, 10),     # further ahead: a faulty stamp does not move the bag's clock
    (10, 9, 10),      # late message: received now
    (10, None, 10),   # no stamp
])
def test_sim_log_time(sim_now, stamp, expected):
    assert sim_log_time_ns(sim_now, stamp, clock_step_ns=1) == expected


def test_landing_watch_waits_for_one_more_status_or_the_grace_time():
    watch = LandingWatch(grace_s=1.0)
    watch.on_status()
    watch.on_truth(False, now_s=5.0)
    watch.on_tick(100.0)
    assert not watch.complete
    watch.on_truth(True, now_s=100.0)
    watch.on_tick(100.5)
    assert not watch.complete
    watch.on_status()
    assert watch.complete
    by_time = LandingWatch(grace_s=1.0)
    by_time.on_truth(True, now_s=3.0)
    by_time.on_tick(4.0)
    assert by_time.complete


def test_drain_waits_until_every_step_stream_seen_has_the_last_status_step():
    """The last status can arrive before the fix or command of its own step."""
    assert last_step_recorded({'clock': 5, 'fix': 4}, last_ns=-1)
    assert not last_step_recorded({'clock': 5, 'truth': 5, 'fix': 3, 'status': 4}, last_ns=4)
    assert last_step_recorded({'clock': 5, 'truth': 5, 'fix': 4, 'status': 4}, last_ns=4)
    assert last_step_recorded({'clock': 6, 'status': 5, 'heading': -1}, last_ns=5)


def test_landing_watch_waits_for_the_landing_view_when_a_view_node_is_there():
    watch = LandingWatch(grace_s=1.0, view_grace_s=10.0)
    watch.on_landing_view()                      # before the landing: not the landing view
    watch.on_truth(True, now_s=100.0, expect_view=True)
    watch.on_status()
    watch.on_tick(105.0)
    assert not watch.complete                    # the loop is done, the view lags
    watch.on_landing_view()
    assert watch.complete
    late = LandingWatch(grace_s=1.0, view_grace_s=10.0)
    late.on_truth(True, now_s=0.0, expect_view=True)
    late.on_tick(10.0)
    assert late.complete                         # a view that never comes stops nothing


def test_subscription_adapts_to_best_effort_and_volatile_publishers():
    assert adapted_qos(QOS_LOCKSTEP, [QOS_SENSOR]).reliability == ReliabilityPolicy.BEST_EFFORT
    mixed = adapted_qos(QOS_PLAN, [QOS_PLAN, QOS_LOCKSTEP])
    assert mixed.durability == DurabilityPolicy.VOLATILE
    assert mixed.reliability == ReliabilityPolicy.RELIABLE
    same = adapted_qos(QOS_PLAN, [QOS_PLAN])
    assert (same.reliability, same.durability) == (QOS_PLAN.reliability, QOS_PLAN.durability)
    assert adapted_qos(QOS_PLAN, []) is QOS_PLAN


def test_recorder_arguments_reach_the_node_parameters_intact(ros_sandbox, tmp_path):
    """The metadata JSON (with quotes) survives rcl's YAML parsing of --ros-args."""
    run = {'seed': 42, 'parameters': {'note': "it's \"quoted\"", 'dt_s': 0.05}}
    args = recorder_arguments(tmp_path / 'x y.mcap', run=run, stop_when_landed=True)
    context = rclpy.Context()
    rclpy.init(args=['bag_recorder', *args], context=context)
    try:
        node = rclpy.create_node('bag_recorder', context=context)
        values = {name: node.declare_parameter(name, default).value
                  for name, default in (('output', ''), ('metadata', ''),
                                        ('stop_when_landed', False), ('namespace', ''))}
        node.destroy_node()
    finally:
        rclpy.shutdown(context=context)
    assert values['output'] == str(tmp_path / 'x y.mcap')
    assert json.loads(values['metadata']) == run
    assert values['stop_when_landed'] is True
    assert values['namespace'] == '/agas'
