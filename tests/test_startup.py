"""The CLI imports a stage only when one of its commands runs (CONTRIBUTING.md): building
the whole parser, and importing ``objcat`` itself, load none of the heavy libraries.

Checked in a fresh interpreter, since this test process has imported everything already.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

HEAVY = ("open3d", "sklearn", "matplotlib", "fastapi", "uvicorn", "dask", "distributed",
         "numba", "scipy", "PIL", "tqdm")


def _loaded(code: str) -> list[str]:
    probe = (f"import sys\n{code}\nimport json\n"
             f"print(json.dumps(sorted(m for m in {HEAVY!r} if m in sys.modules)))")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                         check=True)
    return json.loads(out.stdout.splitlines()[-1])


def test_building_the_parser_loads_no_heavy_library():
    assert _loaded("import objcat.cli\nobjcat.cli.build_parser()") == []


def test_import_objcat_loads_no_heavy_library():
    assert _loaded("import objcat\nimport objcat.errors") == []


def test_import_objcat_changes_nothing_in_the_process():
    """No environment variable, no LLVM: process-wide settings are objcat.runtime's."""
    code = ("import os, sys, json\nbefore = dict(os.environ)\nimport objcat, objcat.cloud\n"
            "print(json.dumps([dict(os.environ) == before, 'llvmlite' in sys.modules]))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert json.loads(out.stdout) == [True, False]


@pytest.mark.parametrize("argv", [["--version"], ["--help"], ["simulate", "--help"],
                                  ["experiment", "--help"], ["learn", "--help"]])
def test_help_and_version_load_no_heavy_library(argv):
    code = (f"import objcat.cli\ntry:\n    objcat.cli.main({argv!r})\n"
            "except SystemExit:\n    pass")
    assert _loaded(code) == []


def test_lazy_choices_still_check_values():
    """A choice list loaded on demand still rejects an unknown name (exit 2)."""
    from objcat.cli import main

    with pytest.raises(SystemExit) as exc:
        main(["simulate", "nowhere", "--out", "unused"])
    assert exc.value.code == 2
