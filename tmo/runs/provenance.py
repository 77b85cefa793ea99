"""What a run folder records of where a run came from: package versions, the git revision, and names.

``config.json`` stores :func:`package_versions` and :func:`git_revision` once, when the run starts; the study
records them for its page too.
"""

from __future__ import annotations

import datetime as dt
import importlib.metadata
import platform
import re
import subprocess
from pathlib import Path

import numpy as np

from tmo._core import __version__

__all__ = ["git_revision", "package_versions", "safe_name", "utc_stamp"]


def package_versions() -> dict[str, str | None]:
    """Versions of tmo, numpy, ribs (None when not installed) and Python."""
    try:
        ribs: str | None = importlib.metadata.version("ribs")
    except importlib.metadata.PackageNotFoundError:
        ribs = None
    return {"tmo": __version__, "numpy": np.__version__, "ribs": ribs, "python": platform.python_version()}


def git_revision() -> str | None:
    """``git rev-parse HEAD`` in the tmo package's directory, or None when that fails (no git, no repo)."""
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            cwd=Path(__file__).resolve().parents[1],
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    rev = out.stdout.strip()
    return rev or None


def safe_name(name: str) -> str:
    """``name`` as a safe path component: letters, digits, ``.``, ``_`` and ``-``; others become ``_``."""
    out = "".join(c if c.isascii() and (c.isalnum() or c in "._-") else "_" for c in name)
    out = re.sub(r"\.{2,}", "_", out).strip(".")
    return out or "floor"


def utc_stamp() -> str:
    """The time now in UTC as ``YYYYmmddTHHMMSSZ`` (run folder names, ``created``, ``written``)."""
    return dt.datetime.now(dt.timezone.utc).strftime("%Y%m%dT%H%M%SZ")
