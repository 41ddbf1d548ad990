"""Bag tier: the view streams of a recorded drop say what the loop did (sample bag).

The sample (``agas sitl --seed 1 --record``, bags/README.md) holds, beside the loop's
streams, the visualization (frame ``map`` = the plan's ENU frame) and ``/diagnostics``.
These tests check them against the loop's own messages in the same bag.
"""

from __future__ import annotations

from collections import defaultdict
import math
from pathlib import Path
from typing import Any

from agas_common.conventions import (
    FRAME_MAP,
    qualified,
    TOPIC_DIAGNOSTICS,
    TOPIC_PLAN,
    TOPIC_STATUS,
    TOPIC_TRUTH,
    TOPIC_VIS_MARKERS,
    TOPIC_VIS_PLAN,
    TOPIC_VIS_POSITION,
    TOPIC_VIS_TRACK,
    TOPIC_VIS_TRUTH_TRACK,
)
from agas_sensors.geodesy import GeoOrigin
import numpy as np
import pytest
from support.bags import read_with_mcap, stamp_of

SAMPLE = Path(__file__).resolve().parents[2] / 'bags' / 'sample_drop.mcap'
NODES = {'guidance_controller: guidance', 'gps_emulator: gps', 'compass_emulator: compass',
         'plant_simulator: plant'}
OK, WARN, ERROR, STALE = 0, 1, 2, 3


def level(status: Any) -> int:
    """The level byte of a decoded DiagnosticStatus (mcap_ros2 gives an int)."""
    return status.level if isinstance(status.level, int) else status.level[0]


@pytest.fixture(scope='module')
def streams() -> dict[str, list[Any]]:
    """Decoded messages of the sample by topic, in log-time order."""
    out: dict[str, list[Any]] = defaultdict(list)
    for topic, _log, _pub, msg in read_with_mcap(SAMPLE):
        out[topic].append(msg)
    return out


def test_plan_path_is_the_plan_in_the_map_frame(streams):
    (plan,) = streams[qualified(TOPIC_PLAN)]
    (path,) = streams[qualified(TOPIC_VIS_PLAN)]
    assert path.header.frame_id == FRAME_MAP
    points = np.array([(p.pose.position.x, p.pose.position.y, p.pose.position.z)
                       for p in path.poses])
    np.testing.assert_array_equal(points, np.column_stack([plan.east_m, plan.north_m,
                                                           plan.altitude_m]))


def test_position_and_track_are_the_fixes_in_the_plan_frame(streams):
    (plan,) = streams[qualified(TOPIC_PLAN)]
    origin = GeoOrigin(plan.origin_latitude_deg, plan.origin_longitude_deg,
                       plan.origin_ellipsoid_height_m)
    fixes = {stamp_of(f): f for f in streams[qualified('gps/fix')]}
    positions = streams[qualified(TOPIC_VIS_POSITION)]
    assert len(positions) == len(fixes)
    for point in positions:
        fix = fixes[stamp_of(point)]
        np.testing.assert_allclose([point.point.x, point.point.y, point.point.z],
                                   origin.geodetic_to_enu(fix.latitude, fix.longitude,
                                                          fix.altitude), atol=1e-9)
        assert point.header.frame_id == FRAME_MAP
    last_track = streams[qualified(TOPIC_VIS_TRACK)][-1]
    assert len(last_track.poses) == len(fixes)   # the whole flight, published at landing
    truth = streams[qualified(TOPIC_TRUTH)]
    last_truth_track = streams[qualified(TOPIC_VIS_TRUTH_TRACK)][-1]
    assert len(last_truth_track.poses) == len({t.step for t in truth})


def test_cone_ring_is_the_cone_of_each_decision_and_the_landing_point_the_truth(streams):
    statuses = {stamp_of(s): s for s in streams[qualified(TOPIC_STATUS)]}
    rings = 0
    latest = {stamp_of(a.markers[0]): a for a in streams[qualified(TOPIC_VIS_MARKERS)]}
    for stamp_ns, array in latest.items():   # the plan's markers share the stamp of step 0
        markers = {m.ns: m for m in array.markers if m.ns}
        assert {'target', 'carp'} <= set(markers)
        status = statuses.get(stamp_ns)
        if status is None or not math.isfinite(status.cone_radius_m):
            continue
        ring = np.array([(p.x, p.y, p.z) for p in markers['cone'].points])
        np.testing.assert_allclose(np.hypot(ring[:, 0] - status.planned_east_m,
                                            ring[:, 1] - status.planned_north_m),
                                   status.cone_radius_m, rtol=1e-9)
        np.testing.assert_array_equal(ring[:, 2], status.altitude_m)
        rings += 1
    assert rings >= len(statuses) - 2
    landed = next(t for t in streams[qualified(TOPIC_TRUTH)] if t.landed)
    landing = streams[qualified(TOPIC_VIS_MARKERS)][-1].markers[-1]
    assert landing.ns == 'landing'
    assert (landing.pose.position.x, landing.pose.position.y) == (
        landed.position_enu_m.x, landed.position_enu_m.y)


def test_diagnostics_of_every_node_about_once_per_second(streams):
    by_name: dict[str, list[Any]] = defaultdict(list)
    for array in streams[qualified(TOPIC_DIAGNOSTICS)]:
        for status in array.status:
            by_name[status.name].append((stamp_of(array), status))
    assert set(by_name) == NODES
    steps = max(t.step for t in streams[qualified(TOPIC_TRUTH)])
    for name, entries in by_name.items():
        # One per second of sim time, none missing (a timer on sim time can skip a period
        # when the node is slower than the clock: at most a few).
        stamps_s = sorted(t / 1e9 for t, _s in entries)
        assert 0.9 * steps <= len(entries) <= steps + 1, (name, len(entries))
        assert max(np.diff(stamps_s)) <= 3.0, name
        assert all(level(s) in (OK, WARN, ERROR, STALE) for _t, s in entries), name
    guidance = [s for _t, s in by_name['guidance_controller: guidance']]
    commands = streams[qualified('guidance/riser_command')]
    for stamp_ns, status in by_name['guidance_controller: guidance']:
        values = {kv.key: kv.value for kv in status.values}
        assert values['budget_inputs'] == '25'
        assert {'fix_age_s', 'heading_age_s', 'faults', 'mode'} <= set(values)
        # The inputs of a decision made at most 2 s (of sim time) before the report.
        recent = {c.inputs_used for c in commands
                  if stamp_ns - 2_000_000_000 <= stamp_of(c) <= stamp_ns}
        assert int(values['inputs_used']) in recent, (stamp_ns, values, recent)
    # A fault-free simulated drop: the guidance is never in ERROR; its fix is never stale.
    assert all(level(s) in (OK, WARN, STALE) for s in guidance)
    assert level(guidance[-1]) == OK
