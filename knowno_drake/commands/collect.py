"""``knowno collect``: label scenarios with MCQA into calibration records (resumable)."""
from __future__ import annotations

from contextlib import ExitStack, contextmanager
from pathlib import Path

from calibration.atomic import check_output, reading
from calibration.errors import InputError, located
from planners.llm.backends import backend_config
from knowno_drake.collect import collect
from knowno_drake.commands import args as argtypes
from knowno_drake.commands.mcqa import add_formulation_arg
from knowno_drake.executors import KINDS, make_executor
from knowno_drake.progress import progress_bar
from knowno_drake.scenarios import SETTINGS, get_setting, sample
from knowno_drake.scenarios.seeds import check_seed
from knowno_drake.scenarios.io import read_tasks, write_tasks

BUILTIN_BACKENDS = ("embedded", "embedded-base")


def add_task_options(p) -> None:
    """Options shared by collect and evaluate: which tasks, which LLM, where to run."""
    p.add_argument("--setting", required=True, choices=list(SETTINGS),
                   help="the paper's setting the tasks belong to")
    argtypes.add_renamed(p, "--tasks", "--scenarios", metavar="FILE",
                         help="task file: the paper's scenarios (JSONL or YAML list, "
                         "docs/design.md format); default: sample --n tasks from the setting's "
                         "distribution")
    p.add_argument("--n", type=argtypes.scenario_count, default=100,
                   help="tasks to sample when no --tasks file is given (default 100, "
                   f"at most {argtypes.N_MAX:,})")
    p.add_argument("--seed", type=argtypes.seed, default=0,
                   help="seed of the scenario sampler and of the LLM calls (default 0)")
    p.add_argument("--backend", default="embedded",
                   help="LLM backend: 'embedded' (the bundled model with the shipped fine-tuned "
                   "adapter), 'embedded-base' (the bare model) or a backend config YAML file "
                   "(default: embedded)")
    p.add_argument("--executor", choices=KINDS, default=None,
                   help="where the work runs: serial, local processes, or Ray (default: local "
                   "processes for LLM and physics work; plan-level judging runs in-process, "
                   "where it is faster than starting workers)")
    p.add_argument("--workers", type=argtypes.workers, default=None,
                   help="worker processes / Ray CPUs (default: the CPU count, at most "
                   f"{argtypes.WORKERS_MAX})")
    p.add_argument("--baselines", type=argtypes.baselines, default=None, metavar="LIST",
                   help="the baselines whose record fields are computed too: 'all' (the "
                   "default, but with collect --update: 'none'), 'none' (the records then "
                   "serve knowno, simple and nohelp only) or a comma list of ensemble, prompt, "
                   "binary, rawprob, perplexity. Ensemble Set is 20 prompts per option, by far "
                   "the most costly")
    p.add_argument("--options-mode", choices=("grounded", "generate"), default="grounded",
                   help="how the four options are made: 'grounded' (the grammar's actions the "
                   "LLM finds most likely; what the station's planner uses) or 'generate' (the "
                   "LLM writes them, as in the paper; about half the cost here)")
    add_formulation_arg(p)
    p.add_argument("--ray-address", default=None,
                   help="address of a running Ray cluster for --executor ray "
                   "(default: start a local one)")


def baselines_arg(args, default: str = "all") -> tuple[str, ...]:
    from planners.llm.mcqa import parse_baselines  # imports llama.cpp: not at --help

    return parse_baselines(default if args.baselines is None else args.baselines)


def load_tasks(args) -> list:
    """The tasks ``args`` asks for: from --tasks, else sampled with --n/--seed."""
    if args.tasks:
        return read_tasks(args.tasks, setting=args.setting)
    get_setting(args.setting)
    check_seed(args.seed, training=False)
    return sample(args.setting, args.n, args.seed)


def backend_arg(args) -> str:
    """--backend as BackendConfig JSON: a built-in name, or a config file read as UTF-8."""
    with reading(args.backend, "backend config"):
        return backend_config(args.backend)


def backend_file(args) -> str | None:
    """The backend config file, when --backend names one (an input of the command)."""
    return None if args.backend in BUILTIN_BACKENDS else args.backend


@contextmanager
def lazy_progress(description: str, total: int):
    """``progress_bar``, started at the first progress there is to show: an error in the
    inputs (found before any) is then the only line on stderr."""
    with ExitStack() as stack:
        advance = None

        def step(n: int = 1) -> None:
            nonlocal advance
            if advance is None:
                if not n:
                    return
                advance = stack.enter_context(progress_bar(description, total))
            advance(n)

        yield step


def sampler_seed(args) -> int | None:
    """The seed the scenarios were sampled with; None when they come from a file."""
    return None if args.tasks else args.seed


def register(sub) -> None:
    p = sub.add_parser(
        "collect", help="run MCQA on scenarios and write calibration records (resumable)",
        description="Run the LLM planner's MCQA on each scenario, label the acceptable options "
        "from the scenario's acceptable set ('not listed' when none of the generated options is "
        "acceptable) and append one calibration record per scenario, with the baselines' fields. "
        "Rerunning with the same --out appends only the scenarios still missing.")
    add_task_options(p)
    p.add_argument("--out", metavar="RECORDS.jsonl",
                   help="calibration records file (appended to; created if missing); with "
                   "--update, where the updated records go (default: rewrite the --update file)")
    p.add_argument("--update", metavar="RECORDS.jsonl",
                   help="instead of collecting, update these records of the --tasks (or the "
                   "sampled --n/--seed ones): each step's parsed option actions; with "
                   "--execute, which acceptable options succeed in physics; with --baselines, "
                   "the baselines' fields, computed by the LLM on the records' own options "
                   "and scenes (the scores stay as they are; meta.baselines records each "
                   "field's provenance). Written once all work is done (an interruption "
                   "leaves the file as it was)")
    p.add_argument("--first", type=argtypes.scenario_count, default=None, metavar="N",
                   help="with --update --baselines: compute them on the first N records only "
                   "(a subset, for a costly baseline) and remove those fields from the rest, "
                   "so that every record holding one holds it at this provenance. Records "
                   "that already hold them at this provenance are kept, so a larger N extends "
                   "a smaller run")
    p.add_argument("--execute", action="store_true",
                   help="with --update: run each acceptable option of each step through motion "
                   "planning and physics in the station, and record in the step's 'executes' "
                   "the ones that reach the goal (the true sets of execution-aware calibration)")
    p.add_argument("--cache", metavar="FILE",
                   help="with --execute: the journal of simulated final states (resumable; "
                   "default: the records file with .executions.jsonl for .jsonl). Cached states "
                   "are reused with the code version that simulated them, which the records' "
                   "meta.execution names; states of two code versions are an error. Delete the "
                   "file to simulate again with new code")
    argtypes.add_renamed(p, "--save-tasks", "--save-scenarios", metavar="FILE",
                         help="also write the tasks (JSONL or .yaml), e.g. to run their physics "
                         "episodes later with 'knowno evaluate --records ... --tasks FILE'")
    p.set_defaults(run=run)


def run(args) -> int:
    if args.update:
        return run_update(args)
    if args.first is not None:
        raise InputError("--first needs --update RECORDS --baselines LIST", field="first")
    if args.execute:
        raise InputError("--execute needs --update RECORDS (the records whose options run)",
                         field="execute")
    if not args.out:
        raise InputError("say where the records go: --out RECORDS.jsonl", field="out")
    out = check_output(args.out, inputs={"tasks": args.tasks,
                                         "backend config": backend_file(args)}, append=True)
    if args.save_tasks:
        check_output(args.save_tasks, option="--save-tasks",
                     inputs={"tasks": args.tasks, "backend config": backend_file(args),
                             "records (--out)": args.out})
    baselines = baselines_arg(args)
    scenarios = load_tasks(args)
    backend_arg(args)  # validated before any work
    executor = make_executor(args.executor or "process", args.workers, args.ray_address)
    with lazy_progress(f"collect {args.setting}", len(scenarios)) as advance:
        added = collect(scenarios, out, backend=args.backend, seed=args.seed,
                        sampler_seed=sampler_seed(args), executor=executor, baselines=baselines,
                        options_mode=args.options_mode, formulation=args.formulation,
                        progress=advance)
    if args.save_tasks:
        write_tasks(args.save_tasks, scenarios)
    print(f"{added} records added, {len(scenarios) - added} already present -> {args.out}")
    return 0


def cache_path(records: str) -> Path:
    """The default execution cache of a records file."""
    p = Path(records)
    return p.with_name(p.name.removesuffix(".jsonl") + ".executions.jsonl")


def run_update(args) -> int:
    from calibration.atomic import atomic_write
    from calibration.records import load_records
    from knowno_drake.collect import add_baselines, update_records
    from knowno_drake.execute import ExecutionCache

    cache = cache_path(args.update) if args.cache is None else args.cache
    out = Path(args.update if args.out is None else args.out)
    inputs = {"records (--update)": args.update, "tasks": args.tasks,
              "backend config": backend_file(args)}
    if args.out is not None:
        check_output(args.out, inputs={**inputs, "execution cache (--cache)":
                                       cache if args.execute else None})
    if args.execute:
        cache = check_output(cache, option="--cache", append=True,
                             inputs={**inputs, "records (--out)": args.out})
    baselines = baselines_arg(args, default="none")
    if args.first is not None and not baselines:
        raise InputError("--first needs --baselines LIST (the fields to compute)", field="first")
    records = load_records(args.update)
    scenarios = {s.id: s for s in load_tasks(args)}
    executor = make_executor(args.executor or "process", args.workers, args.ray_address)
    execute = None
    if args.execute:
        execute = (ExecutionCache(cache), executor)
    computed = 0
    if baselines:  # first, on the records as read: errors name their lines
        backend_arg(args)
        with lazy_progress(f"baselines {args.setting}", len(records)) as advance, \
                located(args.update):
            records, computed = add_baselines(records, scenarios, backend=args.backend,
                                              baselines=baselines, first=args.first,
                                              executor=executor, progress=advance)
    runs = sum(len(s.true) for r in records for s in r.steps)  # at most: repeats run once
    with lazy_progress(f"execute {args.setting}", runs) as advance:
        updated = update_records(records, scenarios, execute=execute, progress=advance)
    with atomic_write(out) as f:
        f.write("".join(r.to_json_line() + "\n" for r in updated))
    executed = sum(len(s.executes) for r in updated for s in r.steps if s.executes is not None)
    print(f"{len(updated)} records updated -> {out}" +
          (f"; {executed} acceptable options execute (states in {cache})" if execute else "") +
          (f"; {', '.join(baselines)} computed on {computed} records" if baselines else ""))
    return 0
