"""Where a bag's MCAP file is: an ``.mcap`` file, or the storage file of a rosbag2 directory."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, BinaryIO

from agas_tools.bag.errors import BagReadError
import yaml

MCAP_MAGIC = b'\x89MCAP0\r\n'
"""The eight bytes every MCAP file starts and ends with."""


ROSBAG2_METADATA_FILE = 'metadata.yaml'
"""The bag description rosbag2 writes next to its storage files in a bag directory."""


def _directory_metadata(directory: Path) -> dict[str, Any]:
    """Parse a bag directory's metadata.yaml ({} when it has none or it is not readable)."""
    try:
        data = yaml.safe_load((directory / ROSBAG2_METADATA_FILE).read_text(encoding='utf-8'))
    except (OSError, yaml.YAMLError):
        return {}
    info = data.get('rosbag2_bagfile_information') if isinstance(data, dict) else None
    return info if isinstance(info, dict) else {}


def resolve_bag_file(path: str | os.PathLike[str]) -> Path:
    """Return the MCAP file of a bag: the path itself, or the .mcap of a rosbag2 directory.

    A directory (``ros2 bag record``, rosbags' Writer) names its storage files in
    ``metadata.yaml`` (``relative_file_paths``); without one, its only ``*.mcap`` file is
    taken.

    Raises:
        BagReadError: a directory with no MCAP file, with several (a split bag), or whose
            storage is not MCAP (sqlite3).
    """
    path = Path(path)
    if not path.is_dir():
        return path
    info = _directory_metadata(path)
    storage = str(info.get('storage_identifier', 'mcap'))
    if storage != 'mcap':
        raise BagReadError(f'{path}: a rosbag2 directory of {storage} storage; only MCAP is '
                           'read (convert it: ros2 bag convert)')
    names = info.get('relative_file_paths')
    files = ([path / str(n) for n in names] if isinstance(names, list) and names
             else sorted(path.glob('*.mcap')))
    if not files:
        raise BagReadError(f'{path}: a directory without an MCAP file '
                           f'(no {ROSBAG2_METADATA_FILE} file list, no *.mcap)')
    if len(files) > 1:
        raise BagReadError(f'{path}: a split bag of {len(files)} files; only one-file bags '
                           f'are read (give one file, e.g. {files[0]})')
    return files[0]


def directory_type_hashes(path: str | os.PathLike[str]) -> dict[str, str]:
    """Return topic -> recorded ``RIHS01_...`` type hash of a bag directory's metadata.yaml."""
    path = Path(path)
    if not path.is_dir():
        return {}
    hashes = {}
    for entry in _directory_metadata(path).get('topics_with_message_count') or []:
        meta = entry.get('topic_metadata') if isinstance(entry, dict) else None
        if isinstance(meta, dict) and meta.get('type_description_hash'):
            hashes[str(meta.get('name'))] = str(meta['type_description_hash'])
    return hashes


def open_bag_file(path: str | os.PathLike[str]) -> BinaryIO:
    """Open the MCAP file of a bag (:func:`resolve_bag_file`) for reading.

    Raises:
        BagReadError: naming the file, if it is missing or cannot be read.
    """
    path = resolve_bag_file(path)
    try:
        return open(path, 'rb')
    except FileNotFoundError:
        raise BagReadError(f'{path}: no such file') from None
    except IsADirectoryError:
        raise BagReadError(f'{path}: is a directory, not an MCAP file') from None
    except OSError as exc:
        raise BagReadError(f'{path}: cannot read: {exc.strerror}') from None
