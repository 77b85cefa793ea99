"""Hand-written sections of a generated page, kept across regenerations.

A kept section is every line from ``<!-- keep:NAME -->`` to ``<!-- /keep:NAME -->`` (both marker lines
included), NAME made of letters, digits, ``.``, ``_`` and ``-``. The generator puts each one back verbatim in
its slot, or at the end of the page when the template has no slot of that name.
"""

from __future__ import annotations

import re
from collections.abc import Mapping as MappingABC

from tmo.errors import InputError

__all__ = ["extract_kept", "keep_block", "merge_kept"]

_OPEN = re.compile(r"^<!-- keep:([A-Za-z0-9_.-]+) -->\s*$")
_CLOSE = re.compile(r"^<!-- /keep:([A-Za-z0-9_.-]+) -->\s*$")


def extract_kept(text: str, source: str = "the page") -> dict[str, str]:
    """The kept sections of ``text``, by name, in order of appearance, markers included.

    Args:
        text: The page.
        source: Its name in error messages.

    Returns:
        ``{name: block}``, each block its lines joined by newlines (no trailing newline).

    Raises:
        InputError: If a section is not closed, is closed without being opened, nests another, or a name
            appears twice (the message names the line and the fix).
    """
    blocks: dict[str, str] = {}
    current: str | None = None
    lines: list[str] = []
    start = 0
    for no, line in enumerate(text.splitlines(), start=1):
        opened, closed = _OPEN.match(line), _CLOSE.match(line)
        if current is None:
            if closed:
                raise InputError(
                    f"{source} line {no}: '<!-- /keep:{closed.group(1)} -->' closes a section that was not "
                    "opened; add its '<!-- keep:NAME -->' line or delete this one"
                )
            if opened:
                current, lines, start = opened.group(1), [line], no
                if current in blocks:
                    raise InputError(
                        f"{source} line {no}: kept section {current!r} appears twice; merge or rename one"
                    )
            continue
        if opened:
            raise InputError(
                f"{source} line {no}: kept section {opened.group(1)!r} opens inside {current!r} (opened on "
                f"line {start}); close '<!-- /keep:{current} -->' first"
            )
        lines.append(line)
        if closed:
            if closed.group(1) != current:
                raise InputError(
                    f"{source} line {no}: '<!-- /keep:{closed.group(1)} -->' closes {current!r} (opened on "
                    f"line {start}); use '<!-- /keep:{current} -->'"
                )
            blocks[current] = "\n".join(lines)
            current = None
    if current is not None:
        raise InputError(
            f"{source} line {start}: kept section {current!r} is never closed; add '<!-- /keep:{current} -->'"
        )
    return blocks


def keep_block(name: str, default: str) -> str:
    """A new kept section ``name`` holding ``default`` (used when the old page has none)."""
    return f"<!-- keep:{name} -->\n{default.rstrip()}\n<!-- /keep:{name} -->"


def merge_kept(template: str, kept: MappingABC[str, str]) -> str:
    """Puts the old page's kept sections into a freshly generated one.

    Every kept section of ``template`` whose name is in ``kept`` is replaced by the old block verbatim; old
    blocks without a slot in ``template`` are appended at the end, in their old order.

    Args:
        template: The generated page (its kept sections hold defaults).
        kept: :func:`extract_kept` of the old page.

    Returns:
        The page.
    """
    slots = extract_kept(template, "the generated page")
    out = template
    for name, block in slots.items():
        if name in kept:
            out = out.replace(block, kept[name], 1)
    extra = [block for name, block in kept.items() if name not in slots]
    if extra:
        out = out.rstrip("\n") + "\n\n" + "\n\n".join(extra) + "\n"
    return out
