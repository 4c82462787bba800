"""The one Prolog reader: text to terms of :mod:`objcat.prolog.terms`, as SWI-Prolog reads it.

Standard Edinburgh syntax with the operator table of :mod:`objcat.prolog.ops` (SWI-Prolog's
plus ALEPH's ``#``): facts, rules, directives, quoted atoms with escapes, numbers
(``0'c``, ``0x1F``, floats, exponents, integers of any length), strings, lists, curly
terms, ``%`` and ``/* */`` comments, and the file's own ``:- op(P, T, Name)`` directives.
Errors are InputErrors whose source is ``file:line:col`` so an editor can jump to the spot.

Input size is unbounded, so Python's stack never grows with it: the parser's steps are
generators. While fewer than ``_SHALLOW`` are active they run each other by ``yield from``
(recursion that Python does in C: ordinary clauses read fast); a deeper one is handed to
the explicit stack of :func:`_run`, so a term 10,000 levels deep, an operator chain or a
list of any length reads like a short one.
"""

from __future__ import annotations

import re
from collections.abc import Generator
from dataclasses import dataclass

from objcat.errors import InputError
from objcat.io.files import read_text
from objcat.prolog.numbers import int_from_digits, int_text
from objcat.prolog.ops import OpTable, default_ops
from objcat.prolog.terms import NIL, PString, Struct, Var, list_items, make_list

_SYMBOL_CHARS = "+-*/\\^<>=~:.?@#&$"
_FAST_DIGITS = 15
"""Longer numbers go through the full reader (which reads integers of any length)."""
_TOKEN = re.compile(r"""
    (?P<ws>\s+|%[^\n]*|/\*.*?\*/)
  | (?P<num>0'(?:\\.|''|[^\\])|0x[0-9a-fA-F]+|0o[0-7]+|0b[01]+
       |\d[\d_]*(?:\.\d+)?(?:[eE][+-]?\d+)?)
  | (?P<word>[^\W\d]\w*)
  | (?P<qatom>'(?:[^'\\\n]|''|\\(?:x[0-9a-fA-F]+\\|[0-7]+\\|\n|.))*')
  | (?P<str>"(?:[^"\\\n]|""|\\(?:x[0-9a-fA-F]+\\|[0-7]+\\|\n|.))*")
  | (?P<bq>`(?:[^`\\\n]|``|\\(?:x[0-9a-fA-F]+\\|[0-7]+\\|.))*`)
  | (?P<punct>[()\[\]{},|])
  | (?P<sym>[+\-*/\\^<>=~:.?@#&$]+)
  | (?P<solo>[!;])
""", re.VERBOSE | re.DOTALL)

_END_AFTER = " \t\r\n%"
"""What may follow the '.' that ends a clause."""
_LAID_TOKEN = re.compile(r"((?>(?:\s+|%[^\n]*|/\*.*?\*/)*))(?:" + _TOKEN.pattern.split(
    "(?P<ws>\\s+|%[^\\n]*|/\\*.*?\\*/)\n  |", 1)[1] + ")", re.VERBOSE | re.DOTALL)
"""Layout (read atomically, as the ws alternative of _TOKEN reads it piece by piece)
and the token after it."""
_LAYOUT = re.compile(r"(?:\s+|%[^\n]*|/\*.*?\*/)*", re.DOTALL)
_SIMPLE_ARG = r"(?:[a-z][A-Za-z0-9_]*|'[^'\\\n]*'|-?\d+(?:\.\d+(?:[eE][+-]?\d+)?)?)"
_ARG = rf"(?:{_SIMPLE_ARG}|\[\s*(?:{_SIMPLE_ARG}\s*(?:,\s*{_SIMPLE_ARG}\s*)*)?\])"
_FAST_FACT = re.compile(rf"([a-z][A-Za-z0-9_]*)\(\s*({_ARG}\s*(?:,\s*{_ARG}\s*)*)\)\.(?=\s|%|$)")
_FAST_TOKEN = re.compile(r"\s*(?:([a-z][A-Za-z0-9_]*)|'([^'\\\n]*)'|"
                         r"(-?\d+\.\d+(?:[eE][+-]?\d+)?)|(-?\d+)|(\[)|(\])|(,))")


def _fast_args(text: str) -> tuple | None:
    """Arguments of a simple ground fact (atoms, numbers, flat lists), None if unsure."""
    args, stack, pos = [], None, 0
    while pos < len(text):
        m = _FAST_TOKEN.match(text, pos)
        if m is None:
            return None if text[pos:].strip() else tuple(args)
        pos = m.end()
        name, quoted, real, integer, opened, closed, _ = m.groups()
        if opened:
            stack = []
            continue
        if closed:
            args.append(make_list(stack))
            stack = None
            continue
        if len(real or integer or "") > _FAST_DIGITS or (real and "e" in real.lower()):
            return None  # the full reader says what is wrong (or right) with it
        if name is not None or quoted is not None or real is not None or integer is not None:
            value = name if name is not None else quoted if quoted is not None else \
                float(real) if real is not None else int(integer)
            (args if stack is None else stack).append(value)
    return tuple(args)


_ESC = {"n": "\n", "t": "\t", "r": "\r", "a": "\a", "b": "\b", "f": "\f", "v": "\v",
        "0": "\0", "\\": "\\", "'": "'", '"': '"', "`": "`", "e": "\x1b", "s": " "}


@dataclass(slots=True)
class Token:
    kind: str          # name, var, num, str, punct, end, eof
    value: object
    pos: int
    layout_before: bool  # whitespace precedes (tells "foo (" from "foo(")


@dataclass(frozen=True)
class ReadClause:
    """A clause or directive as read, with where it started (for error messages)."""

    term: object
    line: int
    col: int


def _run(goal: Generator | tuple, reader: _Reader):
    """Run a parsing generator and every generator it yields (the sub-terms it asks for
    once ``reader.depth`` steps are running by ``yield from``) with an explicit stack:
    each ``yield sub`` is a call, the value sent back its result (``yield (value,)``
    hands back a value at once; the steps take such values without yielding them). So
    the depth of a term is bounded by memory, not by Python's stack."""
    if type(goal) is tuple:  # a leaf nothing extends (a clause that is one atom)
        return goal[0]
    stack, depths, value = [goal], [], None
    reader.depth = 0
    try:
        while True:
            try:
                sub = stack[-1].send(value)
            except StopIteration as done:
                stack.pop()
                if not stack:
                    return done.value
                value = done.value
                reader.depth = depths.pop()
                continue
            if type(sub) is tuple:  # a sub-term read without a frame of its own
                value = sub[0]
                continue
            stack.append(sub)
            depths.append(reader.depth)
            reader.depth = 0  # the new frame recurses afresh (its own chain in C)
            value = None
    finally:
        for gen in reversed(stack):  # after an error: let each frame clean up
            gen.close()


_NOT = object()  # no leaf here
_SHALLOW = 150
"""Steps this deep run each other by ``yield from`` (recursion, fast); deeper ones are
handed to :func:`_run`, so Python's stack holds at most this many of them at a time."""
_ENDS = {"args": (",", ")"), "list": (",", "]", "|"), None: (")", "}")}


class _Reader:
    def __init__(self, text: str, source: str):
        self.text, self.source = text, source
        self.ops: OpTable = default_ops()
        # the three tables, changed in place by op/3 directives (looked up per token)
        self._infix, self._prefix, self._postfix = (
            self.ops["infix"], self.ops["prefix"], self.ops["postfix"])
        self.tokens: list[Token] = []
        self.i = 0
        self.depth = 0  # steps running by yield from in the current _run frame
        self.contexts: list[str | None] = [None]  # what the term being read is part of
        self._line_starts = [0] + [m.end() for m in re.finditer("\n", text)]

    # -- positions and errors
    def where(self, pos: int) -> tuple[int, int]:
        lo, hi = 0, len(self._line_starts) - 1
        while lo < hi:
            mid = (lo + hi + 1) // 2
            if self._line_starts[mid] <= pos:
                lo = mid
            else:
                hi = mid - 1
        return lo + 1, pos - self._line_starts[lo] + 1

    def error(self, pos: int, problem: str) -> InputError:
        line, col = self.where(pos)
        return InputError(f"{self.source}:{line}:{col}", f"syntax error: {problem}")

    # -- tokens
    def tokenize(self, pos: int = 0) -> int:
        """Tokens of one clause from ``pos`` (through its end token); returns the new pos.
        One match reads the layout before a token and the token (:data:`_LAID_TOKEN`); the
        rest (layout at the end of the text, errors) goes through :meth:`_token_at`."""
        self.tokens, self.i = [], 0
        tokens, text, layout, size = self.tokens, self.text, True, len(self.text)
        append, laid = self.tokens.append, _LAID_TOKEN.match
        while pos < size:
            m = laid(text, pos)
            if m is None:
                pos, layout = self._token_at(pos, layout)
                if pos < 0:
                    return -pos
                continue
            kind = m.lastgroup
            start, end = m.span(kind)
            if start > pos:
                layout = True
            value, pos = text[start:end], end
            if kind == "word":  # SWI: a capital (any script) or _ starts a variable
                first = value[0]
                append(Token("var" if first == "_" or first.isupper() else "name", value,
                             start, layout))
            elif kind == "punct":
                append(Token("punct", value, start, layout))
            elif kind == "sym" and value[-1] == "." and (pos == size or text[pos] in _END_AFTER):
                if len(value) > 1:
                    append(Token("name", value[:-1], start, layout))
                    append(Token("end", ".", pos - 1, False))
                else:
                    append(Token("end", ".", start, layout))
                return pos
            elif kind == "sym" or kind == "solo":
                append(Token("name", value, start, layout))
            else:
                append(self._token(kind, value, start, layout))
            layout = False
        tokens.append(Token("eof", None, size, True))
        return size

    def _token_at(self, pos: int, layout: bool) -> tuple[int, bool]:
        """Layout or one token at ``pos`` the slow way (where :data:`_LAID_TOKEN` does not
        match): the new pos and layout flag, or ``(-pos, layout)`` after the end token."""
        text = self.text
        m = _TOKEN.match(text, pos)
        if m is None:
            if text.startswith("/*", pos):
                raise self.error(pos, "unterminated block comment")
            if text[pos] in "'\"`":
                raise self.error(pos, "unterminated quoted atom or string")
            raise self.error(pos, f"unexpected character {text[pos]!r}")
        kind, value = m.lastgroup, m.group()
        if kind == "ws":
            return m.end(), True
        if kind == "sym" and value.endswith(".") and (
                m.end() == len(text) or text[m.end()] in _END_AFTER):
            if len(value) > 1:
                self.tokens.append(Token("name", value[:-1], pos, layout))
                self.tokens.append(Token("end", ".", m.end() - 1, False))
            else:
                self.tokens.append(Token("end", ".", pos, layout))
            return -m.end(), layout
        if kind == "word":
            kind = "var" if value[0] == "_" or value[0].isupper() else "name"
            self.tokens.append(Token(kind, value, pos, layout))
        else:
            self.tokens.append(self._token(kind, value, pos, layout))
        return m.end(), False

    def _token(self, kind: str, value: str, pos: int, layout: bool) -> Token:
        """The token of a match other than a word or an end."""
        if kind == "num":
            return Token("num", self._number(value, pos), pos, layout)
        if kind == "qatom":
            return Token("qname", self._unquote(value, pos), pos, layout)
        if kind == "str" or kind == "bq":
            return Token("str", PString(self._unquote(value, pos)), pos, layout)
        if kind in ("sym", "solo"):
            return Token("name", value, pos, layout)
        return Token(kind, value, pos, layout)  # punct

    def _number(self, text: str, pos: int):
        if text.startswith("0'"):
            body = text[2:]
            if body.startswith("\\"):
                return ord(self._unquote("'" + body + "'", pos))
            return ord(body[0])
        text = text.replace("_", "")
        for prefix, base in (("0x", 16), ("0o", 8), ("0b", 2)):
            if text.startswith(prefix):
                return int(text[2:], base)
        if "." in text or "e" in text or "E" in text:
            value = float(text)
            if value in (float("inf"), float("-inf")):
                raise self.error(pos, f"float {text} is out of range")
            return value
        return int_from_digits(text)  # any length, as SWI-Prolog's unbounded integers

    def _unquote(self, text: str, pos: int) -> str:
        quote, body, out, k = text[0], text[1:-1], [], 0
        while k < len(body):
            c = body[k]
            if c == quote:          # doubled quote
                out.append(quote)
                k += 2
                continue
            if c != "\\":
                out.append(c)
                k += 1
                continue
            nxt = body[k + 1]
            if nxt == "\n":
                k += 2
            elif nxt == "x":
                m = re.match(r"x([0-9a-fA-F]+)\\?", body[k + 1:])
                if not m or int(m.group(1), 16) > 0x10FFFF:
                    raise self.error(pos + k + 1, "bad \\x escape")
                out.append(chr(int(m.group(1), 16)))
                k += 1 + m.end()
            elif nxt in "01234567":
                m = re.match(r"([0-7]+)\\?", body[k + 1:])
                if int(m.group(1), 8) > 0x10FFFF:
                    raise self.error(pos + k + 1, "octal escape beyond Unicode")
                out.append(chr(int(m.group(1), 8)))
                k += 1 + m.end()
            elif nxt in _ESC:
                out.append(_ESC[nxt])
                k += 2
            else:
                raise self.error(pos + k + 1, f"undefined escape sequence \\{nxt}")
        return "".join(out)

    # -- parsing
    def peek(self) -> Token:
        return self.tokens[self.i]

    def next(self) -> Token:
        tok = self.tokens[self.i]
        self.i += 1
        return tok

    def expect(self, value: str) -> Token:
        tok = self.next()
        if tok.kind not in ("punct", "name") or tok.value != value:
            raise self.error(tok.pos, f"expected {value!r}, found {self._show(tok)}")
        return tok

    @staticmethod
    def _show(tok: Token) -> str:
        if tok.kind == "num" and type(tok.value) is int and abs(tok.value) >= 10 ** 40:
            return f"an integer of {len(int_text(abs(tok.value)))} digits"  # repr refuses
        return {"eof": "end of file", "end": "'.'"}.get(tok.kind, repr(tok.value))

    def clauses(self) -> list[ReadClause]:
        out, pos, text = [], 0, self.text
        line, line_start, counted = 1, 0, 0
        while True:
            layout = _LAYOUT.match(text, pos)
            pos = layout.end()
            if pos >= len(text):
                if text.startswith("/*", pos - 2) and not text.endswith("*/"):
                    raise self.error(pos, "unterminated block comment")
                break
            newlines = text.count("\n", counted, pos)
            if newlines:
                line += newlines
                line_start = text.rfind("\n", counted, pos) + 1
            counted = pos
            where = (line, pos - line_start + 1)
            fast = _FAST_FACT.match(text, pos)
            if fast is not None:                   # a plain ground fact: no tokenizer
                args = _fast_args(fast.group(2))
                if args is not None:
                    out.append(ReadClause(Struct(fast.group(1), args), *where))
                    pos = fast.end()
                    continue
            pos = self.tokenize(pos)
            if self.peek().kind == "eof":
                raise self.error(len(text), "end of file in clause (missing '.')") \
                    if len(self.tokens) > 1 else self.error(pos, "unexpected end of file")
            self.varmap: dict[str, Var] = {}
            self.anon = 0
            self.contexts = [None]
            term = _run(self.parse(1200), self)
            tok = self.next()
            if tok.kind != "end":
                raise self.error(tok.pos, f"operator expected, found {self._show(tok)}")
            if isinstance(term, Struct) and term.functor == ":-" and len(term.args) == 1:
                self._directive_op(term.args[0])
            out.append(ReadClause(term, *where))
        return out

    def _directive_op(self, goal) -> None:
        if isinstance(goal, Struct) and goal.functor == "op" and len(goal.args) == 3:
            priority, kind, names = goal.args
            items = list_items(names) if isinstance(names, Struct) else [names]
            table = {"fx": "prefix", "fy": "prefix", "xf": "postfix",
                     "yf": "postfix"}.get(str(kind), "infix")
            for name in items or ():
                if isinstance(name, str) and isinstance(priority, int):
                    if priority == 0:
                        self.ops[table].pop(name, None)
                    else:
                        self.ops[table][name] = (priority, str(kind))

    def _acts_infix(self, tok: Token) -> bool:
        """Whether an infix operator name after a prefix operator is the infix operator
        (``- = a``: ``-`` is an atom) rather than the prefix operator's atom operand
        (``- ^``, ``[- ^|T]``), as SWI-Prolog decides: by what follows it."""
        if not ((tok.kind == "name" or (tok.kind == "qname" and tok.value == "|"))
                and tok.value in self.ops["infix"] and tok.value not in self.ops["prefix"]):
            return False  # ('|' quoted is still the bar: SWI-Prolog refuses ~ '|' b)
        return self._operand_after(tok)

    def _no_dict(self, nxt: Token) -> None:
        """SWI-Prolog reads ``Tag{...}`` in operand position as a dict (``a{}``,
        ``-{x}``, ``_{k: v}``); objcat has no dicts, so it refuses them."""
        if nxt.kind == "punct" and nxt.value == "{" and not nxt.layout_before:
            raise self.error(nxt.pos, "SWI-Prolog reads Tag{...} as a dict, which objcat "
                             "does not support (a space before '{' makes it a term)")

    def _arg_max(self, name: str) -> int:
        prec, kind = self.ops["prefix"][name]
        return prec - 1 if kind == "fx" else prec

    def _prefix_operand(self, nxt: Token, arg_max: int) -> bool:
        """Whether a prefix operator applies to what follows it (else it is an atom).
        SWI-Prolog decides an infix operator name after it by priority alone: one that
        fits the argument is an atom operand (``- ^`` is -(^), ``\\+ ^ - a`` is
        \\+(-(^, a)), ``\\+ = a`` an error), one that does not is the infix operator
        (``- = a`` is =(-, a), ``\\+ ; b`` is ;(\\+, b)); quoted '|' is still the bar."""
        if nxt.kind == "punct" and nxt.value == "," and self.contexts[-1] is None:
            return self.ops["infix"][","][0] <= arg_max  # :- , a: an error, as in SWI
        infix_name = (nxt.kind == "name" or (nxt.kind == "qname" and nxt.value == "|")) \
            and nxt.value in self.ops["infix"] and nxt.value not in self.ops["prefix"]
        if not infix_name:
            return self._is_term_start(nxt)
        after = self.tokens[self.i + 1] if self.i + 1 < len(self.tokens) else None
        if nxt.kind == "name" and after is not None and after.kind == "punct" \
                and after.value == "(" and not after.layout_before:
            return True  # - =(a, b): a call
        return self.ops["infix"][nxt.value][0] <= arg_max

    def _is_term_start(self, tok: Token) -> bool:
        if tok.kind in ("var", "num", "str", "qname"):
            return True
        if tok.kind == "punct":
            return tok.value in "([{"
        if tok.kind == "name":
            return tok.value not in self.ops["infix"] or tok.value in self.ops["prefix"]
        return False

    def _leaf(self):
        """The next token as a whole term when it is one whatever follows (a number, a
        string, a variable, an atom that is no operator and opens no argument list), read
        without a generator frame (most arguments are such leaves); else _NOT."""
        tok = self.tokens[self.i]
        kind, value = tok.kind, tok.value
        if kind == "num" or kind == "str":
            self.i += 1
            return value
        if kind == "var" or (kind == "qname" and value != "|") or (
                kind == "name" and value not in self._infix
                and value not in self._prefix and value not in self._postfix):
            nxt = self.tokens[self.i + 1]  # a name is never the clause's last token
            if nxt.kind == "punct" and nxt.value in "({" and not nxt.layout_before:
                return _NOT  # a call, or a dict that primary refuses
            if kind == "var":
                self.i += 1
                return self._var(value)
            self.i += 1
            return value
        return _NOT

    def _var(self, name: str) -> Var:
        if name == "_":
            self.anon += 1
            return Var(f"_G{self.anon}")
        var = self.varmap.get(name)
        if var is None:
            var = self.varmap[name] = Var(name)
        return var

    def _may_continue(self) -> bool:
        """Whether the next token can be an infix or postfix operator."""
        tok = self.tokens[self.i]
        return tok.kind == "name" or (tok.kind == "punct" and tok.value in (",", "|"))

    def parse(self, max_prec: int):
        """A term of priority up to ``max_prec``: a generator for :func:`_run`, or
        ``(term,)`` when it is a leaf nothing can extend."""
        leaf = self._leaf()
        if leaf is not _NOT and not self._may_continue():
            return (leaf,)
        return self._parse(max_prec, leaf)

    def _parse(self, max_prec: int, leaf):
        if leaf is _NOT:
            sub = self.primary(max_prec)
            if type(sub) is tuple:
                left, left_prec = sub[0]
            elif self.depth < _SHALLOW:  # recurse (in C) while shallow
                self.depth += 1
                left, left_prec = yield from sub
                self.depth -= 1
            else:  # hand the sub-term to _run's explicit stack
                left, left_prec = yield sub
        else:
            left, left_prec = leaf, 0
        sub = self._continue(left, left_prec, max_prec, None)
        if type(sub) is tuple:
            result = sub[0]
        elif self.depth < _SHALLOW:  # recurse (in C) while shallow
            self.depth += 1
            result = yield from sub
            self.depth -= 1
        else:  # hand the sub-term to _run's explicit stack
            result = yield sub
        return result[0]

    def argument(self, context: str | None):
        """An argument (``args``), a list element (``list``) or a bracketed term (None).
        Like SWI-Prolog, an argument may be an operator term of any priority (``f(a :- b)``,
        ``f(a ; b)``); only the comma (and in a list the bar) ends it."""
        leaf = self._leaf()
        if leaf is not _NOT:
            tok = self.tokens[self.i]
            if tok.kind == "punct" and tok.value in _ENDS[context]:
                return (leaf,)
        return self._argument(context, leaf)

    def _argument(self, context: str | None, leaf):
        self.contexts.append(context)
        sub = self._parse(1200, leaf)
        if type(sub) is tuple:
            term = sub[0]
        elif self.depth < _SHALLOW:  # recurse (in C) while shallow
            self.depth += 1
            term = yield from sub
            self.depth -= 1
        else:  # hand the sub-term to _run's explicit stack
            term = yield sub
        self.contexts.pop()
        return term

    def _infix_op(self, tok: Token) -> tuple[str, int, str] | None:
        """(name, priority, type) when ``tok`` is an infix operator here."""
        name = tok.value
        if tok.kind == "qname" and name == "|":  # quoted, SWI-Prolog's bar is infix even
            op = self.ops["infix"].get("|")       # in a list or an argument: [a '|' b]
            return None if op is None else ("|", op[0], op[1])
        if not (tok.kind == "name" or (tok.kind == "punct" and name in (",", "|"))):
            return None
        if tok.kind == "punct" and self.contexts[-1] is not None and (
                name == "," or self.contexts[-1] == "list"):
            return None
        op = self._infix.get(name)
        if op is None:
            return None
        # SWI-Prolog 7 reads an infix bar as '|'(A, B) (priority 1105), not as ;/2
        return name, op[0], op[1]

    def _step(self, left_prec: int, max_prec: int, stop_xfy: int | None):
        """(name, priority, type) of the postfix or infix operator that extends a term of
        priority ``left_prec`` here, None when the term ends."""
        tok = self.tokens[self.i]
        post = self._postfix.get(tok.value) if tok.kind == "name" else None
        if post is not None and post[0] <= max_prec and left_prec <= (
                post[0] - 1 if post[1] == "xf" else post[0]):
            return tok.value, post[0], post[1]
        op = self._infix_op(tok)
        if op is None:
            return None
        name, prec, kind = op
        if prec > max_prec:
            return None
        la = prec - 1 if kind[0] == "x" else prec
        if left_prec > la:
            return None
        if kind == "xfy" and prec == stop_xfy:
            return None
        return op

    def _continue(self, left, left_prec: int, max_prec: int, stop_xfy: int | None):
        """``left`` extended by the operators that follow: ``((left, left_prec),)`` at once
        when none does (most operands), else an :meth:`_infix_loop` generator."""
        step = self._step(left_prec, max_prec, stop_xfy)
        if step is None:
            return ((left, left_prec),)
        return self._infix_loop(left, max_prec, stop_xfy, step)

    def _infix_loop(self, left, max_prec: int, stop_xfy: int | None, step):
        while step is not None:
            name, prec, kind = step
            self.next()
            if kind == "xf" or kind == "yf":
                left, left_prec = Struct(name, (left,)), prec
            elif kind != "xfy":
                ra = prec - 1 if kind[2] == "x" else prec
                sub = self.parse(ra)
                if type(sub) is tuple:
                    right = sub[0]
                elif self.depth < _SHALLOW:  # recurse (in C) while shallow
                    self.depth += 1
                    right = yield from sub
                    self.depth -= 1
                else:  # hand the sub-term to _run's explicit stack
                    right = yield sub
                left, left_prec = Struct(name, (left, right)), prec
            else:
                operands, names = [left], [name]
                while True:
                    operand = self._leaf()
                    if operand is _NOT:
                        sub = self.primary(prec)
                        if type(sub) is tuple:
                            operand, oprec = sub[0]
                        elif self.depth < _SHALLOW:  # recurse (in C) while shallow
                            self.depth += 1
                            operand, oprec = yield from sub
                            self.depth -= 1
                        else:  # hand the sub-term to _run's explicit stack
                            operand, oprec = yield sub
                    else:
                        oprec = 0
                    if self._may_continue():
                        sub = self._continue(operand, oprec, prec, prec)
                        if type(sub) is tuple:
                            operand, oprec = sub[0]
                        elif self.depth < _SHALLOW:  # recurse (in C) while shallow
                            self.depth += 1
                            operand, oprec = yield from sub
                            self.depth -= 1
                        else:  # hand the sub-term to _run's explicit stack
                            operand, oprec = yield sub
                    operands.append(operand)
                    nxt = self._infix_op(self.peek())
                    if nxt is None or nxt[1] != prec or nxt[2] != "xfy" or oprec > prec - 1:
                        break
                    names.append(nxt[0])
                    self.next()
                right = operands.pop()
                while names:
                    right = Struct(names.pop(), (operands.pop(), right))
                left, left_prec = right, prec
            step = self._step(left_prec, max_prec, stop_xfy)
        return left, left_prec

    def primary(self, max_prec: int):
        """The term that starts here, before any infix or postfix operator: ``((term,
        priority),)`` when it is read at once (an atom, a number, a variable), else a
        generator for :func:`_run` (brackets, lists, calls, prefix operator terms)."""
        tok = self.next()
        kind, value = tok.kind, tok.value
        if kind == "num":
            return ((value, 0),)
        if kind == "str":
            return ((value, 0),)
        if kind == "var":
            self._no_dict(self.peek())
            return ((self._var(value), 0),)
        if kind == "punct":
            if value == "(":
                return self._bracketed(")")
            if value == "[":
                if self.peek().kind == "punct" and self.peek().value == "]":
                    self.next()
                    return self._maybe_call(NIL)
                return self._list()
            if value == "{":
                if self.peek().kind == "punct" and self.peek().value == "}":
                    self.next()
                    return self._maybe_call("{}")
                return self._bracketed("}")
            raise self.error(tok.pos, f"unexpected {value!r}")
        if kind in ("name", "qname"):
            nxt = self.peek()
            if nxt.kind == "punct" and nxt.value == "(" and not nxt.layout_before:
                return self._maybe_call(value)
            self._no_dict(nxt)
            if kind == "name" and value == "-" and nxt.kind == "num" and not nxt.layout_before:
                self.next()
                return ((-nxt.value, 0),)
            if kind == "name" and value in self.ops["prefix"] and self._prefix_operand(
                    nxt, self._arg_max(value)):
                prec = self.ops["prefix"][value][0]
                if prec > max_prec:  # SWI-Prolog: a = \+ b is a priority clash
                    raise self.error(tok.pos, "operator priority clash")
                return self._prefix_term(value, prec, self._arg_max(value))
            if kind == "name" and value in self.ops["prefix"] and nxt.kind == "punct" \
                    and nxt.value == "|" and self.contexts[-1] != "list":
                raise self.error(nxt.pos, "operator priority clash")  # as SWI-Prolog: - | a
            if kind == "name" and value in self.ops["prefix"]:
                # an operator as an atom: a prefix one keeps its priority where it fits
                # (- \+ ; b is ;(-(\+), b), a = \+ is =(a, \+)); an infix one is a
                # plain operand (^ ** ^)
                prec = self.ops["prefix"][value][0]
                return ((value, (prec if prec <= max_prec else 0)),)
            return ((value, 0),)
        if kind == "end":
            raise self.error(tok.pos, "unexpected end of clause")
        raise self.error(tok.pos, f"unexpected {self._show(tok)}")

    def _bracketed(self, close: str):
        """``( term )`` or ``{ term }`` after its opening bracket."""
        sub = self.argument(None)
        if type(sub) is tuple:
            term = sub[0]
        elif self.depth < _SHALLOW:  # recurse (in C) while shallow
            self.depth += 1
            term = yield from sub
            self.depth -= 1
        else:  # hand the sub-term to _run's explicit stack
            term = yield sub
        self.expect(close)
        return (term, 0) if close == ")" else (Struct("{}", (term,)), 0)

    def _list(self):
        """A list after its ``[`` (not ``[]``)."""
        items = []
        while True:
            sub = self.argument("list")
            if type(sub) is tuple:
                value = sub[0]
            elif self.depth < _SHALLOW:  # recurse (in C) while shallow
                self.depth += 1
                value = yield from sub
                self.depth -= 1
            else:  # hand the sub-term to _run's explicit stack
                value = yield sub
            items.append(value)
            tok = self.tokens[self.i]
            if not (tok.kind == "punct" and tok.value == ","):
                break
            self.i += 1
        tail = NIL
        if self.peek().kind == "punct" and self.peek().value == "|":
            self.next()
            sub = self.argument("list")
            if type(sub) is tuple:
                tail = sub[0]
            elif self.depth < _SHALLOW:  # recurse (in C) while shallow
                self.depth += 1
                tail = yield from sub
                self.depth -= 1
            else:  # hand the sub-term to _run's explicit stack
                tail = yield sub
        self.expect("]")
        return make_list(items, tail), 0

    def _prefix_term(self, name: str, prec: int, arg_max: int):
        sub = self.parse(arg_max)
        if type(sub) is tuple:
            arg = sub[0]
        elif self.depth < _SHALLOW:  # recurse (in C) while shallow
            self.depth += 1
            arg = yield from sub
            self.depth -= 1
        else:  # hand the sub-term to _run's explicit stack
            arg = yield sub
        return Struct(name, (arg,)), prec

    def _maybe_call(self, name):
        """``name(args...)`` when an argument list follows at once, else the atom."""
        nxt = self.peek()
        if not (nxt.kind == "punct" and nxt.value == "(" and not nxt.layout_before):
            return ((name, 0),)
        return self._call(name)

    def _call(self, name):
        self.next()
        args = []
        while True:
            sub = self.argument("args")
            if type(sub) is tuple:
                value = sub[0]
            elif self.depth < _SHALLOW:  # recurse (in C) while shallow
                self.depth += 1
                value = yield from sub
                self.depth -= 1
            else:  # hand the sub-term to _run's explicit stack
                value = yield sub
            args.append(value)
            tok = self.tokens[self.i]
            if not (tok.kind == "punct" and tok.value == ","):
                break
            self.i += 1
        self.expect(")")
        return Struct(name, tuple(args)), 0


def parse_text(text: str, source: str = "<text>") -> list[ReadClause]:
    """Every clause and directive in ``text``; syntax errors name ``source:line:col``."""
    return _Reader(text, source).clauses()


def parse_term(text: str, source: str = "<term>"):
    """One term (the final '.' is optional)."""
    stripped = text.strip()
    if not stripped.endswith("."):
        stripped += " ."
    clauses = parse_text(stripped, source)
    if len(clauses) != 1:
        raise InputError(source, f"expected one term, found {len(clauses)}")
    return clauses[0].term


def read_file(path) -> list[ReadClause]:
    return parse_text(read_text(path, "Prolog file"), str(path))
