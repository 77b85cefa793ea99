"""Task mappings: which destination each chute serves."""

from tmo.mapping.core import Mapping, random_valid

__all__ = ["Mapping", "random_valid"]
