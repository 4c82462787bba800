"""Prolog for objcat: one term model, one reader, one writer, one operator table.

``terms`` (atoms ``str``, numbers, :class:`Var`, :class:`Struct`, lists as
``'[|]'``/``[]``), ``reader`` (Prolog text to terms, errors naming file:line:col),
``writer`` (terms to text SWI-Prolog reads back as the same terms), ``ops`` (SWI-Prolog's
operator table plus ALEPH's ``#``). Used by ``relational`` (fact bases, ALEPH files) and
``ilp`` (problems, theories); it imports nothing of either.
"""

from objcat.prolog.reader import ReadClause, parse_term, parse_text, read_file
from objcat.prolog.terms import (
    CONS,
    NIL,
    PString,
    Struct,
    Var,
    conjuncts,
    indicator,
    is_ground,
    list_items,
    make_list,
    rename_vars,
    substitute,
    term_vars,
    var_name,
)
from objcat.prolog.writer import (
    conjunction,
    format_atom,
    format_clause,
    format_directive,
    format_term,
)

__all__ = ["CONS", "NIL", "PString", "ReadClause", "Struct", "Var", "conjunction",
           "conjuncts", "format_atom", "format_clause", "format_directive", "format_term",
           "indicator", "is_ground", "list_items", "make_list", "parse_term", "parse_text",
           "read_file", "rename_vars", "substitute", "term_vars", "var_name"]
