"""Guidance laws: interface, registry by name, and the shipped laws.

The interface is :mod:`.base`, the registry :mod:`.registry`; the shipped laws are
``paper``, ``none``, ``wind_ipp`` and ``wind_hold``.
"""

from .base import (
    format_law_params,
    GuidanceLaw,
    Law,
    LawError,
    make_decision,
    Observation,
    parse_law_param_texts,
)
from .registry import available_laws, DEFAULT_LAW, ENTRY_POINT_GROUP, get_law, law_version

__all__ = ['DEFAULT_LAW', 'ENTRY_POINT_GROUP', 'GuidanceLaw', 'Law', 'LawError',
           'Observation', 'available_laws', 'format_law_params', 'get_law', 'law_version',
           'make_decision', 'parse_law_param_texts']
