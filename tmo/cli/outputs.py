"""The files a command writes: never one of its inputs, or a file tmo did not write, without ``--force``.

Every command that writes a file passes its output paths to :func:`check_outputs` before it simulates or
writes anything:

- a path that does not exist is written;
- a path that exists is refused without ``--force``. When it is one of the command's own inputs (an argument
  or an option naming an existing file, ``--problem``, ``--weights`` and the chute rules included) the message
  names that input; paths are compared as files (:func:`os.path.samefile`), so ``./x`` and ``x``, a link to
  ``x`` or a hard link all count as ``x``;
- a path that is a folder, a FIFO, a socket or a device is refused even with ``--force`` (writing to a FIFO
  waits for a reader forever);
- a command that writes into a folder of its own recognises the files it wrote there before (the ``own``
  test): ``tmo plot``'s pictures in the run folder, ``tmo floors --write``'s floor files, the study's page.

The errors are :class:`click.UsageError` s: one ``Error:`` line and exit status 2, before any work is done.
"""

from __future__ import annotations

import os
import stat
from collections.abc import Callable, Sequence
from pathlib import Path

import click

from tmo.cli.common import problem_files_given

__all__ = ["check_outputs", "force_option", "given_files"]

#: ``--force`` of every command that writes a file.
force_option = click.option(
    "--force",
    is_flag=True,
    help="Let the output replace an existing file, even one of this command's inputs.",
)


def given_files(ctx: click.Context) -> list[tuple[str, Path]]:
    """The existing files the running command was given, each with the argument or option that named it.

    Args:
        ctx: The command's context.

    Returns:
        ``(name, path)`` pairs: ``("MAPPING", Path("m.json"))``, ``("--problem", Path("p.json"))``, ...
    """
    found: list[tuple[str, Path]] = []
    for param in ctx.command.params:
        if not isinstance(param.type, click.Path) or not param.type.exists or not param.expose_value:
            continue
        value = ctx.params.get(param.name or "")
        values = value if isinstance(value, tuple) else (value,)
        name = param.opts[0] if isinstance(param, click.Option) else param.human_readable_name
        found.extend((name, Path(v)) for v in values if v is not None)
    return found + problem_files_given()


def _kind(mode: int) -> str | None:
    """What a file of this ``st_mode`` is, if not a regular file."""
    if stat.S_ISREG(mode):
        return None
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    return "a socket" if stat.S_ISSOCK(mode) else "a device"


def _same(a: Path, b: Path) -> bool:
    """Whether two paths name one file (both exist: :func:`os.path.samefile`; else their resolved paths)."""
    try:
        return os.path.samefile(a, b)
    except (OSError, ValueError):
        return a.resolve() == b.resolve()


def check_outputs(
    outputs: Sequence[tuple[str, Path]],
    *,
    force: bool,
    own: Callable[[Path], bool] | None = None,
) -> None:
    """Refuses output paths that would replace an input, or a file tmo did not write, without ``--force``.

    Args:
        outputs: ``(option, path)`` of every file the command will write (``("--out", Path("m.json"))``).
        force: ``--force``: existing regular files may be replaced, inputs included.
        own: Whether an existing path holds a file this command wrote there before (replaced without
            ``--force``); None: no file is.

    Raises:
        click.UsageError: If a path is a folder, a FIFO, a socket or a device, or, without ``force``, it
            exists (the message names the input it is, if it is one).
    """
    inputs = given_files(click.get_current_context())
    for option, path in outputs:
        if not os.path.lexists(path):
            continue
        try:
            kind = _kind(os.stat(path).st_mode)
        except (OSError, ValueError):  # a link to nothing: writing through it would create another file
            kind = "a link to a missing file"
        if kind is not None:
            raise click.UsageError(f"{option} {path} is {kind}, not a regular file: give a file to write")
        source = next((f"{name} {p}" for name, p in inputs if _same(path, p)), None)
        if force:
            continue
        if source is not None:
            raise click.UsageError(
                f"{option} {path} is this command's input ({source}): add --force to overwrite it, or write "
                "to another file"
            )
        if own is None or not own(path):
            raise click.UsageError(
                f"{option} {path} already exists: add --force to replace it, or write to another file"
            )
