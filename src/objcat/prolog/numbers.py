"""Integers of any length to and from decimal text, as SWI-Prolog's unbounded integers.

Python refuses ``int(text)`` and ``str(n)`` beyond ``sys.get_int_max_str_digits()``
(4300 digits by default; a guard against the quadratic cost of its conversion). Changing
that limit would change the whole process, so longer numbers are converted here by
halves (divide and conquer), each piece short enough for Python's own conversion.
"""

from __future__ import annotations

_PIECE = 2000
"""Digits Python converts directly (well below the default limit of 4300)."""
_LIMIT = 10 ** _PIECE


def int_from_digits(digits: str) -> int:
    """The value of a string of decimal digits (no sign, no underscores), any length."""
    if len(digits) <= _PIECE:
        return int(digits)
    low = len(digits) // 2
    return int_from_digits(digits[:-low]) * 10 ** low + int_from_digits(digits[-low:])


def int_text(value: int) -> str:
    """Decimal text of an integer, any size."""
    if -_LIMIT < value < _LIMIT:
        return str(value)
    if value < 0:
        return "-" + int_text(-value)
    low = (value.bit_length() * 3 // 10) // 2  # about half the digits
    high, rest = divmod(value, 10 ** low)
    return int_text(high) + int_text(rest).rjust(low, "0")
