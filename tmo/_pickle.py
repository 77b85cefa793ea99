"""Helpers that let native objects be pickled (for process pools and distributed workers)."""

from __future__ import annotations

from typing import Any

from tmo._core import SimConfig


def rebuild_config(fields: dict[str, Any]) -> SimConfig:
    """Rebuilds a pickled :class:`tmo.SimConfig` from its fields."""
    return SimConfig(**fields)
