"""The argument types every command shares: one parser per kind of option, with its bounds.

Each is an argparse ``type``: a bad value ends as ``knowno CMD: error: argument --opt: ...``
(exit status 2) before any work. The bounds are named here, and each message names its
bound. Also here: :func:`markup_safe`, the one place user text is escaped for rich output.
"""
from __future__ import annotations

import argparse
import math
import sys

from calibration.errors import InputError
from calibration.registry import METHODS
from knowno_drake.executors import WORKERS_MAX  # worker processes / Ray CPUs

SEED_MAX = 2**31 - 1           # numpy's and llama.cpp's seeds; per-scenario seeds are mod 2**31
N_MAX = 100_000                # scenarios sampled in one run (the paper's sets are 400)
THREADS_MAX = 256              # CPU threads of the embedded LLM
RECORDS_MAX = 10_000_000       # --calibrate-on: records, far beyond any file here
DURATION_MAX_S = 3600.0        # simulated seconds of `knowno sim`
TIMEOUT_MAX_S = 3600.0         # one HTTP request, retries included (as backends.openai_http)


def _typed(name: str, parse):
    parse.__name__ = name  # argparse names the type in "invalid <name> value" messages
    return parse


def integer(low: int, high: int, bound: str):
    """An integer in ``[low, high]``; ``bound`` names the upper limit in messages."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(
                f"must be an integer from {low} to {high:,} ({bound}), got {value}")
        return value
    return _typed("integer", parse)


def number(low: float, high: float, bound: str, unit: str = ""):
    """A finite number in ``(low, high]``; ``bound`` names the upper limit in messages."""
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
        if not (math.isfinite(value) and low < value <= high):
            raise argparse.ArgumentTypeError(
                f"must be a finite number above {low:g} and at most {high:g}{unit} ({bound}), "
                f"got {text}")
        return value
    return _typed("number", parse)


def level(text: str) -> float:
    """epsilon or delta: a number strictly between 0 and 1."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (math.isfinite(value) and 0 < value < 1):
        raise argparse.ArgumentTypeError(f"must be a number strictly between 0 and 1, got {text}")
    return value


def _from_input_error(parse):
    def wrapped(text: str):
        try:
            return parse(text)
        except InputError as e:
            raise argparse.ArgumentTypeError(e.message) from None
    return wrapped


def epsilon_grid(text: str) -> list[float]:
    """``0.05,0.1`` or ``start:stop:step``: at most GRID_MAX_POINTS distinct levels in (0, 1)."""
    from calibration.sweep import parse_epsilons

    return _from_input_error(parse_epsilons)(text)


METHODS_HELP = "comma list of " + "; ".join(f"{m.name} ({m.help})" for m in METHODS.values())


def methods(text: str) -> list[str]:
    """A comma list of the methods of calibration.methods, each once."""
    from calibration.sweep import parse_methods

    return _from_input_error(parse_methods)(text)


def names(text: str) -> list[str]:
    """A comma list of names, none empty, none twice (what they may be, the command checks)."""
    from calibration.sweep import parse_names

    return _from_input_error(lambda t: parse_names(t, "list"))(text)


def line_of_text(text: str) -> str:
    """One line of text for a prompt: non-empty, no line breaks or control characters."""
    from knowno_drake.scenarios.io import check_text

    return _from_input_error(lambda t: check_text(t, "text", {}))(text)


seed = _typed("seed", integer(0, SEED_MAX, "SEED_MAX"))
scenario_count = _typed("count", integer(1, N_MAX, "N_MAX"))
workers = _typed("count", integer(1, WORKERS_MAX, "WORKERS_MAX"))
threads = _typed("count", integer(1, THREADS_MAX, "THREADS_MAX"))
record_count = _typed("count", integer(1, RECORDS_MAX, "RECORDS_MAX"))
duration = _typed("duration", number(0, DURATION_MAX_S, "DURATION_MAX_S", " s"))
timeout = _typed("timeout", number(0, TIMEOUT_MAX_S, "TIMEOUT_MAX_S", " s"))


def add_meshcat_host(p) -> None:
    """``--meshcat-host``: where the live Meshcat listens (sim, demo, run)."""
    p.add_argument("--meshcat-host", default="localhost", metavar="HOST",
                   help="where the live Meshcat view listens (default: localhost, this machine "
                   "only). Another host warns: Meshcat has no authentication, whoever reaches "
                   "it sees and can change the scene")


def markup_safe(value) -> str:
    """``value`` as text that rich prints as it is: ``[/bold]`` in a user's instruction or
    an LLM's option is text, not markup. Every user- or model-written string printed
    through rich goes through here."""
    from rich.markup import escape

    return escape(str(value))


def baselines(text: str) -> str:
    """``all``, ``none`` or a comma list, none empty, none twice (the names are checked
    against planners.llm.mcqa.BASELINES when it is loaded, at run time)."""
    if text.strip() in ("all", "none"):
        return text.strip()
    names(text)
    return text


def add_renamed(parser, new: str, old: str, **kwargs) -> None:
    """Add option ``new``, still read under its former spelling ``old``, which warns once
    on stderr (``knowno CMD: warning: OLD is deprecated; use NEW``) and then works as NEW."""
    class Renamed(argparse.Action):
        def __call__(self, p, namespace, values, option_string=None):
            if option_string == old:
                print(f"{p.prog}: warning: {old} is deprecated; use {new}", file=sys.stderr)
            setattr(namespace, self.dest, values)

    kwargs["help"] = f"{kwargs.get('help', '')} (formerly {old})".strip()
    parser.add_argument(new, old, action=Renamed, **kwargs)
