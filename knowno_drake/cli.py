"""The ``knowno`` command line: one subcommand per module in ``knowno_drake.commands``.

Each command module defines ``register(subparsers)``, which adds its parser and sets
``run=function(args) -> int``. Bad input raises :class:`calibration.errors.InputError`
and ends as one line on stderr with exit status 2, never a traceback.
"""
from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

from calibration.errors import InputError

import knowno_drake.commands as _commands


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="knowno",
        description="KnowNo on Drake: LLM planners that know when they don't know. "
        "Calibrate conformal prediction on scored scenarios, predict sets, sweep methods, "
        "score prompts with an LLM, simulate the stations and run episodes.",
        epilog="Run 'knowno COMMAND --help' for a command's options.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for info in sorted(pkgutil.iter_modules(_commands.__path__), key=lambda m: m.name):
        importlib.import_module(f"{_commands.__name__}.{info.name}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.run(args) or 0)
    except InputError as e:
        print(f"knowno {args.command}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"knowno {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
