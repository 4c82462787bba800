"""The ``objcat`` command: a thin layer over the library.

Each pipeline stage contributes its subcommands through a module with a
``register(subparsers)`` function listed in ``COMMAND_MODULES``; ``register`` adds parsers
whose ``func`` default takes the parsed arguments and returns an exit code.
User mistakes (:class:`objcat.errors.ObjcatError`) become one line on stderr and exit 2,
and so does a file the operating system refuses (an ``OSError`` naming a file). A closed
output pipe (``objcat segment F --json | head``) ends the command quietly, as Unix tools
do.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import os
import sys
from collections.abc import Sequence

from objcat import __version__, runtime
from objcat.errors import ObjcatError

COMMAND_MODULES = [
    "objcat.io.commands",
    "objcat.segment.commands",
    "objcat.shape.commands",
    "objcat.demo",
    "objcat.scenes.commands",
    "objcat.sensors.commands",
    "objcat.relational.commands",
    "objcat.ilp.commands",
    "objcat.label.commands",
    "objcat.scene.commands",
    "objcat.scene.detect_commands",
    "objcat.experiments.commands",
]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="objcat",
        description="Recognise object classes from depth sensors (planes + relational rules, "
                    "CAD-model shape descriptors).",
    )
    parser.add_argument("--version", action="version", version=f"objcat {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    runtime.configure()
    parser = build_parser()
    args = parser.parse_args(argv)
    if not hasattr(args, "func"):
        parser.print_help()
        return 2
    try:
        code = int(args.func(args) or 0)
        sys.stdout.flush()  # a closed pipe shows here, not in the interpreter's exit
        return code
    except ObjcatError as exc:
        print(f"objcat {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("objcat: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        _silence_stdout()
        return 141  # 128 + SIGPIPE, what the shell reports for a tool stopped by a pipe
    except OSError as exc:
        if exc.filename is None:
            raise
        print(f"objcat {args.command}: error: {exc.filename}: {exc.strerror or exc}",
              file=sys.stderr)
        return 2


def _silence_stdout() -> None:
    """Point stdout at /dev/null, so that the interpreter's last flush at exit does not
    hit the closed pipe again (Python's documented recipe for SIGPIPE)."""
    with contextlib.suppress(OSError, ValueError, AttributeError):
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())


if __name__ == "__main__":
    sys.exit(main())
