"""Meta-interpretive learning (Metagol's method, Muggleton, Lin & Tamaddoni-Nezhad 2015).

The learner is a Prolog meta-interpreter that proves the positive examples and, where a
goal names the target or an invented predicate, may *abduce* a clause for it: an
instance of a metarule (:mod:`objcat.ilp.metarules`) whose predicate variables become
the target, an invented predicate or a background predicate, and whose first-order
existentials (curry's constant) are bound by proving the clause's body against the
background. The abduced clauses are the program. As in Metagol:

- iterative deepening on the number of clauses N = 1, 2, ... (at most N - 1 invented
  predicates, named ``target_1``, ``target_2``, ...): the first program found is a
  smallest one;
- the examples are proved one after another, each with the clauses the earlier ones
  abduced (a clause is reused before a new one is tried), backtracking into earlier
  proofs when a later example fails;
- a predicate may call only predicates after it in the signature (target, then the
  invented ones in order of invention; background predicates always), so recursion
  comes only from a metarule that repeats its head's predicate variable (``tailrec``);
- the program must not prove the negatives, here with ALEPH's noise: at most ``noise``
  negatives may be covered.

Ours: proofs are depth-bounded (``Settings.depth``, ALEPH's meaning, see
:mod:`objcat.ilp.sld`), so recursion always terminates; ``nodes`` (resolution steps)
and ``searchtime`` bound the search, and when either runs out the search stops and
returns the best program met (the one proving the most positives; among those, fewest
negatives), marked ``exhausted``.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field

from objcat.errors import InputError
from objcat.ilp.engine import KnowledgeBase
from objcat.ilp.metarules import Metarule
from objcat.ilp.problem import Problem
from objcat.ilp.sld import BUILTIN_KEYS, Bindings, Prover, _fresh, builtin, proves_with, rename
from objcat.ilp.theory import Rule, Theory
from objcat.prolog import Struct, Var, indicator, list_items


class Exhausted(Exception):
    """The search ran out of its node or time budget."""


@dataclass
class Sub:
    """An abduced clause: a metarule and the values of its existentials (may hold
    variables while its first proof is under way)."""

    metarule: Metarule
    values: dict                       # existential Var -> term
    pred: str

    def clause(self, b: Bindings) -> tuple:
        """(head, body) as terms, universal variables fresh."""
        mapping = {v: b.resolve(t) for v, t in self.values.items()}
        fresh: dict = {}

        def inst(term):
            if isinstance(term, Var) and term in mapping:
                return mapping[term]
            if isinstance(term, Struct):
                return Struct(term.functor, tuple(inst(a) for a in term.args))
            return rename(term, fresh)

        def lit(pred, args):
            name = inst(pred)
            parts = tuple(inst(a) for a in args)
            return Struct(name, parts) if parts else name

        head = lit(*self.metarule.head)
        return head, tuple(lit(p, a) for p, a in self.metarule.body)

    def key(self, b: Bindings) -> tuple:
        return self.metarule.name, tuple(sorted((v.name, repr(b.resolve(t)))
                                                for v, t in self.values.items()))


@dataclass
class MILResult:
    theory: Theory
    exhausted: bool = False
    clauses: int = 0
    invented: tuple[str, ...] = ()
    nodes: int = 0
    seconds: float = 0.0
    message: str = ""


@dataclass
class _Best:
    proved: int = -1
    negatives: int = 1 << 30
    program: list = field(default_factory=list)


class MetaInterpreter:
    """Abductive proofs of target atoms over a background (facts, clauses, built-ins)."""

    def __init__(self, kb: KnowledgeBase, target: tuple[str, int], metarules: Sequence[Metarule],
                 vocabulary: Sequence[tuple[str, int]], depth: int, nodes: int,
                 seconds: float | None):
        self.kb = kb
        self.target = target
        self.metarules = list(metarules)
        self.background = Prover(kb.fact_index(), dict(kb.rules), depth)
        self.vocabulary: dict[int, list[str]] = {}
        for name, arity in vocabulary:
            self.vocabulary.setdefault(arity, []).append(name)
        self.depth = depth
        self.max_nodes = nodes
        self.deadline = None if seconds is None else time.perf_counter() + seconds
        self.nodes = 0
        self.program: list[Sub] = []
        self.signature: list[tuple[str, int]] = [target]
        self.max_clauses = 1

    # ---- budget
    def tick(self) -> None:
        self.nodes += 1
        if self.nodes > self.max_nodes:
            raise Exhausted(f"{self.max_nodes} nodes")
        if self.deadline is not None and not self.nodes & 255 \
                and time.perf_counter() > self.deadline:
            raise Exhausted("searchtime")

    # ---- proofs
    def prove(self, goals: Sequence, b: Bindings, depth: int) -> Iterator[None]:
        goals = tuple(goals)
        if not goals:
            yield None
            return
        for _ in self.prove_one(goals[0], b, depth):
            yield from self.prove(goals[1:], b, depth)

    def _level(self, name: str) -> int:
        return next(k for k, (n, _) in enumerate(self.signature) if n == name)

    def prove_one(self, goal, b: Bindings, depth: int) -> Iterator[None]:
        goal = b.walk(goal)
        key = indicator(goal)
        if key not in self.signature:
            if key in BUILTIN_KEYS:
                args = goal.args if isinstance(goal, Struct) else ()
                yield from builtin(key, args, b,
                                   lambda g: self.background.call(g, b, self.depth))
            else:
                self.tick()
                yield from self.background.call(goal, b, self.depth)
            return
        if depth <= 0:
            return
        self.tick()
        level = self._level(key[0])
        for sub in [s for s in self.program if s.pred == key[0]]:
            head, body = sub.clause(b)
            mark = b.mark()
            if b.unify(goal, head):
                yield from self.prove(body, b, depth - 1)
            b.undo(mark)
        if len(self.program) >= self.max_clauses:
            return
        for rule in self.metarules:
            if rule.arity != key[1]:
                continue
            yield from self._abduce(rule, goal, key[0], level, b, depth)

    def _abduce(self, rule: Metarule, goal, pred: str, level: int, b: Bindings,
                depth: int) -> Iterator[None]:
        values = {v: Var(f"_M{next(_fresh)}") for v in rule.existential}
        fresh: dict = {}

        def inst(term):
            if isinstance(term, Var):
                return values[term] if term in values else rename(term, fresh)
            if isinstance(term, Struct):
                return Struct(term.functor, tuple(inst(a) for a in term.args))
            return term

        mark = b.mark()
        b.bind(values[rule.head[0]], pred)
        head_args = tuple(inst(a) for a in rule.head[1])
        goal_args = goal.args if isinstance(goal, Struct) else ()
        if all(b.unify(x, y) for x, y in zip(goal_args, head_args, strict=True)):
            body = [(inst(p), tuple(inst(a) for a in args)) for p, args in rule.body]
            sub = Sub(rule, values, pred)
            self.program.append(sub)
            try:
                for _ in self._body(body, 0, level, b, depth):
                    if not all(b.ground(values[v]) for v in rule.constants):
                        continue
                    key = sub.key(b)
                    if any(s is not sub and s.key(b) == key for s in self.program):
                        continue
                    yield None
            finally:
                self.program.remove(sub)
        b.undo(mark)

    def _body(self, body: list, at: int, level: int, b: Bindings, depth: int
              ) -> Iterator[None]:
        if at == len(body):
            yield None
            return
        pred, args = body[at]
        pred = b.walk(pred)
        for name in self._predicates(pred, len(args), level, b):
            mark = b.mark()
            if isinstance(pred, Var):
                b.bind(pred, name)
            goal = Struct(name, args) if args else name
            for _ in self.prove_one(goal, b, depth - 1):
                yield from self._body(body, at + 1, level, b, depth)
            b.undo(mark)

    def _predicates(self, pred, arity: int, level: int, b: Bindings) -> Iterator[str]:
        """Symbols a body literal's predicate may take: itself when bound, else the
        background vocabulary, program predicates below the head, a new invention."""
        if not isinstance(pred, Var):
            yield pred
            return
        yield from self.vocabulary.get(arity, ())
        for name, ar in list(self.signature[level + 1:]):
            if ar == arity:
                yield name
        invented = len(self.signature) - 1
        if invented < self.max_clauses - 1 and len(self.program) < self.max_clauses:
            name = f"{self.target[0]}_{invented + 1}"
            self.signature.append((name, arity))
            try:
                yield name
            finally:
                self.signature.pop()

    # ---- programs
    def clauses(self, b: Bindings) -> list[tuple]:
        return [s.clause(b) for s in self.program]


def vocabulary(problem: Problem) -> list[tuple[str, int]]:
    """The background predicates a metarule may name: the target's body modes (its
    determinations, else every modeb), or every background predicate without modes."""
    modes = problem.body_modes()
    keys = [m.key for m in modes] if modes else sorted(problem.background.predicates())
    return [k for k in dict.fromkeys(keys) if k != problem.target]


def list_valued(problem: Problem) -> bool:
    """Are the examples' arguments lists (then the list metarules are the default)?"""
    return any(list_items(a) is not None for e in problem.positives[:20]
               for a in (e.args if isinstance(e, Struct) else ()))


def _check_examples(problem: Problem) -> None:
    for atom in problem.positives + problem.negatives:
        for arg in atom.args if isinstance(atom, Struct) else ():
            if isinstance(arg, Struct) and arg.functor == "[|]" and list_items(arg) is None:
                raise InputError(problem.source, f"example {atom} has a partial list")


def learn(problem: Problem, metarules: Sequence[Metarule], *, max_clauses: int | None = None,
          uncovered: int = 0, on_level: Callable[[int], None] | None = None) -> MILResult:
    """The smallest program (in clauses, at most ``clauselength``) that proves every
    positive (but ``uncovered`` of them, which no proof reaches) and at most
    ``settings.noise`` negatives; see the module docstring."""
    _check_examples(problem)
    settings = problem.settings
    if not metarules:
        raise InputError(problem.source, "no metarules")
    limit = max_clauses or settings.clauselength
    start = time.perf_counter()
    mi = MetaInterpreter(problem.background, problem.target, metarules, vocabulary(problem),
                         settings.depth, settings.nodes,
                         None if settings.searchtime == float("inf") else settings.searchtime)
    best = _Best()
    positives, negatives = list(problem.positives), list(problem.negatives)
    found, message, exhausted = None, "", False
    try:
        for n in range(1, limit + 1):
            mi.max_clauses = n
            mi.signature = [problem.target]
            if on_level is not None:
                on_level(n)
            found = _search(mi, positives, negatives, settings.noise, best, uncovered)
            if found is not None:
                break
        else:
            message = f"no program of at most {limit} clauses proves every positive " \
                      f"with at most {settings.noise} negatives"
    except Exhausted as exc:
        message = f"search ran out of its budget ({exc}) at {mi.max_clauses} clauses; " \
                  f"best program found proves {max(best.proved, 0)} of {len(positives)} " \
                  "positives"
        found, exhausted = None, True
    program = found if found is not None else best.program
    theory = make_theory(problem, program, mi.nodes)
    invented = tuple(dict.fromkeys(indicator(h)[0] for h, _ in program
                                   if indicator(h) != problem.target))
    return MILResult(theory, exhausted, len(program), invented, mi.nodes,
                     time.perf_counter() - start, message)


def _search(mi: MetaInterpreter, positives: list, negatives: list, noise: int,
            best: _Best, uncovered: int = 0) -> list | None:
    """Prove the positives in order (an explicit stack of proof generators, so that
    backtracking into an earlier example needs no deep recursion); the first program
    covering at most ``noise`` negatives. A positive that has no proof under the
    program so far (and no proof that extends it) may be left out, at most
    ``uncovered`` of them; a positive that has a proof is never left out."""
    b = Bindings()
    stack = [mi.prove_one(positives[0], b, mi.depth)]
    proved = [False]
    skipped = 0
    counts: dict = {}
    while stack:
        try:
            next(stack[-1])
            if proved[-1] is not None:
                proved[-1] = True
        except StopIteration:
            stack.pop()
            was_proved = proved.pop()
            if was_proved is None:
                skipped -= 1
            elif not was_proved and skipped < uncovered:
                stack.append(_skip())
                proved.append(None)
                skipped += 1
            continue
        done = len(stack) - skipped
        if len(stack) == len(positives) or done > best.proved:
            clauses = mi.clauses(b)
        if done > best.proved:
            best.proved, best.negatives, best.program = done, 1 << 30, clauses
        if len(stack) < len(positives):
            stack.append(mi.prove_one(positives[len(stack)], b, mi.depth))
            proved.append(False)
            continue
        key = tuple(map(repr, clauses))
        covered = counts.get(key)
        if covered is None:
            covered = counts[key] = _count(mi, clauses, negatives, noise)
        if done == best.proved and covered < best.negatives:
            best.negatives, best.program = covered, clauses
        if covered <= noise:
            for gen in stack:
                gen.close()
            return clauses
    return None


def _skip() -> Iterator[None]:
    yield None


def _count(mi: MetaInterpreter, clauses: list, examples: list, stop: int) -> int:
    """How many ``examples`` the program proves (counting stops past ``stop + 1``)."""
    prover = mi.kb.prover(clauses)
    prover.depth, prover.tick = mi.depth, mi.tick
    count = 0
    for atom in examples:
        if prover.provable(atom):
            count += 1
            if count > stop:
                break
    return count


def make_theory(problem: Problem, clauses: Sequence[tuple], nodes: int) -> Theory:
    """The program as a Theory, target clauses first, each with ALEPH's counts: the
    examples whose proof (by the whole program) starts with that clause."""
    target = [c for c in clauses if indicator(c[0]) == problem.target]
    others = [c for c in clauses if indicator(c[0]) != problem.target]
    order = target + others
    prover = problem.background.prover(order)
    prover.depth = problem.settings.depth
    rules = []
    for head, body in order:
        rule = Rule.make(head, body)
        if indicator(head) == problem.target:
            pos = sum(proves_with(prover, (head, body), e) for e in problem.positives)
            neg = sum(proves_with(prover, (head, body), e) for e in problem.negatives)
        else:
            pos = neg = 0
        rules.append(rule.with_cover(pos, neg))
    rules = [r for r in rules if indicator(r.head) == problem.target] + \
        [r for r in rules if indicator(r.head) != problem.target]
    return Theory(problem.target, tuple(rules), nodes)
