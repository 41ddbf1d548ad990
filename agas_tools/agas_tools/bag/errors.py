"""What the bag package raises, and what ``mcap`` raises on damaged bytes."""

from __future__ import annotations

import struct

from mcap.exceptions import McapError


class BagReadError(Exception):
    """A bag cannot be read at all (missing, unreadable, not an MCAP file)."""


class MessageDefinitionError(LookupError):
    """A message type's ``.msg`` definition (or one of its dependencies) was not found."""


DAMAGE_ERRORS: tuple[type[BaseException], ...] = (
    McapError, ValueError, struct.error, UnicodeDecodeError, OverflowError, EOFError,
    KeyError, IndexError, MemoryError)
"""What ``mcap`` (and the CDR decoder) raise on damaged bytes."""
