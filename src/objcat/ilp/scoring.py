"""ALEPH's clause scores and the compiled verdicts of the search over them.

``score`` is ALEPH's evalfn; ``_decide`` picks, from the full counts of a node's children,
the best acceptable one and those worth keeping open; ``_judge`` reaches the same verdict
in one pass that stops counting a child once its verdict is settled. Shared by the cover
loop (:mod:`objcat.ilp.learner`) and the binding tables (:mod:`objcat.ilp.tables`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from objcat.ilp.probes import UNKNOWN, condition_rows, scan_hits
from objcat.ilp.settings import Settings

EVALFNS = {"coverage": 0, "compression": 1, "accuracy": 2}    # anything else: laplace


def score(evalfn: str, p: int, n: int, length: int) -> float:
    """ALEPH's evalfn of a clause covering p positives and n negatives, length literals."""
    if evalfn == "coverage":
        return p - n
    if evalfn == "compression":
        return p - n - length + 1
    if evalfn == "accuracy":
        return p / (p + n) if p + n else 0.0
    return (p + 1) / (p + n + 2)


@njit(cache=True, inline="always")
def _score(ev, p, n, length):
    """``score`` with the evalfn as its code in EVALFNS (3: laplace), as a float."""
    if ev == 0:
        return float(p - n)
    if ev == 1:
        return float(p - n - length + 1)
    if ev == 2:
        return p / (p + n) if p + n else 0.0
    return (p + 1) / (p + n + 2)


def acceptable(settings: Settings, p: int, n: int) -> bool:
    return (n <= settings.noise and p >= settings.minpos
            and (p / (p + n) if p + n else 0.0) >= settings.minacc)


@njit(cache=True)
def _decide(counts, ev, length, maxlen, noise, minpos, minacc, best, budget, margin=0.0):
    """The search's verdict on a node's children (``counts``: their P, N), in order.

    Child i (of the first ``budget``) becomes the best clause when it is acceptable and
    beats ``best``, and is kept open when it may still be refined into a better one than
    the best so far (with ``margin`` > 0, ALEPH's ``explore``: when it may equal it).
    Returns the index of the last new best (-1: none), the children kept open, and every
    child's score.
    """
    top = -1
    keep = np.empty(min(len(counts), budget), dtype=np.int64)
    kept = 0
    scores = np.empty(len(keep))
    for i in range(len(keep)):
        p, n = counts[i, 0], counts[i, 1]
        s = _score(ev, p, n, length)
        scores[i] = s
        if _beats(ev, p, n, length, noise, minpos, minacc, best):
            top, best = i, s
        if length < maxlen and n > 0 and p >= minpos and \
                _score(ev, p, 0, length + 1) > best - margin:
            keep[kept] = i
            kept += 1
    return top, keep[:kept], scores


@njit(cache=True, inline="always")
def _beats(ev, p, n, length, noise, minpos, minacc, best):
    """Is a clause covering (p, n) acceptable and better than ``best``? (Once false, it
    stays false as n grows.)"""
    return n <= noise and p >= minpos and (p / (p + n) if p + n else 0.0) >= minacc \
        and _score(ev, p, n, length) > best


@njit(cache=True, inline="always")
def _most_negatives(ev, p, length, noise, minpos, minacc, best):
    """The most negatives a clause covering p positives may cover and still be the best
    clause (-1: none; at most ``noise``)."""
    q = -1
    while q + 1 <= noise and _beats(ev, p, q + 1, length, noise, minpos, minacc, best):
        q += 1
    return q


@njit(cache=True)
def _judge(m, is_pos, specs, kids, data, pre, sel, ev, length, maxlen, noise, minpos,
           minacc, best, budget, margin=0.0):
    """``count_hits`` and ``_decide`` in one pass that counts only what the verdict needs.

    Rows come grouped by example, positives first (else status -2: use the two-step
    path). A child's positives are counted; if they could make it worth keeping open its
    negatives are counted too (a kept child's counts go on the open list), else only
    until it can no longer be the best clause (with noise 0: its first negative). The
    verdict is the one ``_decide`` gives on the full counts. Returns status (-1: an
    UNKNOWN spec, n > 0: n ENGINE specs; nothing judged), the last new best (-1: none)
    and its P, N, the children kept open (rows: index, P, N) and their scores, and the
    rows that counted (as ``count_hits``).
    """
    empty = np.zeros(0, dtype=np.int64)
    status = 0
    for i in range(len(kids)):
        if specs[kids[i], 0] == UNKNOWN:
            return -1, -1, 0, 0, np.zeros((0, 3), np.int64), np.zeros(0), empty
        if specs[kids[i], 0] < 0:
            status += 1
    rows, total = condition_rows(m, data, pre, sel)
    if status:
        return status, -1, 0, 0, np.zeros((0, 3), np.int64), np.zeros(0), rows[:total]
    after = np.empty(total, dtype=np.int64)
    end = total
    split = total      # the first row of a negative example
    positive = False
    for t in range(total - 1, -1, -1):
        if t + 1 < total and m[rows[t + 1], 0] != m[rows[t], 0]:
            end = t + 1
        after[t] = end
        if is_pos[m[rows[t], 0]]:
            positive = True
        elif positive:
            return -2, -1, 0, 0, np.zeros((0, 3), np.int64), np.zeros(0), rows[:total]
        else:
            split = t
    n = min(len(kids), budget)
    keep = np.empty((n, 3), dtype=np.int64)
    scores = np.empty(n)
    top, top_p, top_n, kept = -1, 0, 0, 0
    for i in range(n):
        s = specs[kids[i]]
        p, t = scan_hits(m, rows, after, 0, split, s, data, total)
        opens = length < maxlen and p >= minpos and \
            _score(ev, p, 0, length + 1) > best - margin
        most = total if opens else _most_negatives(ev, p, length, noise, minpos, minacc, best)
        if most < 0:
            continue            # neither the best nor kept open, whatever its negatives
        q, t = scan_hits(m, rows, after, t, total, s, data, most)
        if t < total:
            continue            # stopped early: not the best, not kept open
        if _beats(ev, p, q, length, noise, minpos, minacc, best):
            top, top_p, top_n, best = i, p, q, _score(ev, p, q, length)
        if opens and q > 0 and _score(ev, p, 0, length + 1) > best - margin:
            keep[kept, 0], keep[kept, 1], keep[kept, 2] = i, p, q
            scores[kept] = _score(ev, p, q, length)
            kept += 1
    return 0, top, top_p, top_n, keep[:kept], scores[:kept], rows[:total]
