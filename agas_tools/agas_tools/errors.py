"""The errors and exit codes of every ``agas`` command.

Two kinds of error end a command, each with one line on stderr (printed by
:func:`agas_tools.cli.main` as ``agas COMMAND: error: MESSAGE``):

* :class:`UsageError` (exit :data:`EXIT_USAGE`, 2): an option, a file named on the command
  line or its content is unusable; nothing was flown or written.
* :class:`RunFailure` (exit :data:`EXIT_FAILED`, 1): the inputs were fine but the run could
  not go on (a node died, a stall, commands that differ from the recorded ones).

A :class:`UsageError` is a :class:`ValueError`, so the checks of the cores (which raise
``ValueError`` with one line) and the commands agree on what a bad input is.
"""

from __future__ import annotations

from typing import IO

from agas_common.exit_codes import EXIT_FAILED, EXIT_OK, EXIT_USAGE

__all__ = ['EXIT_FAILED', 'EXIT_OK', 'EXIT_USAGE', 'report', 'RunFailure', 'UsageError']


class AgasError(Exception):
    """An error that ends an ``agas`` command with :attr:`exit_code` and one line."""

    exit_code: int = EXIT_FAILED


class UsageError(AgasError, ValueError):
    """An option or an input file is unusable (exit code 2); the message says which."""

    exit_code = EXIT_USAGE


class RunFailure(AgasError):
    """The run cannot go on (exit code 1); the message says why."""

    exit_code = EXIT_FAILED


def one_line(error: BaseException | str) -> str:
    """Return an error's text on one line (a wrapped message's newlines become spaces)."""
    return ' '.join(str(error).split()) or type(error).__name__


def report(command: str | None, error: BaseException | str, stream: IO[str],
           prefix: str | None = None) -> None:
    """Print ``agas COMMAND: error: MESSAGE`` (or ``PREFIX: error: ...``) as one line."""
    if prefix is None:
        prefix = f'agas {command}' if command else 'agas'
    text = one_line(error)
    if not text.startswith('error: '):
        text = f'error: {text}'
    print(f'{prefix}: {text}', file=stream, flush=True)
