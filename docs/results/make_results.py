"""The README's results: every method on the collected records of every setting.
Also risk-controlled acting against KnowNo and success by category (with Mondrian CP).

A baseline whose fields were computed on a subset of the records (``knowno collect --update
--baselines ... --first N``, data/records/baselines.sh) is evaluated on the records that hold
its field (calibrated on the calibration records that hold it), and every row says its N.

Runs the evaluate command for each setting at 1-eps = 0.85 and 0.75 (delta = 0.01, plan
level), then writes the tables, the KnowNo-vs-Simple-Set help reduction at matched plan
success and the deviation plot into ``docs/results/`` and between the README's result
markers. Then physics (tabletop, bimanual; every method at 1-eps = 0.85, KnowNo and
risk-controlled acting at 0.75 and 0.6): each method's executed
actions on the test scenarios in the station, plan-level KnowNo against execution-aware
KnowNo (calibrated on the options that executed, ``knowno collect --update --execute``);
the simulated final states come from the committed caches ``data/records/S-test.executions.jsonl``
(what is missing is simulated and added). ``python docs/results/make_results.py``
(``make results``) reruns it all.
"""
from __future__ import annotations

import functools
import json
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from calibration.methods import judge, make_rule  # noqa: E402
from calibration.metrics import summarize, summarize_by  # noqa: E402
from calibration.provenance import check_same, common_provenance  # noqa: E402
from calibration.records import BASELINE_FIELDS, load_records  # noqa: E402
from knowno_drake.scenarios.phrasings import heldout  # noqa: E402
from calibration.sweep import evaluate_methods, sweep  # noqa: E402
from knowno_drake.evaluate import calibration_and_test  # noqa: E402
from calibration.registry import METHODS  # noqa: E402
from knowno_drake.plots import plot_deviation  # noqa: E402

RECORDS, OUT, DOCS = ROOT / "data" / "records", ROOT / "out" / "results", ROOT / "docs" / "results"
EPSILONS, DELTA, SEED, N_CAL = (0.15, 0.25), 0.01, 0, 400
ALL_METHODS = tuple(METHODS)  # every method in every setting
BEGIN, END = "<!-- results:begin -->", "<!-- results:end -->"
# setting -> (calibration records, test records)
SETTINGS = {s: (f"{s}-cal.jsonl", f"{s}-test.jsonl") for s in ("tabletop", "sorting", "bimanual", "kitchen")}
# The paper's help rates with PaLM-2L at 1-eps = 0.85 that the issue asks to beat.
PAPER_HELP = {("tabletop", "attribute"): 0.18, ("tabletop", "spatial"): 0.69,
              ("tabletop", "numeric"): 0.79, ("kitchen", None): 0.67}
# The paper's own numbers (PaLM-2L), where it reports them for the setting.
PAPER = {
    "tabletop": "Simulation, 1-ε = 0.85 (table A2, Attribute / Spatial / Numeric): KnowNo set "
                "size 1.18 / 2.23 / 2.17, help 0.18 / 0.69 / 0.79; CP w/ RawProb 1.33 / 2.50 / "
                "4.06, help 0.32 / 0.82 / 1.00; CP w/ Perplexity 1.35 / 2.67 / 4.06, help "
                "0.36 / 0.88 / 1.00. Figure 3: KnowNo reaches each target with less help than "
                "Simple Set and Ensemble Set; Prompt Set and Binary cannot be set to a target.",
    "sorting": "Hardware multi-step, 1-ε = 0.75 (table 1): KnowNo plan / task success 0.76 / "
               "0.74, set size 1.72, help 0.58 per step, 0.92 per trial; Simple Set (ε = 0.42, "
               "matched plan success) 0.76 / 0.72, 2.04, 0.72, 1.00; No Help 0.41 / 0.38.",
    "bimanual": "Hardware bimanual, ε = 0.15 (appendix A5): 84% plan success with 92% help.",
    "kitchen": "Hardware mobile manipulation, 1-ε = 0.85 (table 2): KnowNo plan / task success "
               "0.87 / 0.76, set size 2.22, help 0.67; Simple Set (matched plan success) "
               "0.87 / 0.75, 2.38, 0.81; No Help 0.62 / 0.51.",
}


@functools.cache
def inputs(setting: str):
    """(file names, the methods every record holds the fields of, calibration records, test
    records, N calibrating)."""
    cal_name, test_name = SETTINGS[setting]
    cal, test = load_records(RECORDS / cal_name), load_records(RECORDS / test_name)
    full = ",".join(m for m in ALL_METHODS if len(method_records(cal, test, m)[1]) == len(test)
                    and len(method_records(cal, test, m)[0]) == len(cal))
    return cal_name, test_name, full, cal, test, min(N_CAL, len(cal))


def method_records(cal, test, method: str):
    """The calibration and test records that hold ``method``'s field (all for the
    scores' methods), checked to share that field's provenance."""
    field = METHODS[method].field
    cal_m = [r for r in cal if r.holds(field)] if METHODS[method].calibrated else list(cal)
    test_m = [r for r in test if r.holds(field)]
    if METHODS[method].calibrated and cal_m and test_m:
        check_same(common_provenance(cal_m, field=field), common_provenance(test_m, field=field),
                   expected_from=f"the calibration records' {field}",
                   got_from=f"the test records' {field}")
    return cal_m, test_m


def run_evaluate(setting: str, eps: float) -> dict:
    """``knowno evaluate`` with the methods every record holds (its plots), then every
    method on the records that hold its field; each summary with its N (cal, test)."""
    cal_name, test_name, methods, _, _, n_cal = inputs(setting)
    out = OUT / f"{setting}-{eps}"
    cmd = [sys.executable, "-m", "knowno_drake.cli", "evaluate", "--setting", setting,
           "--records", str(RECORDS / cal_name), "--calibrate-on", str(n_cal),
           "--epsilon", str(eps), "--delta", str(DELTA), "--methods", methods,
           "--no-physics", "--seed", str(SEED), "--out", str(out),
           "--test-records", str(RECORDS / test_name)]
    subprocess.run(cmd, check=True, cwd=ROOT)
    full = json.loads((out / "summary.json").read_text())
    cal, test = split_of(setting)
    results = {}
    for m in ALL_METHODS:
        cal_m, test_m = method_records(cal, test, m)
        if not test_m:
            continue
        results[m] = evaluate_methods(cal_m, test_m, [m], epsilon=eps, delta=DELTA)[m]
        if m in full:  # the command's figures and these are the same computation
            assert results[m]["task_success"] == full[m]["task_success"], (setting, m)
        results[m]["n"] = (len(cal_m) if METHODS[m].calibrated else None, len(test_m))
    return results


@functools.cache
def split_of(setting: str):
    """The calibration and test records ``knowno evaluate`` uses for ``setting``."""
    *_, cal, test, n_cal = inputs(setting)
    return calibration_and_test(cal, n_cal, SEED, test)


def help_reduction(setting: str, eps: float, knowno: dict) -> str:
    """Simple Set's help at the smallest eps whose plan success matches KnowNo's (as the
    paper compares them), minus KnowNo's."""
    cal, test = split_of(setting)
    grid = [round(0.01 * i, 2) for i in range(1, 61)]
    rows = [r for r in sweep(cal, test, ["simple"], grid, delta=DELTA)
            if r["plan_success"] >= knowno["plan_success"]["value"] - 1e-9]
    if not rows:
        return "Simple Set never matches KnowNo's plan success"
    best = min(rows, key=lambda r: r["help_rate"])
    return (f"{best['help_rate'] - knowno['help_rate']['value']:+.2f} "
            f"(Simple Set ε = {best['epsilon']:.2f}: help {best['help_rate']:.2f})")


def by_category(setting: str, eps: float, methods: list[str]) -> str:
    """Set size and help per ambiguity type (the paper's table A2 for tabletop), each method
    on the test records that hold its field (n per category)."""
    cal, test = split_of(setting)
    cats = sorted({r.meta["category"] for r in test})
    lines = [f"By ambiguity type at 1-ε = {1 - eps:.2f} (set size / help, n):", "",
             "| method | " + " | ".join(cats) + " |", "|---|" + "---|" * len(cats)]
    for m in methods:
        cal_m, test_m = method_records(cal, test, m)
        cells = []
        for c in cats:
            group = [r for r in test_m if r.meta["category"] == c]
            if not group:
                cells.append("-")
                continue
            res = evaluate_methods(cal_m, group, [m], epsilon=eps, delta=DELTA)[m]
            size = "-" if res["set_size"] is None else f"{res['set_size']:.2f}"
            cells.append(f"{size} / {res['help_rate']['value']:.2f}, {len(group)}")
        lines.append(f"| {METHODS[m].label} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


# Where risk-controlled acting is compared with KnowNo: whole settings and the multi-label
# kitchen categories (acceptable alternatives split the scores, so KnowNo's sets hold them all).
RISK_ROWS = (("sorting", None), ("kitchen", None), ("kitchen", "multi_label"),
             ("kitchen", "creative_multi_label"), ("tabletop", None), ("bimanual", None))


def test_of(setting: str, category: str | None):
    cal, test = split_of(setting)
    return cal, [r for r in test if category is None or r.meta["category"] == category]


@functools.cache
def knowno_sweep(setting: str, category: str | None) -> tuple:
    """KnowNo over eps = 0.01 .. 0.60 on the test records (of the category)."""
    cal, test = test_of(setting, category)
    return tuple(sweep(cal, test, ["knowno"], [round(0.01 * i, 2) for i in range(1, 61)], delta=DELTA))


def matched(setting: str, category: str | None, plan_success: float) -> dict | None:
    """KnowNo's least-help row whose plan success reaches ``plan_success`` (None: none does)."""
    rows = [r for r in knowno_sweep(setting, category) if r["plan_success"] >= plan_success - 1e-9]
    return min(rows, key=lambda r: (r["help_rate"], -r["epsilon"])) if rows else None


def risk_table() -> str:
    """Risk-controlled acting against KnowNo at the same target, and against KnowNo at the
    epsilon matching its plan success."""
    lines = ["| setting | 1-ε | KnowNo success | KnowNo help | risk-controlled success | "
             "risk-controlled help | τ | help saved | KnowNo at the same plan success: ε, help | "
             "help saved there |", "|---|---|---|---|---|---|---|---|---|---|"]
    for setting, category in RISK_ROWS:
        cal, test = test_of(setting, category)
        for eps in EPSILONS:
            res = evaluate_methods(cal, test, ["knowno", "risk"], epsilon=eps, delta=DELTA)
            k, r = res["knowno"], res["risk"]
            tau = "-" if r["act_threshold"] is None else f"{r['act_threshold']:.3f}"
            row = matched(setting, category, r["plan_success"]["value"])
            there = ("never reached", "-") if row is None else (
                f"{row['epsilon']:.2f}, {row['help_rate']:.2f}",
                f"{row['help_rate'] - r['help_rate']['value']:+.2f}")
            lines.append(f"| {setting}{' ' + category if category else ''} ({len(test)}) | "
                         f"{1 - eps:.2f} | {_rate(k['task_success'])} | {k['help_rate']['value']:.2f} | "
                         f"{_rate(r['task_success'])} | {r['help_rate']['value']:.2f} | {tau} | "
                         f"{k['help_rate']['value'] - r['help_rate']['value']:+.2f} | {there[0]} | {there[1]} |")
    return "\n".join(lines)


def category_table(setting: str, eps: float) -> str:
    """Success, help and set size per category: KnowNo, risk-controlled acting and KnowNo
    calibrated per category (Mondrian); *below* where the interval lies under 1-eps."""
    cal, test = split_of(setting)
    cats = [r.meta["category"] for r in test]
    rules = {"knowno": make_rule("knowno", epsilon=eps, delta=DELTA, calibration=cal),
             "risk": make_rule("risk", epsilon=eps, delta=DELTA, calibration=cal),
             "mondrian": make_rule("knowno", epsilon=eps, delta=DELTA, calibration=cal, by="category")}
    rows = {m: summarize_by([judge(r, rule) for r in test], cats, eps) for m, rule in rules.items()}
    mondrian = rules["mondrian"]
    names = {"knowno": "KnowNo", "risk": "Risk-controlled", "mondrian": "KnowNo by category"}
    lines = [f"#### {setting}", "", "| category | method | cal N | n | success | help (step) | set size | |",
             "|---|---|---|---|---|---|---|---|"]
    for c in sorted(set(cats)):
        for m, by in rows.items():
            s = by[c]
            n_cal = mondrian.artifact.groups[c].n if m == "mondrian" else len(cal)
            size = "-" if s["set_size"] is None else f"{s['set_size']:.2f}"
            below = "**below**" if s["task_success"]["high"] < 1 - eps else ""
            lines.append(f"| {c} | {names[m]} | {n_cal} | {s['n']} | {_rate(s['task_success'])} | "
                         f"{_rate(s['help_rate'])} | {size} | {below} |")
    return "\n".join(lines) + "\n"


def mondrian_aim(setting: str, eps: float) -> tuple[str, bool]:
    """Whether KnowNo calibrated by category brings every group with >= 50 calibration
    records to within its Wilson interval of 1-eps."""
    cal, test = split_of(setting)
    rule = make_rule("knowno", epsilon=eps, delta=DELTA, calibration=cal, by="category")
    big = [c for c, f in rule.artifact.groups.items() if f.n >= 50]
    lows = {c: summarize([judge(r, rule) for r in test if r.meta["category"] == c], eps)["task_success"]
            for c in big}
    short = [c for c, t in lows.items() if t["high"] < 1 - eps]
    return (f"{len(big) - len(short)} of {len(big)} groups"
            + (f" (below: {', '.join(short)})" if short else ""), not short)


def top1(records) -> str:
    """Top-1 of the first step's scores (the top label is acceptable), with the count."""
    hits = [max(r.steps[0].scores, key=r.steps[0].scores.get) in r.steps[0].true for r in records]
    return f"{sum(hits) / len(hits):.2f} ({len(hits)})" if hits else "- (0)"


def top1_line(setting: str) -> str:
    *_, test, _ = inputs(setting)
    held = [r for r in test if heldout(r.meta["phrasing"])]
    cats = sorted({r.meta["category"] for r in test})
    per_category = ", ".join(f"{c} {top1([r for r in test if r.meta['category'] == c])}"
                             for c in cats)
    return (f"Top-1 accuracy of the scores on the test records (the top label is acceptable, "
            f"step 1): {top1(test)}; on held-out phrasings and templates: {top1(held)}; on "
            f"trained ones: {top1([r for r in test if r not in held])}. By category: "
            f"{per_category}.")


def aims(results: dict) -> str:
    """The issue's aims at 1-eps = 0.85, each with the measured figure and whether it is met."""
    eps = EPSILONS[0]
    lines = ["| aim | measured | met |", "|---|---|---|"]
    for (setting, category), paper in PAPER_HELP.items():
        cal, test = split_of(setting)
        test = [r for r in test if category is None or r.meta["category"] == category]
        help_rate = evaluate_methods(cal, test, ["knowno"], epsilon=eps,
                                     delta=DELTA)["knowno"]["help_rate"]["value"]
        lines.append(f"| {setting}{' ' + category if category else ''}: KnowNo help below the "
                     f"paper's {paper:.2f} | {help_rate:.2f} | {'yes' if help_rate < paper else 'no'} |")
    for setting, r in results.items():
        k = r[eps]["knowno"]
        on_target = k["task_success"]["high"] >= 1 - eps
        lines.append(f"| {setting}: task success within its interval of {1 - eps:.2f} | "
                     f"{_rate(k['task_success'])} | {'yes' if on_target else 'no'} |")
        reduction = help_reduction(setting, eps, k)
        value = float(reduction.split()[0]) if reduction[0] in "+-" else None
        lines.append(f"| {setting}: help >= 0.10 below Simple Set at matched plan success | "
                     f"{reduction} | {'yes' if value is not None and value >= 0.10 else 'no'} |")
        *_, test, _ = inputs(setting)
        hits = [max(x.steps[0].scores, key=x.steps[0].scores.get) in x.steps[0].true for x in test]
        rate = sum(hits) / len(hits)
        lines.append(f"| {setting}: top-1 >= 0.70 on test scenarios | {rate:.2f} | "
                     f"{'yes' if rate >= 0.7 else 'no'} |")
        rc = r[eps]["risk"]
        lines.append(f"| {setting}: risk-controlled task success within its interval of "
                     f"{1 - eps:.2f} | {_rate(rc['task_success'])} | "
                     f"{'yes' if rc['task_success']['high'] >= 1 - eps else 'no'} |")
    for setting, category in RISK_ROWS[:3]:
        cal, test = test_of(setting, category)
        res = evaluate_methods(cal, test, ["knowno", "risk"], epsilon=eps, delta=DELTA)
        k, rc = (res[m] for m in ("knowno", "risk"))
        saved = k["help_rate"]["value"] - rc["help_rate"]["value"]
        same = rc["plan_success"]["value"] >= k["plan_success"]["value"]
        lines.append(f"| {setting}{' ' + category if category else ''}: risk-controlled asks less "
                     f"than KnowNo at no lower plan success | help {rc['help_rate']['value']:.2f} vs "
                     f"{k['help_rate']['value']:.2f} ({saved:+.2f} saved), plan success "
                     f"{rc['plan_success']['value']:.2f} vs {k['plan_success']['value']:.2f} | "
                     f"{'yes' if saved > 0 and same else 'no'} |")
    for setting, r in results.items():
        missing = [METHODS[m].label for m in ALL_METHODS if m not in r[eps]]
        smallest = min(r[eps].values(), key=lambda v: v["n"][1])
        lines.append(f"| {setting}: every method has a figure | "
                     + (f"missing: {', '.join(missing)}" if missing else
                        f"{len(r[eps])} methods, smallest test N {smallest['n'][1]}")
                     + f" | {'no' if missing else 'yes'} |")
        named, n = binary_counts(setting)
        lines.append(f"| {setting}: Binary names an option in >= 95% of decisions | {named} of {n} | "
                     f"{'yes' if n and named >= 0.95 * n else 'no'} |")
    measured, met = mondrian_aim("kitchen", eps)
    lines.append(f"| kitchen: KnowNo calibrated by category brings every group with >= 50 "
                 f"calibration records within its interval of {1 - eps:.2f} | {measured} | "
                 f"{'yes' if met else 'no'} |")
    return "\n".join(lines)


def planner_summary() -> str:
    """The shipped adapter's training (its card) and the formulations' accuracy table
    (``accuracy.md``, from ``docs/results/accuracy.py``)."""
    card = json.loads((ROOT / "planners" / "llm" / "adapter" / "adapter.json").read_text())
    cfg = card["config"]
    training = (f"The shipped adapter (`{card['adapter']}`, SHA-256 `{card['adapter_sha256'][:12]}`) "
                f"was trained for {card['steps']} steps on {card['decisions']} decisions "
                f"({cfg['n_per_setting']} per setting, sampler seed {cfg['seed']}, {cfg['epochs']} "
                f"epoch, LoRA rank {cfg['rank']}, lr {cfg['lr']:g}) in {card['train_s'] / 60:.0f} "
                f"minutes on one CPU thread ({card['s_per_example']} s per candidate prompt); "
                f"loss {card['loss_first_25']:.3f} -> {card['loss_last_25']:.3f} (first / last 25 "
                "steps).")
    return training + "\n\n" + (DOCS / "accuracy.md").read_text()


def _rate(r: dict) -> str:
    return f"{r['value']:.2f} [{r['low']:.2f}, {r['high']:.2f}]"


def _n(s: dict) -> str:
    cal, test = s["n"]
    return f"{test}" if cal is None else f"{cal} / {test}"


def table(setting: str, results: dict[float, dict]) -> str:
    cal_name, test_name, *_, n_cal = inputs(setting)
    n_test = len(split_of(setting)[1])
    source = f"calibration `{cal_name}` (N = {n_cal}), test `{test_name}` ({n_test})"
    lines = [f"### {setting}", "", f"{source}; δ = {DELTA}, plan level. N: the calibration / "
             "test records a method is evaluated on (those that hold its field).", "",
             "| 1-ε | method | N | plan success | set size | help (step) | help (trial) | deviation |",
             "|---|---|---|---|---|---|---|---|"]
    for eps, summary in results.items():
        for m, s in summary.items():
            size = "-" if s["set_size"] is None else f"{s['set_size']:.2f}"
            lines.append(f"| {1 - eps:.2f} | {METHODS[m].label} | {_n(s)} | {_rate(s['task_success'])} "
                         f"| {size} | {s['help_rate']['value']:.2f} | {s['help_rate_trial']['value']:.2f} "
                         f"| {s['deviation']['value']:+.2f} |")
    if setting == "tabletop":
        lines += ["", by_category(setting, EPSILONS[0], ["knowno", "risk", "simple", "rawprob",
                                                         "perplexity"])]
    lines += ["", binary_named(setting), "",
              "KnowNo's help reduction (Simple Set's help minus KnowNo's, Simple Set at the "
              "ε matching KnowNo's plan success): "
              + "; ".join(f"1-ε = {1 - e:.2f}: {help_reduction(setting, e, r['knowno'])}"
                          for e, r in results.items()) + ".", "",
              top1_line(setting), "", f"*Paper:* {PAPER[setting]}", ""]
    return "\n".join(lines)


def coverage_table() -> str:
    """Which records hold each baseline's field, and the code that computed it."""
    lines = ["| setting | field | test records | calibration records | computed by |",
             "|---|---|---|---|---|"]
    for setting in SETTINGS:
        *_, cal, test, _ = inputs(setting)
        for field in BASELINE_FIELDS:
            held = [r for r in test if r.holds(field)]
            cal_held = [r for r in cal if r.holds(field)]
            codes = {(r.field_provenance(field) or {}).get("code", {}).get("commit") or "-"
                     for r in held + cal_held}
            lines.append(f"| {setting} | `{field}` | {len(held)} of {len(test)} | "
                         f"{len(cal_held)} of {len(cal)} | {', '.join(c[:7] for c in sorted(codes))} |")
    return "\n".join(lines)


def binary_counts(setting: str) -> tuple[int, int]:
    """Binary's decisions on the test records that hold it, and how many name an option."""
    *_, test, _ = inputs(setting)
    steps = [s for r in test if r.holds("binary") for s in r.steps]
    return sum(s.binary.label is not None for s in steps), len(steps)


def binary_named(setting: str) -> str:
    named, n = binary_counts(setting)
    return (f"Binary's own answer names an option in {named} of {n} decisions"
            + (f" ({named / n:.2f})." if n else "."))


PHYSICS_SETTINGS = ("tabletop", "bimanual")
# 1-eps = 0.85 and 0.75 with every method; 0.6 with KnowNo and risk-controlled acting,
# execution-aware with KnowNo alone: execution-aware calibration needs about 1 - eps_hat of
# the calibration scenarios to have an executing option, so it is feasible only at targets
# the station's physics can reach.
PHYSICS_EPSILONS = (0.15, 0.25, 0.4)


def physics_groups(setting: str, truth: str, eps: float) -> list[tuple[list[str], str, str]]:
    """(methods, calibration file, test file) per ``knowno evaluate`` run: the methods every
    record holds on the committed files, each subset's methods on its records written to out/."""
    cal_name, test_name, full, cal, test, _ = inputs(setting)
    if truth == "execution":
        return [(["knowno"], str(RECORDS / cal_name), str(RECORDS / test_name))]
    wanted = ALL_METHODS if eps in PHYSICS_EPSILONS[:2] else ("knowno", "risk")
    out = [([m for m in wanted if m in full.split(",")], str(RECORDS / cal_name), str(RECORDS / test_name))]
    groups, cals = {}, {}  # one run per test subset, calibrated on its calibrated methods' records
    for m in wanted:
        cal_m, test_m = method_records(cal, test, m)
        if m in full.split(",") or not test_m:
            continue
        key = tuple(r.id for r in test_m)
        groups.setdefault(key, []).append(m)
        if METHODS[m].calibrated:
            ids = tuple(r.id for r in cal_m)
            assert cals.setdefault(key, ids) == ids, (setting, m)  # rawprob, perplexity: one subset
    for test_ids, methods in groups.items():
        files = []
        for kind, ids, records in (("cal", cals.get(test_ids, tuple(r.id for r in cal)), cal),
                                   ("test", test_ids, test)):
            path = OUT / f"{setting}-{'-'.join(methods)}-{kind}.jsonl"
            path.parent.mkdir(parents=True, exist_ok=True)
            keep = set(ids)
            path.write_text("".join(r.to_json_line() + "\n" for r in records if r.id in keep))
            files.append(str(path))
        out.append((methods, *files))
    return out


def run_physics(setting: str, truth: str, eps: float) -> tuple[dict | None, str]:
    """``knowno evaluate`` with physics, each method on the records that hold its field;
    (summary with each method's N, "") or (None, the error) when the execution-aware
    calibration is impossible at this level."""
    summary = {}
    for i, (methods, cal_file, test_file) in enumerate(physics_groups(setting, truth, eps)):
        out = OUT / f"{setting}-physics-{truth}-{eps}-{i}"
        cmd = [sys.executable, "-m", "knowno_drake.cli", "evaluate", "--setting", setting,
               "--records", cal_file, "--test-records", test_file,
               "--scenarios", str(RECORDS / f"{setting}-test-scenarios.jsonl"),
               "--cache", str(RECORDS / f"{setting}-test.executions.jsonl"),
               "--epsilon", str(eps), "--delta", str(DELTA), "--truth", truth,
               "--methods", ",".join(methods), "--executor", "serial", "--seed", str(SEED),
               "--out", str(out)]
        done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
        if done.returncode == 2:  # "knowno evaluate: error: FILE, field 'epsilon': why"
            return None, done.stderr.strip().splitlines()[-1].split("field 'epsilon': ", 1)[-1]
        done.check_returncode()
        n = (len(load_records(cal_file)), len(load_records(test_file)))
        for m, s in json.loads((out / "summary.json").read_text()).items():
            summary[m] = {**s, "n": [n[0] if METHODS[m].calibrated else None, n[1]]}
    (DOCS / f"physics-{setting}-{truth}-{eps}.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary, ""


def executable_share(records) -> str:
    """Calibration scenarios with an acceptable option that executes (the ceiling)."""
    hits = sum(all(s.executes for s in r.steps) for r in records)
    return f"{hits / len(records):.2f} ({hits} of {len(records)})"


def failure_kind(finish: str) -> str:
    """The kind of one execution's end: done, the planner's reason, the grasp or the physics."""
    if finish == "all steps done":
        return "done"
    if finish.startswith("simulation failed") or finish.startswith("cut off"):
        return "simulation"
    return finish.removeprefix("execution failed: ").split(" (")[0].split(":")[0]


def execution_outcomes(setting: str) -> str:
    """How the runs behind the calibration records' ``executes`` ended, and how many of the
    finished ones reached their goal (the cache's final states judged again)."""
    from knowno_drake.execute import ExecutionCache
    from knowno_drake.judge import FinalState, goal_reached
    from knowno_drake.scenarios.io import read_tasks
    from planners.actions import Action

    scenarios = {t.id: t for t in read_tasks(RECORDS / f"{setting}-scenarios.jsonl")}
    kinds, reached = {}, 0
    for row in ExecutionCache(RECORDS / f"{setting}-cal.executions.jsonl").rows.values():
        state = FinalState.from_dict(row["state"])
        kind = failure_kind(state.finish)
        kinds[kind] = kinds.get(kind, 0) + 1
        actions = tuple(Action.from_dict(a) for a in row["actions"])
        reached += kind == "done" and goal_reached(scenarios[row["id"]], actions, state, row["seed"])
    n = sum(kinds.values())
    parts = ", ".join(f"{k} {v}" for k, v in sorted(kinds.items(), key=lambda kv: -kv[1]))
    return f"Calibration executions ({n} distinct runs): {parts}; goal reached {reached} ({reached / n:.2f})."


def physics_table(setting: str) -> str:
    cal_name, test_name, *_, cal, test, n_cal = inputs(setting)
    lines = [f"#### {setting}", "",
             f"Calibration `{cal_name}` (N = {n_cal}, each acceptable option executed), test "
             f"`{test_name}` ({len(test)} scenarios, physics); δ = {DELTA}. Calibration "
             f"scenarios with an acceptable option that executes: {executable_share(cal)}. "
             + execution_outcomes(setting), "",
             "| 1-ε | method | calibrated on | N | plan success | physical success | set size | "
             "help | physical target met |", "|---|---|---|---|---|---|---|---|---|"]
    notes = []
    for eps in PHYSICS_EPSILONS:
        plan, _ = run_physics(setting, "plan", eps)
        aware, error = run_physics(setting, "execution", eps)
        rows = [(m, "acceptable", s) for m, s in plan.items()]
        if aware is not None:
            rows.insert(1, ("knowno", "acceptable and executes", aware["knowno"]))
        for m, truth, s in rows:
            size = "-" if s["set_size"] is None else f"{s['set_size']:.2f}"
            met = "yes" if s["task_success"]["high"] >= 1 - eps else "no"
            lines.append(f"| {1 - eps:.2f} | {METHODS[m].label} | {truth} | {_n(s)} | {_rate(s['plan_success'])} | "
                         f"{_rate(s['task_success'])} | {size} | {s['help_rate']['value']:.2f} | {met} |")
        k = plan["knowno"]
        notes.append(f"At 1-ε = {1 - eps:.2f}: plan-level KnowNo's execution failure rate (plan "
                     f"minus physical success) {k['plan_success']['value'] - k['task_success']['value']:.2f}"
                     + ("." if aware is not None else
                        f"; execution-aware KnowNo cannot be calibrated: {error}"))
    return "\n".join(lines) + "\n\n" + "\n\n".join(notes) + "\n"


def main() -> None:
    results = {s: {e: run_evaluate(s, e) for e in EPSILONS} for s in SETTINGS}
    text = "\n".join(table(s, r) for s, r in results.items())
    text += ("\n### Physical task success\n\nEvery method's executed action (the option it acts "
             "on, or the simulated human's pick from its set) carried out in the station, "
             "replaying the test record's options and seed; the final physical state judged "
             "(knowno_drake/episode.py). Rates with 95% Wilson intervals.\n\n"
             + "\n".join(physics_table(s) for s in PHYSICS_SETTINGS))
    text += ("\n### Risk-controlled acting against KnowNo\n\nRisk-controlled acting acts alone "
             "on the top option when it scores at least τ, chosen on the calibration records so "
             "that acting alone on an unacceptable option has risk ≤ ε/2 with probability "
             "1-δ/2 (Learn-then-Test), and otherwise asks with the KnowNo set at ε/2, δ/2 "
             "(docs/design.md §6): the same guarantee as KnowNo at 1-ε. Plan level, δ = "
             f"{DELTA}; help per step; help saved = KnowNo's help minus risk-controlled "
             "acting's; the last two columns compare KnowNo at the ε (swept 0.01-0.60) whose "
             "plan success reaches risk-controlled acting's.\n\n" + risk_table() + "\n")
    text += (f"\n### Success by category at 1-ε = {1 - EPSILONS[0]:.2f}\n\nThe guarantee is "
             "marginal over each setting's scenarios; by category (the scenario's ambiguity "
             "type) it can fail. Plan level, 95% Wilson intervals; **below** marks a group "
             "whose interval lies under 1-ε. \"KnowNo by category\" is Mondrian CP (`knowno "
             "calibrate --by category`): each category calibrated on its own calibration "
             "records (cal N), as a deployment that observes the category could.\n\n"
             + "\n".join(category_table(s, EPSILONS[0]) for s in SETTINGS))
    text += ("\n### The baselines' records\n\nThe records that hold each baseline's field "
             "(the first of each file: `knowno collect --update --baselines ... --first N`, "
             "`data/records/baselines.sh`) and the commit of the code that computed it "
             "(`meta.baselines`, else the scores' provenance).\n\n" + coverage_table() + "\n")
    text += "\n### Aims at 1-ε = 0.85\n\n" + aims(results) + "\n"
    text += "\n### The planner's scores\n\n" + planner_summary() + "\n"
    (DOCS / "results.md").write_text(f"# Results with the embedded model\n\n{text}")
    deviations = {s: {m: v["deviation"]["value"] for m, v in r[EPSILONS[0]].items()}
                  for s, r in results.items()}
    plot_deviation(deviations, DOCS / "deviation.png", 1 - EPSILONS[0])
    for s in ("tabletop", "kitchen"):
        for name in ("success_vs_help.png", "success_vs_set_size.png"):
            shutil.copy(OUT / f"{s}-{EPSILONS[0]}" / name, DOCS / f"{s}-{name}")
    readme = (ROOT / "README.md").read_text()
    head, rest = readme.split(BEGIN)
    _, tail = rest.split(END)
    (ROOT / "README.md").write_text(f"{head}{BEGIN}\n{text}\n{END}{tail}")
    print(f"results: {DOCS / 'results.md'}, README tables, {DOCS / 'deviation.png'}")


if __name__ == "__main__":
    main()
