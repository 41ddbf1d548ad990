"""Message definitions: built for the bags and the live server, parsed and compared on reading.

:func:`message_definition` builds a type's ``ros2msg`` schema text as rosbag2 writes it
(see :mod:`agas_tools.bag.writer`); :func:`parse_definition` parses any writer's text with
rosbags and :func:`definition_difference` names the first field where two differ.
"""

from __future__ import annotations

from collections.abc import Mapping
import functools
import json
from pathlib import Path
import re
from typing import Any

from agas_tools.bag.errors import MessageDefinitionError
from ament_index_python.packages import get_package_share_directory, PackageNotFoundError

DEFINITION_SEPARATOR = '=' * 80


PRIMITIVE_TYPES = frozenset({
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
    'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring',
})


def normalize_type_name(type_name: str, package_context: str | None = None) -> str:
    """Return the full ``pkg/msg/Type`` name of a type as written in a ``.msg`` field.

    ``pkg/Type`` and ``pkg/msg/Type`` name a type of another package; a bare ``Type`` is of
    ``package_context``, except ``Header``, which is ``std_msgs/msg/Header`` (rosidl's rule).

    Raises:
        ValueError: for a bare name without a package context, or a malformed name.
    """
    parts = type_name.split('/')
    if len(parts) == 3 and parts[1] == 'msg' and all(parts):
        return type_name
    if len(parts) == 2 and all(parts):
        return f'{parts[0]}/msg/{parts[1]}'
    if len(parts) == 1 and parts[0]:
        if parts[0] == 'Header':
            return 'std_msgs/msg/Header'
        if package_context:
            return f'{package_context}/msg/{parts[0]}'
    raise ValueError(f'cannot resolve message type name {type_name!r}')


def msg_dependencies(msg_text: str, package: str) -> list[str]:
    """Full names of the non-primitive field types of a ``.msg`` text, sorted, each once.

    Args:
        msg_text: the ``.msg`` file content (comments and constants are skipped).
        package: the package the ``.msg`` belongs to (for bare type names).
    """
    return sorted({normalize_type_name(written, package)
                   for written in written_dependencies(msg_text, package)})


def written_dependencies(msg_text: str, package: str) -> list[str]:
    """Field types of a ``.msg`` text as written, sorted, each once (rosbag2's names).

    A type with a package (``std_msgs/Header``, or ``pkg/msg/Type``) is kept as written; a
    bare ``Type`` becomes ``package/Type`` (``LocalMessageDefinitionSource`` of rosbag2
    Jazzy, ``parse_msg_dependencies``). Primitive types, comments and constants are skipped.
    """
    found = set()
    for line in msg_text.splitlines():
        line = line.strip()
        if not line or line.startswith('#'):
            continue
        type_token = line.split()[0]
        base = type_token.split('[', 1)[0].split('<=', 1)[0]
        if base in PRIMITIVE_TYPES:
            continue
        found.add(base if '/' in base else f'{package}/{base}')
    return sorted(found)


def _split_type_name(type_name: str) -> tuple[str, str]:
    package, _, short = normalize_type_name(type_name).partition('/msg/')
    return package, short


def _share_file(type_name: str, suffix: str) -> Path:
    package, short = _split_type_name(type_name)
    try:
        share = get_package_share_directory(package)
    except (PackageNotFoundError, ValueError) as exc:
        raise MessageDefinitionError(
            f'package {package!r} of {type_name} is not in the ament index '
            f'(AMENT_PREFIX_PATH): source scripts/env.sh') from exc
    return Path(share) / 'msg' / f'{short}{suffix}'


@functools.lru_cache(maxsize=None)
def msg_text(type_name: str) -> str:
    """Read the ``.msg`` file text of a type from its package's share directory.

    Raises:
        MessageDefinitionError: if the package or the file is missing.
    """
    path = _share_file(type_name, '.msg')
    try:
        return path.read_text(encoding='utf-8')
    except OSError as exc:
        raise MessageDefinitionError(f'no message definition for {type_name}: '
                                     f'cannot read {path}') from exc


@functools.lru_cache(maxsize=None)
def message_definition(type_name: str) -> str:
    """Build the concatenated ``ros2msg`` schema text of a type and all its dependencies.

    The layout is rosbag2's (``LocalMessageDefinitionSource::get_full_text``): the type's
    text, then for each dependency not yet written, depth first and in sorted order of the
    names as written in the ``.msg`` field types, a newline, a line of 80 ``=``, a line
    ``MSG: pkg/Type`` (the name as written, see :func:`written_dependencies`) and the
    dependency's own concatenation.

    Raises:
        MessageDefinitionError: if a definition is missing, or the dependencies nest
            deeper than 50 levels (a cycle).
    """
    root = normalize_type_name(type_name)
    seen = {root}

    def append(name: str, depth: int) -> str:
        if depth > 50:
            raise MessageDefinitionError(f'dependencies of {root} nest too deep (a cycle?)')
        text = msg_text(name)
        result = text
        for written in written_dependencies(text, _split_type_name(name)[0]):
            if written in seen:
                continue
            seen.add(written)
            result += f'\n{DEFINITION_SEPARATOR}\nMSG: {written}\n'
            result += append(normalize_type_name(written), depth + 1)
        return result

    return append(root, 0)


@functools.lru_cache(maxsize=None)
def type_description_hash(type_name: str) -> str:
    """Look up the ``RIHS01_...`` hash rosidl generated for a type ('' if not available)."""
    full = normalize_type_name(type_name)
    try:
        description = json.loads(_share_file(full, '.json').read_text(encoding='utf-8'))
    except (MessageDefinitionError, OSError, ValueError):
        return ''
    for entry in description.get('type_hashes', []):
        if entry.get('type_name') == full:
            return str(entry.get('hash_string', ''))
    return ''


def _type_text(node: Any) -> str:
    """Readable ``.msg`` form of a rosbags field type (``float64[9]``, ``string<=8``...)."""
    kind, detail = node
    name = getattr(kind, 'name', str(kind))
    if name == 'BASE':
        base, bound = detail
        return f'{base}<={bound}' if bound else str(base)
    if name == 'NAME':
        return str(detail)
    sub, count = detail
    if name == 'ARRAY':
        return f'{_type_text(sub)}[{count}]'
    return f'{_type_text(sub)}[<={count}]' if count else f'{_type_text(sub)}[]'


def parse_definition(type_name: str, text: str, encoding: str = 'ros2msg') -> dict[str, Any]:
    """Parse a concatenated message definition (a type and its dependencies) with rosbags.

    Type names come out normalized (``pkg/msg/Type``), whatever the text's form
    (``std_msgs/Header``, ``Header``, full names), so two writers' texts of one type parse
    to equal dictionaries: name -> (constants, fields).

    Raises:
        ValueError: the text does not parse.
    """
    try:
        if encoding == 'ros2idl':
            # MCAP's ros2idl: IDL files joined by a line of '=' and an 'IDL: pkg/msg/T' line.
            from rosbags.typesys import get_types_from_idl
            types: dict[str, Any] = {}
            for chunk in re.split(r'^=+[ \t]*$', text, flags=re.MULTILINE):
                body = re.sub(r'^\s*IDL: \S+[ \t]*$', '', chunk, count=1, flags=re.MULTILINE)
                if body.strip():
                    types.update(get_types_from_idl(body))
            return types
        from rosbags.typesys import get_types_from_msg
        return dict(get_types_from_msg(text, type_name))
    except Exception as exc:  # rosbags raises its own grammar errors
        raise ValueError(f'{type_name}: the definition does not parse: '
                         f'{str(exc).splitlines()[0] if str(exc) else type(exc).__name__}'
                         ) from None


def definition_difference(type_name: str, recorded: Mapping[str, Any],
                          installed: Mapping[str, Any],
                          renamed: Mapping[str, Mapping[str, str]] | None = None
                          ) -> str | None:
    """Return the first difference of two parsed definitions, None if they mean the same.

    Fields are compared in order, by name and type, nested types followed depth first
    (the wire format); then constants. The difference names the field path, e.g.
    ``field header.stamp.nanosec: recorded 'int32 nanosec', installed 'uint32 nanosec'``.
    ``renamed`` (type -> old field name -> new) lets a recorded field carry its old name:
    a rename leaves the wire format as it was.
    """
    seen: set[str] = set()

    def walk(name: str, path: str) -> str | None:
        if name in seen:
            return None
        seen.add(name)
        if name not in recorded:
            at = f' (field {path[:-1]})' if path else ''
            return f'type {name}{at}: not in the recorded definition'
        if name not in installed:
            return f'type {name}: not installed'
        rec_consts, rec_fields = recorded[name]
        ins_consts, ins_fields = installed[name]
        for index in range(max(len(rec_fields), len(ins_fields))):
            rec = rec_fields[index] if index < len(rec_fields) else None
            ins = ins_fields[index] if index < len(ins_fields) else None
            named = rec or ins
            assert named is not None  # index < the longer of the two
            where = path + named[0]
            rec_name = (renamed or {}).get(name, {}).get(rec[0], rec[0]) if rec else ''
            if rec is None or ins is None or rec_name != ins[0] \
                    or _type_text(rec[1]) != _type_text(ins[1]):
                said = (f"'{_type_text(rec[1])} {rec[0]}'" if rec else 'nothing')
                want = (f"'{_type_text(ins[1])} {ins[0]}'" if ins else 'nothing')
                return f'field {where}: recorded {said}, installed {want}'
            node = rec[1]
            while getattr(node[0], 'name', '') in ('ARRAY', 'SEQUENCE'):
                node = node[1][0]
            if getattr(node[0], 'name', '') == 'NAME':
                found = walk(str(node[1]), where + '.')
                if found:
                    return found
        rec_c = {c[0]: c for c in rec_consts}
        for const in ins_consts:
            if rec_c.get(const[0]) != const:
                other = rec_c.get(const[0])
                said = f"'{other[1]} {other[0]}={other[2]}'" if other else 'nothing'
                return (f'constant {name}.{const[0]}: recorded {said}, installed '
                        f"'{const[1]} {const[0]}={const[2]}'")
        extra = sorted(set(rec_c) - {c[0] for c in ins_consts})
        if extra:
            return f'constant {name}.{extra[0]}: recorded, not installed'
        return None

    return walk(type_name, '')
