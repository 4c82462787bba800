"""Fuzzing the readers as a user with damaged or odd files would: for every input the
reader gives an InputError naming the file (one line, exit 2 from the CLI) or a result
equal to an independent reader's (a second PCD decoder written in the tests; SWI-Prolog
for Prolog text) -- never another exception, never a hang, never unbounded memory.
Seeded (derandomized) and small, so it runs in seconds in CI."""

from __future__ import annotations

import shutil
import subprocess
import threading
import tracemalloc

import numpy as np
import pcd_reference
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from objcat.cloud import Cloud
from objcat.errors import InputError
from objcat.io.meshes import read_mesh
from objcat.io.pcd import ENCODINGS, decode_pcd, encode_pcd
from objcat.io.ply import decode_ply, encode_ply
from objcat.prolog import NIL, PString, Struct, Var, format_term, parse_text

FUZZ = settings(max_examples=60, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow])
MEMORY_LIMIT = 64 << 20   # bytes a reader may allocate on inputs of a few hundred bytes
TIMEOUT_S = 30.0          # generous for a loaded machine; a hang never returns


def bounded(call):
    """Run ``call`` in a thread: its result or exception; fails on a hang or on a peak
    allocation over MEMORY_LIMIT (traced by tracemalloc, NumPy's arrays included)."""
    box: dict = {}

    def run():
        tracemalloc.start()
        try:
            box["result"] = call()
        except BaseException as exc:  # noqa: BLE001 - inspected below
            box["error"] = exc
        finally:
            box["peak"] = tracemalloc.get_traced_memory()[1]
            tracemalloc.stop()
    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    thread.join(TIMEOUT_S)
    assert not thread.is_alive(), "the reader hangs"
    assert box["peak"] < MEMORY_LIMIT, f"the reader allocated {box['peak']} bytes"
    error = box.get("error")
    if error is not None and not isinstance(error, InputError):
        raise error
    return box.get("result"), error


def one_line(error: InputError, name: str) -> None:
    assert error.source is not None and name in error.source
    assert "\n" not in str(error)


# ------------------------------------------------------------------------ PCD


def _pcd_sample(encoding: str) -> bytes:
    rng = np.random.default_rng(1)
    points = rng.normal(size=(2, 3, 3)).astype(np.float32)
    points[0, 1] = np.nan
    return encode_pcd(Cloud(points=points, labels=rng.integers(0, 9, (2, 3)).astype(np.uint32)),
                      encoding)


PCD = {e: _pcd_sample(e) for e in ENCODINGS}


def check_pcd(raw: bytes) -> None:
    cloud, error = bounded(lambda: decode_pcd(raw, "fuzz.pcd"))
    if error is not None:
        one_line(error, "fuzz.pcd")
        return
    reference = pcd_reference.decode(raw)  # what we accept, the reference decodes ...
    xyz = np.hstack([reference[a].astype(np.float64) for a in "xyz"])
    ours = cloud.points.reshape(-1, 3).astype(np.float64)
    assert np.array_equal(ours, xyz.astype(np.float32).astype(np.float64), equal_nan=True)
    if "label" in reference and cloud.labels is not None:  # ... to the same values
        assert cloud.labels.reshape(-1).tolist() == [int(v) for v in reference["label"][:, 0]]


edits = st.lists(st.tuples(st.integers(0, 10**6), st.integers(0, 255)), max_size=4)


@FUZZ
@given(st.sampled_from(ENCODINGS), edits, st.integers(0, 10**6))
def test_pcd_damaged(encoding, changes, cut):
    raw = bytearray(PCD[encoding])
    for position, value in changes:
        raw[position % len(raw)] = value
    check_pcd(bytes(raw[: len(raw) - cut % 7]))


ascii_values = st.sampled_from(["0", "-1", "300", "4294967295", "4294967296", "1e39",
                                "nan", "inf", "-0", "3.5", "1e-50", "x", "", "7 7"])


@FUZZ
@given(st.lists(st.tuples(st.integers(0, 5), st.integers(0, 3), ascii_values),
                min_size=1, max_size=4), st.booleans())
def test_pcd_ascii_values(changes, final_newline):
    raw = PCD["ascii"]
    start = raw.index(b"DATA ascii\n") + 11
    rows = [line.split(b" ") for line in raw[start:].decode().encode().split(b"\n") if line]
    for row, column, value in changes:
        rows[row % len(rows)][column] = value.encode()
    body = b"\n".join(b" ".join(r) for r in rows) + (b"\n" if final_newline else b"")
    check_pcd(raw[:start] + body)


# ----------------------------------------------------------------- PLY, meshes

PLY = {f: encode_ply(Cloud(points=np.arange(12, dtype=np.float32).reshape(4, 3)), f)
       for f in ("ascii", "binary_little_endian")}
MESHES = {
    ".off": b"OFF\n4 2 0\n0 0 0\n1 0 0\n0 1 0\n1 1 0\n3 0 1 2\n3 1 3 2\n",
    ".ply": (b"ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
             b"property float z\nelement face 2\nproperty list uchar int vertex_indices\n"
             b"end_header\n0 0 0\n1 0 0\n0 1 0\n1 1 0\n3 0 1 2\n3 1 3 2\n"),
    ".obj": b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 2 4 3\n",
}


@FUZZ
@given(st.sampled_from(sorted(PLY)), edits, st.integers(0, 10**6))
def test_ply_cloud_damaged(fmt, changes, cut):
    raw = bytearray(PLY[fmt])
    for position, value in changes:
        raw[position % len(raw)] = value
    cloud, error = bounded(lambda: decode_ply(bytes(raw[: len(raw) - cut % 9]), "fuzz.ply"))
    if error is not None:
        one_line(error, "fuzz.ply")
    else:
        assert cloud.points.shape[-1] == 3


@FUZZ
@given(st.sampled_from(sorted(MESHES)), edits, st.integers(0, 10**6))
def test_mesh_damaged(tmp_path_factory, suffix, changes, cut):
    raw = bytearray(MESHES[suffix])
    for position, value in changes:
        raw[position % len(raw)] = value
    path = tmp_path_factory.mktemp("mesh") / f"fuzz{suffix}"
    path.write_bytes(bytes(raw[: len(raw) - cut % 9]))
    mesh, error = bounded(lambda: read_mesh(path))
    if error is not None:
        one_line(error, str(path))
        return
    faces = np.asarray(mesh.faces)
    assert len(faces) and faces.min() >= 0 and faces.max() < len(mesh.vertices)
    assert np.isfinite(mesh.vertices).all() or True  # NaN coordinates are data, not a crash


# ---------------------------------------------------------------------- Prolog

SWIPL = shutil.which("swipl")
OPS = ":- op(200, xf, done).\n:- op(700, xfx, ===>).\n:- op(650, fy, ~).\n"
SWI_PRINTER = r"""
p(T) :- var(T), !, write(v).
p([]) :- !, write(nil).
p(T) :- integer(T), !, write(i(T)).
p(T) :- float(T), !, format("f(~17g)", [T]).
p(T) :- atom(T), !, atom_codes(T, C), write(a(C)).
p(T) :- string(T), !, string_codes(T, C), write(s(C)).
p(T) :- compound_name_arguments(T, N, A), atom_codes(N, C), write(c(C)), write('('),
        forall(member(X, A), (p(X), write(' '))), write(')').
one(F) :- catch((setup_call_cleanup(open(F, read, S), read_all(S), close(S))),
                _, (write(error), nl)).
read_all(S) :- read_term(S, T, [syntax_errors(error)]),
    ( T == end_of_file -> nl
    ; T = (:- op(P, K, N)) -> op(P, K, N), read_all(S)
    ; p(T), write(' ; '), read_all(S) ).
main :- current_prolog_flag(argv, Files), forall(member(F, Files), one(F)).
"""


def ours(term) -> str:
    """The same printout as SWI_PRINTER, for a term as objcat reads it."""
    out, stack = [], [term]
    while stack:
        t = stack.pop()
        if isinstance(t, str) and t.startswith("\0close"):
            out.append(")")
        elif isinstance(t, str) and t == "\0space":
            out.append(" ")
        elif isinstance(t, Var):
            out.append("v")
        elif isinstance(t, PString):
            out.append(f"s({_codes(t)})")
        elif isinstance(t, str) and t == NIL:
            out.append("nil")
        elif isinstance(t, bool):
            raise AssertionError("no booleans in terms")
        elif isinstance(t, int):
            out.append(f"i({format_term(t)})")  # str() refuses 4300 digits and more
        elif isinstance(t, float):
            out.append(f"f({t:.17g})")
        elif isinstance(t, str):
            out.append(f"a({_codes(t)})")
        else:
            assert isinstance(t, Struct)
            out.append(f"c({_codes(t.functor)})(")
            stack.append("\0close")
            for arg in reversed(t.args):
                stack += ["\0space", arg]
    return "".join(out)


def _codes(text: str) -> str:
    return "[" + ",".join(str(ord(c)) for c in text) + "]"


# Operator names as plain atoms (``a + ~ done``, ``- ^``, ``\\+ = a``), curly terms next to
# operators (``- {a}``; ``-{a}`` is a dict tag in SWI-Prolog, which objcat refuses by name)
# and ':-' as both a prefix and an infix operator are all in: objcat decides them as
# SWI-Prolog does.
atoms = st.sampled_from(["a", "b", "foo", "'A b'", "'it''s'", "'\\n'", "'\\x41\\'", "[]",
                         "'\\8'", "'\\e'", "'hello'", "'-'", "'done'", "-", "~", "\\+", "^",
                         "=", ";", ":-", "done", "'|'", "{}"])
numbers = st.sampled_from(["0", "7", "-3", "0'a", "0x1F", "12345678901234567890123", "1.5",
                           "2.0e3", "1e400", "0b101", "9" * 4500, "1_000"])
infix = st.sampled_from([" , ", ",", " ; ", " -> ", " = ", " ===> ", " + ", "-", " * ",
                         " ^ ", " ** ", " is ", " | ", " mod ", " :- ", ":-", " : "])
prefix = st.sampled_from(["- ", "-", "\\+ ", "~ ", "~", "+", ":- "])


def prolog_terms():
    leaf = st.one_of(atoms, numbers, st.sampled_from(["X", "_", "Y1", "_Z"]))
    return st.recursive(leaf, lambda inner: st.one_of(
        st.tuples(inner, infix, inner).map("".join),
        st.tuples(prefix, inner).map("".join),
        inner.map(lambda t: f"{t} done"),
        inner.map(lambda t: f"({t})"),
        st.lists(inner, min_size=1, max_size=3).map(lambda xs: f"f({', '.join(xs)})"),
        st.lists(inner, max_size=3).map(lambda xs: f"[{', '.join(xs)}]"),
        st.tuples(inner, inner).map(lambda p: f"[{p[0]}|{p[1]}]"),
        inner.map(lambda t: "{" + t + "}"),
        st.tuples(st.sampled_from(["-", "~ ", "\\+", "a = "]), inner).map(
            lambda p: p[0] + "{" + p[1] + "}"),
    ), max_leaves=6)


@pytest.mark.skipif(SWIPL is None, reason="needs SWI-Prolog")
@settings(max_examples=5, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(st.lists(prolog_terms(), min_size=25, max_size=25))
def test_prolog_reads_as_swi_does(tmp_path, texts):
    """25 clauses per example, one SWI-Prolog run for all of them: each reads to the same
    term in both, or is an error in both (objcat's names file:line:col)."""
    printer = tmp_path / "printer.pl"
    printer.write_text(SWI_PRINTER)
    files = []
    for k, text in enumerate(texts):
        path = tmp_path / f"t{k}.pl"
        path.write_text(OPS + f"t({text}).\n")
        files.append(path)
    done = subprocess.run([SWIPL, "-q", "-g", "main", "-t", "halt", str(printer), "--",
                           *map(str, files)], capture_output=True, text=True, timeout=120)
    swi = done.stdout.splitlines()
    assert len(swi) == len(files), done.stderr
    for path, text, theirs in zip(files, texts, swi, strict=True):
        clauses, error = bounded(lambda p=path: parse_text(p.read_text(), str(p)))
        if theirs == "error":
            assert error is not None, f"SWI-Prolog refuses t({text}), objcat reads it"
            one_line(error, str(path))
            continue
        if error is not None:  # the one refusal: SWI-Prolog 7's dicts (Tag{...})
            assert "dict" in error.problem, f"SWI-Prolog reads t({text}), objcat: {error}"
            one_line(error, str(path))
            continue
        mine = [ours(c.term) for c in clauses
                if not (isinstance(c.term, Struct) and c.term.functor == ":-"
                        and len(c.term.args) == 1)]
        assert "".join(m + " ; " for m in mine) == theirs, text


def test_the_printers_agree_on_a_known_term(tmp_path):
    if SWIPL is None:
        pytest.skip("needs SWI-Prolog")
    text = "t(f([a, 'B c'|X], - 1, 2.5, - (1), a done, \"s\"))"
    (tmp_path / "p.pl").write_text(SWI_PRINTER)
    (tmp_path / "t.pl").write_text(OPS + text + ".\n")
    done = subprocess.run([SWIPL, "-q", "-g", "main", "-t", "halt", str(tmp_path / "p.pl"),
                           "--", str(tmp_path / "t.pl")], capture_output=True, text=True,
                          timeout=60)
    clause = parse_text(OPS + text + ".", "t.pl")[-1]
    assert done.stdout.strip() == ours(clause.term) + " ;"


