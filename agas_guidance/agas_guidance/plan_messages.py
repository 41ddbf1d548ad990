"""A single-drop :class:`~agas_guidance.planner.Plan` <-> ``agas_msgs/PlannedTrajectory``.

The message fields carry the names of :func:`~agas_guidance.planner.plan_to_dict`, so
the conversion is that dictionary form plus the ENU origin, the canopy and the plan id
(all float64: a plan crosses the wire bit for bit). Plan files (JSON or YAML, chosen by
the extension) hold the same dictionary.
"""

from __future__ import annotations

from dataclasses import dataclass
import json
from pathlib import Path
from typing import Any, Mapping

from agas_guidance.planner import Plan, plan_from_dict, PLAN_POINT_FIELDS, plan_to_dict
from agas_msgs.msg import PlannedTrajectory
from agas_sensors.geodesy import GeoOrigin
from builtin_interfaces.msg import Time
import numpy as np
import yaml

ORIGIN_FIELDS = ('origin_latitude_deg', 'origin_longitude_deg', 'origin_ellipsoid_height_m')
RENAMED_PLAN_FIELDS = {'time_s': 't_s', 'origin_altitude_m': 'origin_ellipsoid_height_m'}
"""Old plan-file key -> new: a plan file with the old keys (written before the rename) is
read as if it had the new ones; a file with both is refused."""
MAX_PLAN_FILE_BYTES = 32 * 1024 * 1024
"""Largest plan file read, bytes: a plan of MAX_PLAN_POINTS points as JSON is about 20 MB."""
MAX_PLAN_TEXT_CHARS = 200
"""Longest plan_id or canopy label of a plan file, characters."""


def _origin_number(name: str, value: Any) -> float:
    """Return an origin field as a float; text and true/false are not numbers."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f'{name} is not a number: {value!r:.40}')
    return float(value)


def _renamed_fields(data: Mapping[str, Any]) -> Mapping[str, Any]:
    """Return ``data`` with the old keys of :data:`RENAMED_PLAN_FIELDS` under the new ones."""
    old = [name for name in RENAMED_PLAN_FIELDS if name in data]
    if not old:
        return data
    renamed = dict(data)
    for name in old:
        new = RENAMED_PLAN_FIELDS[name]
        if new in renamed:
            raise ValueError(f'plan fields {name} and {new} both given ({name} is the old '
                             f'name of {new})')
        renamed[new] = renamed.pop(name)
    return renamed


@dataclass(frozen=True)
class PlanRecord:
    """A single-drop plan with what it needs to be used: its ENU origin, canopy and id."""

    plan: Plan
    origin: GeoOrigin
    canopy: str = ''
    plan_id: str = ''
    main_activation_altitude_m: float | None = None
    """Height above the target where the main canopy opens, m (None: main from release).

    Kept in plan files (``agas plan --descent``), not in the message."""

    def to_dict(self) -> dict[str, Any]:
        """Plain-dict form (plan fields of plan_to_dict plus origin, canopy, plan_id)."""
        data: dict[str, Any] = {'plan_id': self.plan_id, 'canopy': self.canopy,
                                'origin_latitude_deg': float(self.origin.latitude_deg),
                                'origin_longitude_deg': float(self.origin.longitude_deg),
                                'origin_ellipsoid_height_m':
                                    float(self.origin.ellipsoid_height_m)}
        data.update(plan_to_dict(self.plan))
        if self.main_activation_altitude_m is not None:
            data['main_activation_altitude_m'] = float(self.main_activation_altitude_m)
        return data

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], default_origin: GeoOrigin | None = None
                  ) -> PlanRecord:
        """Inverse of :meth:`to_dict`; the origin fields may be left out if a default is given.

        The old keys of :data:`RENAMED_PLAN_FIELDS` are read as the new ones.

        Raises:
            ValueError: naming the field, for a malformed plan or origin.
        """
        data = _renamed_fields(data)
        plan = plan_from_dict(data)
        present = [name in data for name in ORIGIN_FIELDS]
        if all(present):
            try:
                origin = GeoOrigin(*(_origin_number(name, data[name])
                                     for name in ORIGIN_FIELDS))
            except (TypeError, ValueError) as error:
                raise ValueError(f'plan origin: {error}') from None
        elif any(present) or default_origin is None:
            missing = [n for n, p in zip(ORIGIN_FIELDS, present) if not p]
            raise ValueError(f'plan origin field(s) {missing} missing')
        else:
            origin = default_origin
        activation = data.get('main_activation_altitude_m')
        if activation is not None:
            if isinstance(activation, bool) or not isinstance(activation, (int, float)):
                raise ValueError('plan field main_activation_altitude_m is not a number')
            activation = float(activation)
            if not 0.0 < activation < float(plan.release_altitude_m[0]):
                raise ValueError(f'plan field main_activation_altitude_m ({activation!r}) is '
                                 'not between the ground and the release height')
        labels = {name: data.get(name, '') for name in ('canopy', 'plan_id')}
        for name, label in labels.items():
            if not isinstance(label, str) or len(label) > MAX_PLAN_TEXT_CHARS \
                    or not label.isprintable():
                raise ValueError(f'plan field {name} must be printable text of at most '
                                 f'{MAX_PLAN_TEXT_CHARS} characters, got {label!r:.40}')
        return cls(plan=plan, origin=origin, canopy=labels['canopy'],
                   plan_id=labels['plan_id'], main_activation_altitude_m=activation)

    def to_msg(self, stamp: Time | None = None) -> PlannedTrajectory:
        """Convert to a ``PlannedTrajectory`` message (frame_id 'enu')."""
        msg = PlannedTrajectory()
        if stamp is not None:
            msg.header.stamp = stamp
        msg.header.frame_id = 'enu'
        for name, value in self.to_dict().items():
            if name != 'main_activation_altitude_m':  # plan files only
                setattr(msg, name, value)
        return msg

    @classmethod
    def from_msg(cls, msg: PlannedTrajectory) -> PlanRecord:
        """Plan record from a message.

        Raises:
            ValueError: naming the field, if the plan or its origin is malformed.
        """
        data: dict[str, Any] = {name: np.asarray(getattr(msg, name), dtype=np.float64)
                                for name in PLAN_POINT_FIELDS}
        for name in ('target_east_m', 'target_north_m', 'carp_east_m', 'carp_north_m',
                     'release_altitude_m', *ORIGIN_FIELDS):
            data[name] = float(getattr(msg, name))
        data['canopy'], data['plan_id'] = msg.canopy, msg.plan_id
        return cls.from_dict(data)


def write_plan_file(path: str | Path, record: PlanRecord) -> None:
    """Write a plan file: JSON for ``.json``, YAML otherwise (floats round-trip exactly).

    Raises:
        OSError: if the file cannot be written.
    """
    path = Path(path)
    data = record.to_dict()
    if path.suffix.lower() == '.json':
        text = json.dumps(data, indent=1) + '\n'
    else:
        text = yaml.safe_dump(data, sort_keys=False, default_flow_style=None)
    path.write_text(text, encoding='utf-8')


def read_plan_file(path: str | Path, default_origin: GeoOrigin | None = None) -> PlanRecord:
    """Read a plan file written by :func:`write_plan_file` (or by hand, same keys).

    Raises:
        OSError: if the file cannot be read.
        ValueError: naming the file and what is wrong, for a malformed file.
    """
    path = Path(path)
    with path.open('rb') as stream:
        raw = stream.read(MAX_PLAN_FILE_BYTES + 1)
    if len(raw) > MAX_PLAN_FILE_BYTES:
        raise ValueError(f'{path}: larger than {MAX_PLAN_FILE_BYTES} bytes; not a plan file')
    try:
        text = raw.decode('utf-8')
    except UnicodeDecodeError as error:
        raise ValueError(f'{path}: not a plan file (JSON or YAML text; byte {error.start} '
                         'is not UTF-8)') from None
    try:
        data = json.loads(text) if path.suffix.lower() == '.json' else yaml.safe_load(text)
    except (json.JSONDecodeError, yaml.YAMLError) as error:
        first = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise ValueError(f'{path}: not valid {path.suffix.lstrip(".") or "YAML"}: '
                         f'{first}') from None
    if not isinstance(data, Mapping):
        raise ValueError(f'{path}: a plan file must hold a mapping of plan fields')
    try:
        return PlanRecord.from_dict(data, default_origin)
    except ValueError as error:
        raise ValueError(f'{path}: {error}') from None
