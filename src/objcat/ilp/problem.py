"""An ILP problem: background knowledge, examples, mode language and ALEPH settings.

Read from ALEPH's classic three files (``stem.b`` with ``:- modeh/modeb/determination/
set`` directives and background clauses, ``stem.f`` positives, ``stem.n`` negatives) or
built in Python from terms. Everything a user can get wrong is checked here, once, with
an InputError naming the file: undefined predicates in modes, clashing argument types,
examples that do not match the head mode, no positives.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path

from objcat.errors import InputError
from objcat.ilp.engine import BUILTINS, KnowledgeBase
from objcat.ilp.settings import IGNORED_SETTINGS, Settings, coerce_setting
from objcat.prolog import (
    PString,
    ReadClause,
    Struct,
    Var,
    conjuncts,
    format_term,
    indicator,
    is_ground,
    make_list,
    parse_term,
    read_file,
)


@dataclass(frozen=True)
class ModeArg:
    kind: str   # '+' input, '-' output, '#' constant
    type: str


@dataclass(frozen=True)
class Mode:
    """``modeh/modeb(Recall, p(+t1, -t2, #t3))``; recall None means ``*`` (all answers)."""

    head: bool
    recall: int | None
    name: str
    args: tuple[ModeArg, ...]

    @property
    def key(self) -> tuple[str, int]:
        return self.name, len(self.args)

    def __str__(self) -> str:
        args = ",".join(a.kind + a.type for a in self.args)
        recall = "*" if self.recall is None else self.recall
        return f"{'modeh' if self.head else 'modeb'}({recall},{self.name}({args}))"

    @classmethod
    def of(cls, recall: int | str, name: str, *args: str, head: bool = False) -> Mode:
        """A mode from its parts, without Prolog text: ``Mode.of("*", "angle", "+plane",
        "+plane", "#anglebin")`` is ``modeb(*, angle(+plane, +plane, #anglebin))``."""
        for arg in args:
            if len(arg) < 2 or arg[0] not in "+-#":
                raise ValueError(f"mode argument {arg!r} must be +type, -type or #type")
        return cls(head, None if recall == "*" else int(recall), name,
                   tuple(ModeArg(a[0], a[1:]) for a in args))

    def term(self) -> object:
        """The declaration as a term: ``modeb(*, angle(+plane, +plane, #anglebin))``."""
        args = tuple(Struct(a.kind, (a.type,)) for a in self.args)
        atom = Struct(self.name, args) if args else self.name
        recall = "*" if self.recall is None else self.recall
        return Struct("modeh" if self.head else "modeb", (recall, atom))

    @classmethod
    def parse(cls, head: bool, recall, atom, source: str = "modes") -> Mode:
        if recall == "*":
            recall = None
        elif not (isinstance(recall, int) and recall >= 1):
            raise InputError(source, f"mode recall must be * or a positive integer, "
                             f"got {format_term(recall)}")
        if not isinstance(atom, Struct | str):
            raise InputError(source, f"mode template {format_term(atom)} is not an atom")
        args = []
        for arg in atom.args if isinstance(atom, Struct) else ():
            if not (isinstance(arg, Struct) and arg.functor in "+-#" and len(arg.args) == 1
                    and isinstance(arg.args[0], str)):
                raise InputError(source, f"mode argument {format_term(arg)} must be "
                                 "+type, -type or #type")
            args.append(ModeArg(arg.functor, arg.args[0]))
        return cls(head, recall, indicator(atom)[0], tuple(args))




@dataclass
class Problem:
    """Background knowledge + positive/negative examples + mode language + settings.

    ``background`` is a KnowledgeBase or an iterable of clause terms (facts and
    ``Head :- Body``); examples are ground atoms of the head mode's predicate.
    """

    background: KnowledgeBase | Iterable
    positives: Sequence
    negatives: Sequence = ()
    modes: Sequence[Mode] = ()
    settings: Settings = field(default_factory=Settings)
    determinations: Sequence[tuple[tuple[str, int], tuple[str, int]]] = ()
    source: str = "problem"
    notes: Sequence[str] = ()
    """Warnings for the user (ALEPH settings read but without effect here)."""

    def __post_init__(self):
        if not isinstance(self.background, KnowledgeBase):
            kb = KnowledgeBase()
            for clause in self.background:
                add_clause_term(kb, clause, self.source)
            self.background = kb
        self.positives = [_as_term(t, self.source) for t in self.positives]
        self.negatives = [_as_term(t, self.source) for t in self.negatives]
        self.modes = [m if isinstance(m, Mode) else parse_mode(m, self.source)
                      for m in self.modes]
        self.background.depth = self.settings.depth
        self.validate()

    @property
    def head_mode(self) -> Mode:
        return next(m for m in self.modes if m.head)

    @property
    def target(self) -> tuple[str, int]:
        return self.head_mode.key

    def reuse_concept(self, concept: str) -> None:
        """The paper's concept reuse (section 4) for ``concept``/1, a learned theory in the
        background: the modes ``concept(+T)``, ``concept_in(-T, +T)`` (the sub-sets of an
        example that are a ``concept``, ``part_rule``) and ``intersect(+T, +T)``, T the
        target's argument type. (A raw ``subset(-T, +T)`` mode would give each of a plane
        set's 2^n sub-sets a variable of its own.)"""
        if not self.background.defined((concept, 1)):
            raise InputError(self.source, f"concept {concept}/1 is not defined: give its "
                             "learned rules as background")
        head = self.head_mode
        if len(head.args) != 1:
            raise InputError(self.source, "concept reuse needs a one-argument target, not "
                             f"{self.target[0]}/{self.target[1]}")
        kind = head.args[0].type
        self.background.add_rule(*part_rule(concept))
        new = concept_modes([concept], kind)
        new = [m for m in new if m.key not in {old.key for old in self.modes}]
        self.modes = [*self.modes, *new]
        if self.determinations:
            self.determinations = [*self.determinations, *((self.target, m.key) for m in new)]
        self.validate()

    def body_modes(self) -> list[Mode]:
        """modeb declarations usable for the target (its determinations, else all)."""
        body = [m for m in self.modes if not m.head]
        allowed = {b for h, b in self.determinations if h == self.target}
        return [m for m in body if m.key in allowed] if allowed else body

    def validate(self) -> None:
        src = self.source
        heads = [m for m in self.modes if m.head]
        if not heads:
            raise InputError(src, "no modeh declaration (the target predicate)")
        if len({m.key for m in heads}) > 1:
            raise InputError(src, "several modeh predicates; learn one target at a time")
        kb = self.background
        types: dict[tuple[str, int, int], tuple[str, Mode]] = {}
        produced = {a.type for a in heads[0].args}
        for mode in self.modes:
            if not mode.head and not kb.defined(mode.key) and mode.key != self.target:
                raise InputError(src, f"{mode} names undefined predicate "
                                 f"{mode.name}/{len(mode.args)}")
            for pos, arg in enumerate(mode.args):
                seen = types.setdefault((mode.name, len(mode.args), pos), (arg.type, mode))
                if seen[0] != arg.type:
                    raise InputError(src, f"type clash: argument {pos + 1} of "
                                     f"{mode.name}/{len(mode.args)} is {seen[0]!r} in "
                                     f"{seen[1]} but {arg.type!r} in {mode}")
                if arg.kind == "-":
                    produced.add(arg.type)
        for mode in self.body_modes():
            for arg in mode.args:
                if arg.kind == "+" and arg.type not in produced:
                    raise InputError(src, f"type clash: {mode} takes input type "
                                     f"{arg.type!r} that no head or output argument has")
        for kind, examples in (("positive", self.positives), ("negative", self.negatives)):
            for term in examples:
                if not isinstance(term, Struct | str) or indicator(term) != self.target \
                        or not is_ground(term):
                    raise InputError(src, f"{kind} example {format_term(term)} is not a "
                                     f"ground {self.target[0]}/{self.target[1]} atom")
        if not self.positives:
            raise InputError(src, "no positive examples")

    @classmethod
    def from_files(cls, stem: str | os.PathLike[str], **settings) -> Problem:
        """Read ``stem.b``, ``stem.f`` and (if present) ``stem.n``, ALEPH style."""
        stem = Path(stem)
        if stem.suffix in (".b", ".f", ".n"):
            stem = stem.with_suffix("")
        b, f, n = (stem.with_suffix(s) for s in (".b", ".f", ".n"))
        if not b.exists():
            raise InputError(b, "no such file (expected ALEPH's stem.b, stem.f, stem.n)")
        if not f.exists():
            raise InputError(f, "no such file (the positive examples)")
        kb = KnowledgeBase()
        notes: list[str] = []
        modes, dets, values = read_background(read_file(b), kb, str(b), notes)
        negatives = _examples(n) if n.exists() else []
        base = Settings().with_(str(b), **values)
        return cls(kb, _examples(f), negatives, modes, base.with_("options", **settings),
                   dets, str(b), notes)


LOADING_DIRECTIVES = {("consult", 1), ("include", 1), ("ensure_loaded", 1),
                      ("load_files", 1), ("load_files", 2), ("[|]", 2)}
"""Directives that load another file: refused (the learner reads one ``.b`` file), so
that a file SWI-Prolog would load, or report missing, is not silently left out."""
EXAMPLE_FILE_SETTINGS = {"train_pos", "train_neg", "test_pos", "test_neg"}


def read_background(clauses: Sequence[ReadClause], kb: KnowledgeBase, source: str,
                    notes: list[str] | None = None):
    """Load a ``.b`` file's clauses into ``kb``; return (modes, determinations, settings).
    ALEPH settings without effect here are named once each in ``notes``.

    What this engine cannot mean as SWI-Prolog does is refused with file:line:col and
    the reason: loading other files, a cut, a clause body that is not a goal, and a rule
    that calls a predicate nothing defines (SWI raises an existence error when it runs).
    """
    modes, dets, values = [], [], {}
    rules: list[tuple[str, object, list]] = []
    for clause in clauses:
        where = f"{source}:{clause.line}:{clause.col}"
        directive = _directive(clause)
        if directive is None:
            add_clause_term(kb, clause.term, where)
            term = clause.term
            if isinstance(term, Struct) and term.functor == ":-" and len(term.args) == 2:
                rules.append((where, term.args[0], conjuncts(term.args[1])))
            continue
        name = indicator(directive)[0] if isinstance(directive, Struct | str) else None
        args = directive.args if isinstance(directive, Struct) else ()
        if isinstance(directive, Struct) and directive.indicator in LOADING_DIRECTIVES:
            raise InputError(where, f":- {format_term(directive)}: loading other files is "
                             "not supported; put their clauses in this file")
        if name == "set" and len(args) == 2 and args[0] in EXAMPLE_FILE_SETTINGS:
            raise InputError(where, f"set({args[0]}, ...) is not supported: the examples "
                             "are read from STEM.f and STEM.n")
        if name in ("modeh", "modeb") and len(args) == 2:
            modes.append(Mode.parse(name == "modeh", args[0], args[1], where))
        elif name == "determination" and len(args) == 2:
            dets.append((_pred_ind(args[0], where), _pred_ind(args[1], where)))
        elif name == "dynamic" and len(args) == 1:
            for spec in conjuncts(args[0]):
                kb.declare(_pred_ind(spec, where))
        elif name == "set" and len(args) == 2:
            key, value = args
            if key in IGNORED_SETTINGS:
                note = f"{where}: ALEPH setting {key} is read but has no effect in objcat"
                if notes is not None and not any(f" setting {key} " in n for n in notes):
                    notes.append(note)
            elif key not in {fl.name for fl in fields(Settings)}:
                raise InputError(where, f"unknown setting {format_term(key)}")
            else:
                values[key] = coerce_setting(key, value, where)
    check_defined(kb, rules, {m.key for m in modes if m.head})
    return modes, dets, values


def check_defined(kb: KnowledgeBase, rules, targets: set) -> None:
    """Every goal of every rule names a predicate the knowledge base defines (or the
    learning target): SWI-Prolog would raise an existence error where our engine would
    quietly fail."""
    for where, head, body in rules:
        if indicator(head) in BUILTINS:
            continue  # replaced by the engine's own definition
        for goal in body:
            goal = goal.args[0] if isinstance(goal, Struct) and goal.functor == "\\+" \
                and len(goal.args) == 1 else goal
            key = indicator(goal)
            if not kb.defined(key) and key not in targets:
                raise InputError(where, f"{format_term(head)} calls {key[0]}/{key[1]}, which "
                                 "no clause defines (SWI-Prolog: existence error)")


def python_term(value):
    """A Python value as a Prolog term: lists and tuples become Prolog lists."""
    if isinstance(value, list | tuple):
        return make_list([python_term(v) for v in value])
    return value


def _directive(clause: ReadClause):
    term = clause.term
    if isinstance(term, Struct) and term.functor == ":-" and len(term.args) == 1:
        return term.args[0]
    return None


def _pred_ind(term, where: str) -> tuple[str, int]:
    if isinstance(term, Struct) and term.functor == "/" and isinstance(term.args[0], str) \
            and isinstance(term.args[1], int):
        return term.args[0], term.args[1]
    raise InputError(where, f"expected Name/Arity, got {format_term(term)}")


def _examples(path: Path) -> list:
    out = []
    for clause in read_file(path):
        if _directive(clause) is not None:
            continue
        if not is_ground(clause.term) or (isinstance(clause.term, Struct)
                                          and clause.term.functor == ":-"):
            raise InputError(f"{path}:{clause.line}:{clause.col}",
                             f"example {format_term(clause.term)} is not a ground atom")
        out.append(clause.term)
    return out


def add_clause_term(kb: KnowledgeBase, term, where: str = "background") -> None:
    """Add a fact or ``Head :- Body`` term; directives are skipped."""
    if isinstance(term, Struct) and term.functor == ":-" and len(term.args) == 2:
        head, body = term.args
        if not isinstance(head, Struct | str):
            raise InputError(where, f"clause head {format_term(head)} is not an atom")
        if indicator(head) not in BUILTINS:
            for goal in conjuncts(body):
                _check_goal(goal, where)
        try:
            kb.add_clause(head, conjuncts(body))
        except InputError as exc:
            raise InputError(where, exc.problem) from None
    elif isinstance(term, Struct) and term.functor == ":-":
        return
    elif isinstance(term, Struct | str) and not isinstance(term, int | float):
        kb.add_clause(term)
    else:
        raise InputError(where, f"{format_term(term)} is not a clause")


CONTROL = {("!", 0): "the cut (!)", (";", 2): "disjunction (;)",
           ("->", 2): "if-then-else (->)", ("*->", 2): "soft-cut (*->)"}


def _check_goal(goal, where: str) -> None:
    """A body goal the engine can answer as SWI-Prolog would, or an InputError."""
    if isinstance(goal, Var):
        raise InputError(where, f"a variable goal ({goal}) is not supported")
    if not isinstance(goal, Struct | str) or isinstance(goal, PString):
        raise InputError(where, f"body goal {format_term(goal)} is not callable "
                         "(SWI-Prolog: type_error(callable))")
    control = CONTROL.get(indicator(goal))
    if control is not None:
        raise InputError(where, f"{control} in a background clause is not supported by "
                         "this engine (it would not mean what it means in SWI-Prolog)")


def concept_modes(concepts: Sequence[str], kind: str) -> list[Mode]:
    """The modeb declarations of concept reuse (``Problem.reuse_concept``) for learned
    ``concepts`` of examples of type ``kind``: per concept C ``C(+kind)`` and its
    generator ``C_in(-kind, +kind)`` (``part_rule``), then ``intersect/2``."""
    modes = [m for c in concepts for m in (Mode.of(1, c, f"+{kind}"),
                                           Mode.of("*", f"{c}_in", f"-{kind}", f"+{kind}"))]
    return modes + [Mode.of(1, "intersect", f"+{kind}", f"+{kind}")] if concepts else modes


def part_rule(concept: str) -> tuple[Struct, tuple[Struct, ...]]:
    """``C_in(S, A) :- subset(S, A), C(S).``: the sub-sets of A that are a C.

    The paper's ``subset(S, A), C(S)`` as one literal. With ``subset/2`` as a mode of its
    own, each of a plane set's 2^n sub-sets gets its own variable in the bottom clause and
    the search spends its nodes (and tables of 4^n rows per example) on pairs of sub-sets
    that are no C; this generator only names the sub-sets that are.
    """
    part, whole = Var("S"), Var("A")
    return (Struct(f"{concept}_in", (part, whole)),
            (Struct("subset", (part, whole)), Struct(concept, (part,))))


def parse_mode(text: str, source: str = "modes") -> Mode:
    """``"modeb(*, member(-plane, +planeset))"`` as a Mode."""
    term = parse_term(text, source)
    if not (isinstance(term, Struct) and term.functor in ("modeh", "modeb")
            and len(term.args) == 2):
        raise InputError(source, f"not a modeh/modeb declaration: {text}")
    return Mode.parse(term.functor == "modeh", term.args[0], term.args[1], source)


def _as_term(term, source: str):
    return parse_term(term, source) if isinstance(term, str) and "(" in term else term
