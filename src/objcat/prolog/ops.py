"""The one operator table: SWI-Prolog's standard operators plus ALEPH's ``#``.

The priorities and types are what ``current_op/3`` lists in a fresh ``swipl`` (9.x),
with one addition: ``#`` as ALEPH declares it (``:- op(500, fy, #).`` in aleph.pl), the
prefix of constant arguments in mode declarations (``modeb(*, angle(+plane, +plane,
#anglebin))``). SWI-Prolog itself has no ``#`` operator, so a mode file reads the same
way only where ALEPH (or the file's own ``op/3`` directive, as objcat's ``.b`` files
state) declares it; 500 is that declaration. The reader starts each file from
:func:`default_ops` and applies the file's ``:- op(P, T, Name).`` directives; the writer
uses the default table.
"""

from __future__ import annotations

OpTable = dict[str, dict[str, tuple[int, str]]]

_INFIX: dict[str, tuple[int, str]] = {
    ":-": (1200, "xfx"), "-->": (1200, "xfx"), "=>": (1200, "xfx"), ";": (1100, "xfy"),
    "|": (1105, "xfy"), "->": (1050, "xfy"), "*->": (1050, "xfy"), ",": (1000, "xfy"),
    ":=": (800, "xfx"), ":": (600, "xfy"), "**": (200, "xfx"), "^": (200, "xfy"),
    **{op: (700, "xfx") for op in ("=", "\\=", "==", "\\==", "@<", "@>", "@=<", "@>=",
                                   "=..", "is", "=:=", "=\\=", "<", ">", "=<", ">=",
                                   "as", ">:<", ":<", "=@=", "\\=@=")},
    **{op: (500, "yfx") for op in ("+", "-", "/\\", "\\/", "xor")},
    **{op: (400, "yfx") for op in ("*", "/", "//", "mod", "rem", "<<", ">>", "div",
                                   "rdiv", "divmod")},
}
_PREFIX: dict[str, tuple[int, str]] = {
    ":-": (1200, "fx"), "?-": (1200, "fx"), "\\+": (900, "fy"), "-": (200, "fy"),
    "+": (200, "fy"), "\\": (200, "fy"), "#": (500, "fy"),
    **{op: (1150, "fx") for op in ("dynamic", "discontiguous", "table", "initialization",
                                   "meta_predicate", "module_transparent", "multifile",
                                   "public", "thread_local", "thread_initialization",
                                   "volatile")},
}

INFIX = _INFIX
"""Infix operators of the default table (read-only by convention: copy to change)."""
PREFIX = _PREFIX
"""Prefix operators of the default table."""


def default_ops() -> OpTable:
    """A fresh, changeable copy of the default table: ``infix``, ``prefix``, ``postfix``."""
    return {"infix": dict(_INFIX), "prefix": dict(_PREFIX), "postfix": {}}
