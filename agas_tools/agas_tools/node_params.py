"""Node parameter overrides of the command line: the one ``NAME:=VALUE`` grammar.

``agas fly -p`` and ``agas replay -p`` take the form of ``ros2 run ... --ros-args -p``:
``NAME:=VALUE`` (``NAME=VALUE`` is read the same), the name a ROS parameter name
(letters, digits, ``_`` and ``.``), the value read as YAML as ROS reads it. An override
is then checked against the node's default: a value of another type is refused (ROS
would refuse the node's start, or, from a params file, keep the default silently).
"""

from __future__ import annotations

import math
import re
from typing import Any, Mapping

from agas_tools.errors import UsageError
import yaml

_ASSIGNMENT = re.compile(r'^([A-Za-z_][A-Za-z0-9_.]*):?=(.*)$', re.DOTALL)


def parse_assignment(text: str, option: str = '-p') -> tuple[str, Any]:
    """Parse ``NAME:=VALUE``; the value is read as YAML (text if it is not YAML).

    Raises:
        UsageError: if the text is not of that form.
    """
    match = _ASSIGNMENT.match(text.strip())
    if match is None:
        raise UsageError(f'{option} {text!r}: expected NAME:=VALUE, e.g. '
                         'enforce_budget:=true')
    name, value_text = match.groups()
    try:
        value = yaml.safe_load(value_text) if value_text.strip() else ''
    except yaml.YAMLError:
        value = value_text
    return name, value


def _kind(value: Any) -> str:
    if isinstance(value, bool):
        return 'true or false'
    if isinstance(value, int):
        return 'an integer'
    if isinstance(value, float):
        return 'a number'
    if isinstance(value, str):
        return 'text'
    if isinstance(value, (list, tuple)):
        return 'a list'
    return type(value).__name__


def check_override(name: str, value: Any, default: Any, option: str = '-p') -> Any:
    """Return ``value`` if it has the type of the parameter's ``default``.

    An integer is accepted for a float parameter (as a float); a float must be finite.

    Raises:
        UsageError: naming the option, the parameter and the type it needs.
    """
    if default is None:
        return value
    if isinstance(default, bool):
        ok = isinstance(value, bool)
    elif isinstance(default, int):
        ok = isinstance(value, int) and not isinstance(value, bool)
    elif isinstance(default, float):
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        if ok:
            if not math.isfinite(value):
                raise UsageError(f'{option} {name}: must be a finite number, got {value!r}')
            value = float(value)
    elif isinstance(default, str):
        ok = isinstance(value, str)
    elif isinstance(default, (list, tuple)):
        ok = isinstance(value, (list, tuple))
    else:
        ok = True
    if not ok:
        raise UsageError(f'{option} {name}: must be {_kind(default)} (like its default '
                         f'{default!r}), got {value!r:.40}')
    return value


def check_overrides(overrides: Mapping[str, Any], defaults: Mapping[str, Any],
                    option: str = '-p') -> dict[str, Any]:
    """Check every override against its default (see :func:`check_override`)."""
    return {name: check_override(name, value, defaults.get(name), option)
            for name, value in overrides.items()}
