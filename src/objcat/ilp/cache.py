"""ALEPH's ``set(caching, true)``: clause coverages kept and reused across the searches of
one ``induce`` call.

ALEPH stores, for every clause of at most ``cache_clauselength`` literals (head
included) that its search evaluates, the examples the clause covers, under the clause's
skolemised form (variables numbered in order of first appearance), and looks a clause
up there before proving it. Here the key is the same canonical form
(:func:`canonical`), the value the clause's coverage on the examples of the search that
first evaluated it, kept as a mask over all of ``induce``'s examples. Every later search
of the cover loop runs on a subset of those examples (covered positives only leave), so
the stored mask, read at a later search's examples, is that clause's exact coverage
there: a clause met again, from another seed's bottom clause, is not proved again.

Results do not change, only where the counts come from: a node whose children are all
short enough to be cached gets its verdict from ``scoring._decide`` on exact counts,
the same verdict the compiled scorer gives (tested). Our search already shares binding
tables, probes and composite answers (``tables.TableCache``); this cache adds what ALEPH's
does, the coverage of a clause seen before in another search.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from objcat.prolog import Struct, Var


def canonical(head, body: Sequence) -> tuple:
    """The clause with its variables renamed in order of first appearance (head, then body
    literals in order), as ALEPH's ``skolemize`` numbers them: two clauses that differ
    only in variable names get the same key."""
    names: dict[Var, Var] = {}

    def rename(term):
        if isinstance(term, Var):
            found = names.get(term)
            if found is None:
                found = names[term] = Var(f"_C{len(names)}")
            return found
        if isinstance(term, Struct):
            return Struct(term.functor, tuple(rename(a) for a in term.args))
        if isinstance(term, tuple):
            return tuple(rename(a) for a in term)
        return term

    return (rename(head), *(rename(lit) for lit in body))


class CoverCache:
    """Coverage of clauses of at most ``max_length`` literals (head included), keyed by
    :func:`canonical`, as masks over ``total`` examples. ``proofs`` counts the clauses
    proved (and stored), ``hits`` those answered from the cache."""

    def __init__(self, total: int, max_length: int):
        self.total, self.max_length = total, max_length
        self.masks: dict[tuple, np.ndarray] = {}
        self.hits = 0
        self.proofs = 0

    def counts(self, kb, head, bodies: Sequence[Sequence], examples: np.ndarray,
               ids: np.ndarray, is_pos: np.ndarray) -> np.ndarray:
        """(P, N) of each clause ``head :- body`` on ``examples`` (rows ``ids`` of all of
        ``induce``'s examples; ``is_pos`` per row), proved only where not cached."""
        out = np.empty((len(bodies), 2), dtype=np.int64)
        for i, body in enumerate(bodies):
            key = canonical(head, body)
            mask = self.masks.get(key)
            if mask is None:
                mask = np.zeros(self.total, dtype=bool)
                mask[ids] = kb.covers(head, body, examples)
                self.masks[key] = mask
                self.proofs += 1
            else:
                self.hits += 1
            here = mask[ids]
            p = int(np.count_nonzero(here & is_pos))
            out[i] = (p, int(np.count_nonzero(here)) - p)
        return out
