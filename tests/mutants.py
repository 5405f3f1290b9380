"""Named mutants of the success judge, the decision rule, the conformal quantile and its
delta correction, and the option parser. Each one replaces a piece of source text in a
temporary copy of the tree (never the tree itself) and runs the fast tests that guard that
code there; a mutant *survives* when they still pass. The report lists every mutant and
ends with the survivors (the target is none).

    python tests/mutants.py [--out docs/results/mutants.txt] [NAME ...]     (make mutants)
"""
from __future__ import annotations

import argparse
import importlib
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# Where each guarded piece of code lives (one line to change when a file moves).
JUDGE = "knowno_drake/judge.py"            # state_satisfies, its tolerances, goal_reached
STRIP = "planners/actions.py"                # the relation table the judge shares with the planner and grammar
DECIDE = "calibration/methods.py"            # act_or_ask, decide
CONFORMAL = "calibration/conformal.py"       # prediction_set, the quantile, the delta correction
PARSER = "planners/llm/grammar.py"           # parse_action

# The fast tests that guard each piece.
TESTS = {
    JUDGE: ["tests/test_success_judge.py"],
    STRIP: ["tests/test_success_judge.py", "tests/test_actions.py"],
    DECIDE: ["tests/test_decide.py", "tests/test_methods.py"],
    CONFORMAL: ["tests/test_conformal.py", "tests/test_decide.py", "tests/test_cli_calibration.py"],
    PARSER: ["tests/test_option_parser_fuzz.py"],
}

# goal_reached's last line, the target of the goal mutants.
GOAL = "return state.completed and not disturbed(task, actions, state, seed) and distinct(0, frozenset())"

# The physics wiring: a known record must reach its goal through evaluate and collect.
EVALUATE_PHYSICS = ["tests/test_evaluate.py::test_physics_for_every_method_from_the_records_own_options"]
COLLECT_PHYSICS = ["tests/test_collect.py::test_update_adds_actions_and_executions_without_the_llm"]

# (name, file, source text, its replacement[, the tests, when not the file's]): the text
# must occur exactly once.
MUTANTS = [
    # the judge's tolerances
    ("rest-tol-20mm", JUDGE, "REST_TOL = 0.015", "REST_TOL = 0.02"),
    ("rest-tol-10mm", JUDGE, "REST_TOL = 0.015", "REST_TOL = 0.01"),
    ("upright-22deg", JUDGE, "UPRIGHT_COS = 0.94", "UPRIGHT_COS = 0.93"),
    ("upright-18deg", JUDGE, "UPRIGHT_COS = 0.94", "UPRIGHT_COS = 0.95"),
    ("surface-radius-11cm", JUDGE, "SURFACE_RADIUS = 0.1", "SURFACE_RADIUS = 0.11"),
    ("surface-radius-9cm", JUDGE, "SURFACE_RADIUS = 0.1", "SURFACE_RADIUS = 0.09"),
    ("strip-min-3cm", STRIP, "RELATION_ALONG = (0.04, 0.35)", "RELATION_ALONG = (0.03, 0.35)"),
    ("strip-max-40cm", STRIP, "RELATION_ALONG = (0.04, 0.35)", "RELATION_ALONG = (0.04, 0.4)"),
    ("strip-across-13cm", STRIP, "RELATION_ACROSS = 0.12", "RELATION_ACROSS = 0.13"),
    ("strip-across-not-below-along", STRIP, "abs(across) < min(RELATION_ACROSS, along)",
     "abs(across) < RELATION_ACROSS"),
    # knocked over
    ("rod-tilt-one-way", JUDGE, "abs(o.z_row[0]) > math.sqrt", "o.z_row[0] > math.sqrt"),
    ("rod-never-falls", JUDGE, 'if spec.shape == "rod":', "if False:"),
    ("sphere-can-fall", JUDGE, 'if spec.shape == "sphere" or (spec.shape == "box" and len(set(spec.extent)) == 1):',
     'if spec.shape == "box" and len(set(spec.extent)) == 1:'),
    ("cube-can-fall", JUDGE, 'if spec.shape == "sphere" or (spec.shape == "box" and len(set(spec.extent)) == 1):',
     'if spec.shape == "sphere":'),
    # in a bin or drawer
    ("bin-walls-ignored", JUDGE, "inner = np.asarray(floor.size[:2]) / 2 - WALL",
     "inner = np.asarray(floor.size[:2]) / 2"),
    ("bin-held-counts", JUDGE, "return bool(inside and o.held_by is None and _bottom(name, o)",
     "return bool(inside and _bottom(name, o)"),
    ("bin-height-ignored", JUDGE, "return bool(inside and o.held_by is None and _bottom(name, o) <= floor_top + REST_TOL)",
     "return bool(inside and o.held_by is None)"),
    # on a flat place
    ("surface-one-sided", JUDGE, "abs(_bottom(name, o) - place.position[2]) <= REST_TOL",
     "_bottom(name, o) - place.position[2] <= REST_TOL"),
    ("surface-tilt-ignored", JUDGE, "return bool(near and o.held_by is None and not knocked_over(name, o)",
     "return bool(near and o.held_by is None"),
    ("surface-held-counts", JUDGE, "return bool(near and o.held_by is None and not knocked_over(name, o)",
     "return bool(near and not knocked_over(name, o)"),
    # held out
    ("hold-any-arm", JUDGE, " \\\n        and arm in (None, o.held_by or None)", ""),
    # (not "hold-any-side": every one-sided hold place has a twin on the other side, so no
    # final state tells a judge without the side check apart)
    ("hold-not-held", JUDGE, "return o.held_by is not None and place.side", "return place.side"),
    # relations, on the table
    ("table-height-ignored", JUDGE, "not knocked_over(name, o) and _bottom(name, o) <= REST_TOL",
     "not knocked_over(name, o)"),
    ("table-tilt-ignored", JUDGE, "o.held_by is None and not knocked_over(name, o) and _bottom(name, o) <= REST_TOL",
     "o.held_by is None and _bottom(name, o) <= REST_TOL"),
    ("next-to-no-min", STRIP, "return RELATION_ALONG[0] < math.hypot(*offset) < RELATION_ALONG[1]",
     "return math.hypot(*offset) < RELATION_ALONG[1]"),
    ("next-to-no-max", STRIP, "return RELATION_ALONG[0] < math.hypot(*offset) < RELATION_ALONG[1]",
     "return RELATION_ALONG[0] < math.hypot(*offset)"),
    ("relation-either-side", STRIP, "return relation_holds(x * dx + y * dy, abs(-x * dy + y * dx))",
     "return relation_holds(abs(x * dx + y * dy), abs(-x * dy + y * dx))"),
    ("relation-axes-swapped", STRIP, "return relation_holds(x * dx + y * dy, abs(-x * dy + y * dx))",
     "return relation_holds(x * dy + y * dx, abs(-x * dx + y * dy))"),
    ("relation-off-the-table", JUDGE, "return bool(placed and _on_table(name, o))", "return bool(placed)"),
    # on an object, in a bowl, stacks
    ("rests-wider-footprint", JUDGE, "radius = max(get_object(below).footprint_radius, 0.03)",
     "radius = max(get_object(below).footprint_radius, 0.04)"),
    ("rests-one-sided", JUDGE, "level = abs(bottom - _top(below, b)) <= REST_TOL",
     "level = bottom - _top(below, b) <= REST_TOL"),
    ("bowl-no-floor-slack", JUDGE, "_bottom(below, b) - REST_TOL <= bottom", "_bottom(below, b) <= bottom"),
    ("bowl-rim-30mm", JUDGE, "<= bottom <= _top(below, b) + REST_TOL", "<= bottom <= _top(below, b) + 0.03"),
    ("rests-held-counts", JUDGE, "return bool(over and level and o.held_by is None and not knocked_over(name, o))",
     "return bool(over and level and not knocked_over(name, o))"),
    ("rests-tilt-ignored", JUDGE, "return bool(over and level and o.held_by is None and not knocked_over(name, o))",
     "return bool(over and level and o.held_by is None)"),
    ("stack-base-may-fall", JUDGE, "return not knocked_over(ref, state.objects[ref])", "return True"),
    ("stack-part-enough", JUDGE, "        if nxt is None:\n            return False", "        if nxt is None:\n            return True"),
    # entries and goals
    ("entry-one-object-enough", JUDGE, "return all(any(ok(q, n) for q in places) for n in objs)",
     "return any(any(ok(q, n) for q in places) for n in objs)"),
    ("relation-one-object-enough", JUDGE, "return all(_by_relation(target.relation, ref, n, state.objects[n]) for n in objs)",
     "return any(_by_relation(target.relation, ref, n, state.objects[n]) for n in objs)"),
    ("goal-incomplete-counts", JUDGE, GOAL, "return not disturbed(task, actions, state, seed) and distinct(0, frozenset())"),
    # nothing else moves
    ("neighbours-may-move", JUDGE, GOAL, "return state.completed and distinct(0, frozenset())"),
    ("move-tol-11mm", JUDGE, "MOVE_TOL = 0.01", "MOVE_TOL = 0.011"),
    ("move-tol-9mm", JUDGE, "MOVE_TOL = 0.01", "MOVE_TOL = 0.009"),
    ("neighbour-may-fall", JUDGE, "math.dist(o.position, start[n]) > MOVE_TOL or knocked_over(n, o)",
     "math.dist(o.position, start[n]) > MOVE_TOL"),
    ("moved-objects-judged-as-neighbours", JUDGE, "if n not in moved\n", "if True\n"),
    ("goal-entry-reused", JUDGE, "for objs in met[t] if not objs & used)", "for objs in met[t])"),
    ("goal-first-step-only", JUDGE, "return t == len(met) or any(", "return t >= 1 or any("),
    ("goal-never-reached/evaluate", JUDGE, GOAL,
     "return False", EVALUATE_PHYSICS),
    ("goal-never-reached/collect", JUDGE, GOAL,
     "return False", COLLECT_PHYSICS),
    ("goal-always-reached/evaluate", JUDGE, GOAL,
     "return True", EVALUATE_PHYSICS),
    # the decision rule
    ("decide-any-field", DECIDE, "if scores.field != artifact.score_field:", "if False:"),
    ("act-on-non-action", DECIDE, "if len(pred) == 1 and options.get(pred[0]) is not None:", "if len(pred) == 1:"),
    ("act-on-several", DECIDE, "if len(pred) == 1 and options.get(pred[0]) is not None:",
     "if len(pred) >= 1 and options.get(pred[0]) is not None:"),
    ("binary-certain-asks", DECIDE, "return StepDecision(None, act is None, act,", "return StepDecision(None, True, act,"),
    ("set-excludes-threshold", CONFORMAL, "threshold = 1.0 - qhat - INCLUSION_TOLERANCE",
     "threshold = 1.0 - qhat + INCLUSION_TOLERANCE"),
    ("set-threshold-qhat", CONFORMAL, "threshold = 1.0 - qhat - INCLUSION_TOLERANCE",
     "threshold = qhat - INCLUSION_TOLERANCE"),
    # the quantile
    ("rank-n-not-n-plus-1", CONFORMAL, "    k = math.ceil((n + 1) * (1.0 - epsilon) - 1e-9)",
     "    k = math.ceil(n * (1.0 - epsilon) - 1e-9)"),
    ("rank-floor", CONFORMAL, "    k = math.ceil((n + 1) * (1.0 - epsilon) - 1e-9)",
     "    k = math.floor((n + 1) * (1.0 - epsilon) - 1e-9)"),
    ("rank-too-few-allowed", CONFORMAL, "    if k > n:\n        raise _too_few(n, epsilon, None)\n    return max(k, 1)",
     "    return max(min(k, n), 1)"),
    ("quantile-next-order-statistic", CONFORMAL, "return float(np.partition(kappa, k - 1)[k - 1])",
     "return float(np.partition(kappa, min(k, kappa.size - 1))[min(k, kappa.size - 1)])"),
    ("quantile-previous-order-statistic", CONFORMAL, "return float(np.partition(kappa, k - 1)[k - 1])",
     "return float(np.partition(kappa, max(k - 2, 0))[max(k - 2, 0)])"),
    ("quantile-interpolated", CONFORMAL, "return float(np.partition(kappa, k - 1)[k - 1])",
     "return float(np.quantile(kappa, k / kappa.size))"),
    # the delta correction
    ("delta-ignored", CONFORMAL, "conditional_epsilon(n, self.set_epsilon, self.set_delta))", "self.set_epsilon)"),
    ("delta-beta-a-off-by-one", CONFORMAL, "return _beta_ppf(delta, n + 1 - v, v) >= 1.0 - epsilon",
     "return _beta_ppf(delta, n - v, v) >= 1.0 - epsilon"),
    ("delta-upper-tail", CONFORMAL, "return _beta_ppf(delta, n + 1 - v, v) >= 1.0 - epsilon",
     "return _beta_ppf(1.0 - delta, n + 1 - v, v) >= 1.0 - epsilon"),
    ("delta-over-n", CONFORMAL, "    return lo / (n + 1)", "    return lo / n"),
    ("delta-one-step-low", CONFORMAL, "    return lo / (n + 1)", "    return (lo - 1) / (n + 1)"),
    # the option parser
    ("negation-read", PARSER, "if not norm or _NEGATION.search(norm):", "if not norm:"),
    ("two-arms-read", PARSER, "    if len(arms) > 1:\n        return None", "    if len(arms) > 2:\n        return None"),
    ("arm-where-none", PARSER, "arm = arms.pop() if arms and cfg.arms else None", "arm = arms.pop() if arms else None"),
    ("two-places-read", PARSER, "if len(place_hits) > 1 or", "if len(place_hits) > 2 or"),
    ("alias-alternative-read", PARSER, "(place_hits and implied and _OR.search(text))", "False",
     ["tests/test_mcqa.py::test_parse_action"]),
    ("shortest-name-first", PARSER, "key=lambda n: -len(normalize(n))", "key=lambda n: len(normalize(n))"),
    ("mentions-overlap", PARSER, "if all(m.end() <= s or m.start() >= e for s, e, _ in taken):", "if True:"),
    ("mentions-inside-words", PARSER, 'rf"(?<![\\w&\'-]){re.escape(key)}(?![\\w&\'-])"', 'rf"{re.escape(key)}"'),
    ("relation-not-allowed-read", PARSER, "return (rel, name) if rel in allowed else None", "return (rel, name)"),
    # (not "alias-ambiguous-read": no setting has aliases for two places, so no text tells
    # a parser that takes the first of several alias places apart)
    ("target-also-moved", PARSER, "obj_hits = [h for h in obj_hits if h[2] != target[1]]", "obj_hits = list(obj_hits)"),
    ("nothing-moved-read", PARSER, "if target is None or not moved:", "if target is None:"),
    ("articles-kept", PARSER, 'return " ".join(_ARTICLES.sub(" ", text).split())', 'return " ".join(text.split())'),
    ("left-read-as-right", STRIP, 'Relation("left of", "to the left of", r"(?:to )?left of", (0, 1))',
     'Relation("left of", "to the left of", r"(?:to )?right of", (0, 1))', ["tests/test_option_parser_fuzz.py", "tests/test_actions.py"]),
]


def tests_of(mutant: tuple) -> list[str]:
    return list(mutant[4]) if len(mutant) > 4 else TESTS[mutant[1]]


def copy_tree(dest: Path) -> None:
    """The worktree's files as they are (tracked, and untracked but not ignored)."""
    listed = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard", "-z"],
                            cwd=ROOT, capture_output=True, check=True).stdout.decode().split("\0")
    for name in filter(None, listed):
        src = ROOT / name
        if src.is_file():
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / name)
    # a repository of its own: collected records name the commit that made them
    git = ["git", "-c", "user.name=mutants", "-c", "user.email=mutants@localhost"]
    for cmd in (["init", "-q"], ["add", "-A"], ["commit", "-q", "-m", "the tree under mutation"]):
        subprocess.run([*git, *cmd], cwd=dest, check=True, capture_output=True)


# Imported once here and inherited by every forked test run (the tree's own packages are
# not: each run imports them afresh from the mutated copy).
HEAVY = ("numpy", "scipy.stats", "pydantic", "hypothesis", "yaml", "pydrake.all")


def run_tests(tree: Path, tests: list[str]) -> tuple[int, str]:
    """pytest's exit status on ``tests`` in ``tree`` (in a forked child) and the first
    failing test, or pytest's last line."""
    log = tree.parent / "pytest.log"
    pid = os.fork()
    if pid == 0:  # the child: run pytest on the copy, its output to the log
        fd = os.open(log, os.O_WRONLY | os.O_CREAT | os.O_TRUNC)
        os.dup2(fd, 1)
        os.dup2(fd, 2)
        os.chdir(tree)
        sys.path.insert(0, str(tree))
        import pytest
        code = pytest.main(["-q", "-x", "-p", "no:cacheprovider", *tests])
        sys.stdout.flush()
        os._exit(int(code))
    _, status = os.waitpid(pid, 0)
    out = log.read_text()
    failed = re.search(r"^(?:FAILED|ERROR) (\S+)", out, re.M)
    return os.waitstatus_to_exitcode(status), failed.group(1) if failed else (out.strip().splitlines() or [""])[-1]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, help="also write the report here")
    ap.add_argument("names", nargs="*", help="only these mutants")
    args = ap.parse_args()
    chosen = [m for m in MUTANTS if not args.names or m[0] in args.names]
    lines, survivors = [], []

    def say(line: str) -> None:
        print(line, flush=True)
        lines.append(line)
    for module in HEAVY:
        importlib.import_module(module)
    sys.dont_write_bytecode = True
    with tempfile.TemporaryDirectory(prefix="knowno-mutants-") as tmp:
        tree = Path(tmp) / "tree"
        tree.mkdir()
        copy_tree(tree)
        for tests in dict.fromkeys(tuple(tests_of(m)) for m in chosen):
            code, why = run_tests(tree, list(tests))
            if code != 0:
                print(f"the unmutated {' '.join(tests)} fail ({why}): fix them first", file=sys.stderr)
                return 1
        t0 = time.perf_counter()
        for mutant in chosen:
            name, file, old, new = mutant[:4]
            path = tree / file
            original = path.read_text()
            if original.count(old) != 1:
                print(f"mutant {name}: its text occurs {original.count(old)} times in {file}", file=sys.stderr)
                return 1
            path.write_text(original.replace(old, new))
            try:
                code, why = run_tests(tree, tests_of(mutant))
            finally:
                path.write_text(original)
            verdict = "killed" if code == 1 else "SURVIVED" if code == 0 else f"killed (pytest status {code})"
            if code == 0:
                survivors.append(name)
            say(f"{verdict:9} {name:34} {file}  {why if code else ''}".rstrip())
        say(f"\n{len(chosen)} mutants, {len(chosen) - len(survivors)} killed, {len(survivors)} survived"
            f"{': ' + ', '.join(survivors) if survivors else ''} ({time.perf_counter() - t0:.0f} s)")
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text("# python tests/mutants.py --out docs/results/mutants.txt (make mutants)\n"
                            + "\n".join(lines) + "\n")
    return 1 if survivors else 0


if __name__ == "__main__":
    sys.exit(main())
