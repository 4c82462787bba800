"""Package attributes imported on first use (PEP 562), so that ``import objcat.stage.x``
does not load every module the package ``__init__`` re-exports.

The CLI imports each stage's ``commands`` module to build its parser; with eager
re-exports in the package ``__init__`` that pulled in Open3D, scikit-learn, FastAPI and
matplotlib before an argument was parsed (``objcat --version`` took 3.3 s).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping, Sequence
from typing import Any


def lazy_exports(package: str, exports: Mapping[str, str]) -> tuple[
        Callable[[str], Any], Callable[[], list[str]]]:
    """``__getattr__`` and ``__dir__`` for ``package`` that import ``exports[name]`` (a
    module path) the first time ``package.name`` is asked for."""

    def __getattr__(name: str) -> Any:
        module = exports.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(module), name)
        globals_of_package = importlib.import_module(package).__dict__
        globals_of_package[name] = value  # later lookups skip __getattr__
        return value

    def __dir__() -> list[str]:
        return sorted(set(importlib.import_module(package).__dict__) | set(exports))

    return __getattr__, __dir__


class LazyChoices(Sequence):
    """The sorted names of ``module.attribute`` (a mapping or a sequence of names),
    loaded the first time argparse checks a value or prints a command's help: a parser's
    ``choices`` stay the stage's own table without importing the stage to build the
    parser. Give the argument a ``metavar`` (argparse lists the choices in the usage line
    otherwise, when the argument is added) and ``help="%(choices)s"``."""

    def __init__(self, module: str, attribute: str) -> None:
        self._where = (module, attribute)
        self._names: list[str] | None = None

    def _load(self) -> list[str]:
        if self._names is None:
            module, attribute = self._where
            self._names = sorted(getattr(importlib.import_module(module), attribute))
        return self._names

    def __getitem__(self, index):
        return self._load()[index]

    def __len__(self) -> int:
        return len(self._load())

    def __contains__(self, value: object) -> bool:
        return value in self._load()

    def __iter__(self):
        return iter(self._load())

    def __repr__(self) -> str:
        return repr(self._load())
