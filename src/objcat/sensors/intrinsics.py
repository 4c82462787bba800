"""Moved to :mod:`objcat.camera` (intrinsics sit below every stage that uses them); this
name stays so that code written against the old path keeps importing."""

from objcat.camera import Intrinsics

__all__ = ["Intrinsics"]
