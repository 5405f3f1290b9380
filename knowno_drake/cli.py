"""The ``knowno`` command line: one subcommand per module in ``knowno_drake.commands``.

Each command module defines ``register(subparsers)``, which adds its parser and sets
``run=function(args) -> int`` (``commands.args`` holds the argument types they share).
Every failure the user can act on ends as one line on stderr, never a traceback, with
credentials redacted:

- bad input (a file, a field, a flag; :class:`calibration.errors.InputError`, and argparse's
  own errors): ``knowno CMD: error: ...``, exit status 2;
- the LLM backend failed (server down, timeout, a malformed reply;
  :class:`planners.llm.backends.base.BackendError`): ``knowno CMD: the LLM backend failed:
  ...``, exit status 3.
"""
from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

from calibration.errors import InputError, one_line, redact

import knowno_drake.commands as _commands

EXIT_BAD_INPUT = 2
EXIT_BACKEND_FAILED = 3


class _Parser(argparse.ArgumentParser):
    """argparse, with its errors as one line (no usage block): ``knowno CMD: error: ...``."""

    def error(self, message: str):
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {one_line(redact(message))}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="knowno",
        description="KnowNo on Drake: LLM planners that know when they don't know. "
        "Calibrate conformal prediction on scored scenarios, predict sets, sweep methods, "
        "score prompts with an LLM, simulate the stations and run episodes.",
        epilog="Run 'knowno COMMAND --help' for a command's options. Exit status: 0 done, "
        "2 bad input, 3 the LLM backend failed.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True,
                                parser_class=_Parser)
    for info in sorted(pkgutil.iter_modules(_commands.__path__), key=lambda m: m.name):
        module = importlib.import_module(f"{_commands.__name__}.{info.name}")
        if hasattr(module, "register"):  # commands.args is shared code, not a command
            module.register(sub)
    parser.commands = sub.choices  # name -> its parser
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run ``knowno argv``; returns the exit status (argparse's too: 2 for a bad flag, 0
    after --help)."""
    parser = build_parser()
    try:
        args, extra = parser.parse_known_args(argv)
        if extra:  # reported by the command's parser: "knowno CMD: error: ..."
            parser.commands[args.command].error(f"unrecognized arguments: {' '.join(extra)}")
    except SystemExit as e:
        return e.code if isinstance(e.code, int) else 0 if e.code is None else EXIT_BAD_INPUT
    try:
        return int(args.run(args) or 0)
    except InputError as e:
        print(f"knowno {args.command}: error: {one_line(redact(str(e)))}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print(f"knowno {args.command}: interrupted", file=sys.stderr)
        return 130
    except Exception as e:
        if not _is_backend_error(e):
            raise
        print(f"knowno {args.command}: the LLM backend failed: {one_line(redact(str(e)))}",
              file=sys.stderr)
        return EXIT_BACKEND_FAILED


def _is_backend_error(e: Exception) -> bool:
    """Whether ``e`` is a BackendError; its module (which loads llama.cpp) is not imported
    for this: a BackendError can only exist once it was."""
    base = sys.modules.get("planners.llm.backends.base")
    return base is not None and isinstance(e, base.BackendError)


if __name__ == "__main__":
    sys.exit(main())
