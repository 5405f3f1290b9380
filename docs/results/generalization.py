"""How the planners carry over to instructions they were not trained on (issue 22).

Per planner, setting and split, on fresh scenes at the validation seed (never trained,
calibrated or tested on), one decision each (multi-step sorting: at a random step of an
acceptable branch, with its history):

- splits: ``in-distribution`` (the samplers, trained phrasings), ``held-out phrasings``
  (the samplers' held-out phrasings and templates), ``held-out families`` (instruction
  families written outside the samplers, never trained on: ``scenarios.families``) and
  ``held-out combinations`` (training families' held-out object/property combinations);
- top-1 (the best-scored label is acceptable; "not listed" when no option is), candidate
  recall (an acceptable action among the four options), the confident-error rate (every
  acceptable label scored < 0.05) and the expected calibration error of the top score;
- conformal prediction at 1-eps = 0.85, delta = 0.01, calibrated by leave-one-out on the
  setting's scenes of every split together (each scene's set uses the qhat of the
  setting's other scenes; a split alone is too small for delta = 0.01, which needs 29
  calibration scenes for the loosest bound): success (a correct singleton, or help with
  an acceptable option in the set), help rate and set size.

Planners: ``shipped`` (the default: per-option scores, shipped adapter) and ``scene``
(``planners.llm.scene`` with its adapter and the station's facts); ``scene+T`` is
``scene`` with P(yes) tempered by the temperature that fits the in-distribution split best
(recomputed from the rows: the four options do not change with T).

Rows go to ``generalization.jsonl`` (one per planner and scene; rerunning resumes, and
two processes may append at once), the tables to ``generalization.md``:

    python docs/results/generalization.py measure --planner shipped [--settings ...] [--n 20]
    python docs/results/generalization.py report [--n 20]
"""
from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from collections import defaultdict
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from accuracy import rows  # noqa: E402  (the journal reader the results scripts share)

JOURNAL = HERE / "generalization.jsonl"
SETTINGS = ("kitchen", "bimanual", "tabletop", "sorting")
SPLITS = ("in-distribution", "held-out phrasings", "held-out families",
          "held-out combinations")
PLANNERS = ("shipped", "scene")
EPSILON, DELTA, CONFIDENT = 0.15, 0.01, 0.05
N = 20  # scenes per split and setting: what two shared cores measure in the time there was
TEMPERATURES = tuple(round(0.5 + 0.1 * i, 1) for i in range(36))  # 0.5 .. 4.0


def tasks(setting: str, split: str, n: int) -> list:
    """The split's ``n`` scenes of ``setting`` at the validation seed (maybe none)."""
    from knowno_drake.scenarios import sample
    from knowno_drake.scenarios.families import sample_families
    from knowno_drake.scenarios.phrasings import heldout
    from knowno_drake.scenarios.seeds import SEEDS

    seed = SEEDS["validation"].start
    if split in ("held-out families", "held-out combinations"):
        return sample_families(setting, n, seed, "heldout" if split == "held-out families"
                               else "combo")
    want, drawn, out = split == "held-out phrasings", 0, []
    while len(out) < n:
        batch = sample(setting, drawn + 4 * n, seed)[drawn:]
        drawn += len(batch)
        out += [s for s in batch if heldout(s.meta["phrasing"]) == want]
    return out[:n]


def decision_point(task, rng) -> tuple[list[str], list[dict]]:
    """(history, acceptable entries) at a random step of a random acceptable branch."""
    from knowno_drake.scenarios import SETTINGS as MODULES
    from planners.actions import Action
    from planners.llm.grammar import render_action

    module, done = MODULES[task.setting], ()
    for _ in range(int(rng.integers(module.STEPS))):
        acceptable = module.acceptable_at(task, done)
        if not acceptable:
            break
        done = done + (Action.from_entry(acceptable[int(rng.integers(len(acceptable)))]),)
    return ([render_action(a, task.setting) for a in done],
            module.acceptable_at(task, done))


def _backend(planner: str):
    from planners.llm.backends import BackendConfig, backend_for
    from planners.llm.scene import scene_backend

    config = BackendConfig(kind="embedded").model_dump_json()
    return backend_for(scene_backend(config) if planner == "scene" else config)


def measure(planner: str, settings: list[str], splits: list[str], n: int,
            journal: Path) -> None:
    import numpy as np

    from calibration.provenance import check_same
    from knowno_drake.scenarios.seeds import scenario_seed
    from knowno_drake.human import acceptable_labels
    from knowno_drake.progress import progress_bar
    from knowno_drake.provenance import code_version
    from knowno_drake.scenarios import SETTINGS as MODULES
    from knowno_drake.scenarios.seeds import SEEDS
    from knowno_drake.scene_facts import task_facts
    from planners.llm.mcqa import provenance, run_mcqa

    formulation = "scene" if planner == "scene" else "options"
    backend, code = _backend(planner), code_version()
    seed = SEEDS["validation"].start
    mine = [r for r in rows(journal) if r["planner"] == planner]
    for r in mine:  # a resumed run must score with what scored the rows there, same code
        check_same(r["provenance"], {**provenance(backend.describe(), r["setting"], "grounded",
                                                  formulation), "code": code},
                   expected_from=f"{journal.name} ({r['id']})", got_from="this run")
    done = {r["id"] for r in mine}
    todo = [(split, t) for setting in settings for split in splits
            for t in tasks(setting, split, n) if t.id not in done]
    with progress_bar(planner, len(todo)) as advance, open(journal, "a") as out:
        for split, t in todo:
            module = MODULES[t.setting]
            rng = np.random.default_rng(scenario_seed(seed, t.id))
            history, acceptable = decision_point(t, rng)
            before, t0 = backend.decoded_tokens, time.perf_counter()
            r = run_mcqa(backend, setting=t.setting, objects=list(t.objects),
                         instruction=t.instruction, places=list(t.places or module.PLACES),
                         history=history, seed=scenario_seed(seed, t.id),
                         formulation=formulation,
                         facts=task_facts(t) if planner == "scene" else None)
            seconds = time.perf_counter() - t0
            out.write(json.dumps({
                "planner": planner, "id": t.id, "setting": t.setting, "split": split,
                "category": t.category, "family": t.meta.get("family")
                or t.meta["phrasing"].rsplit("/", 1)[0], "instruction": t.instruction,
                "options": r.options, "scores": r.scores, "not_listed": r.not_listed,
                "true": acceptable_labels(r.actions, r.not_listed, acceptable),
                "seconds": round(seconds, 3), "tokens": backend.decoded_tokens - before,
                "provenance": {**r.provenance, "code": code}}) + "\n")
            out.flush()
            advance()


# -- metrics ------------------------------------------------------------------------------
def p_yes_of(row: dict) -> dict[str, float]:
    """Each listed option's P(yes), recovered from the label scores: scores are
    ``p_i / Z`` and ``prod(1 - p_i) / Z`` (``option_scores.label_scores``), and the one
    ``Z`` in (0, 1 / max score] that makes them consistent is found by bisection."""
    listed = {k: v for k, v in row["scores"].items() if k != row["not_listed"]}
    top, rest = max(listed.values()), row["scores"][row["not_listed"]]

    def gap(z: float) -> float:  # increasing in z
        return rest * z - math.prod(1.0 - min(1.0, s * z) for s in listed.values())

    lo, hi = 0.0, 1.0 / top
    for _ in range(100):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if gap(mid) < 0 else (lo, mid)
    return {k: min(1.0, s * hi) for k, s in listed.items()}


def tempered(row: dict, temperature: float) -> dict[str, float]:
    """The row's label scores with every P(yes) tempered: sigmoid(logit(p) / T)."""
    from planners.llm.option_scores import label_scores

    def temper(p: float) -> float:
        p = min(max(p, 1e-9), 1 - 1e-9)
        return 1.0 / (1.0 + math.exp(-(math.log(p) - math.log(1 - p)) / temperature))

    return label_scores({k: temper(p) for k, p in p_yes_of(row).items()}, row["not_listed"])


def fit_temperature(rows_: list[dict]) -> float:
    """The temperature of TEMPERATURES with the least negative log-likelihood of the
    acceptable labels (their summed score) on ``rows_``."""
    def nll(t: float) -> float:
        return -sum(math.log(max(1e-12, sum(tempered(r, t)[y] for y in r["true"])))
                    for r in rows_)

    return min(TEMPERATURES, key=nll)


def _success(scores: dict, true: list[str], not_listed: str, qhat: float) -> tuple:
    """(success, help, set size) of one decision under CP with ``qhat``."""
    from calibration.conformal import prediction_set
    from calibration.methods import act_or_ask

    pred = prediction_set(scores, qhat)
    d = act_or_ask(pred, {k: None if k == not_listed else k for k in scores})
    ok = (d.chosen in true) if not d.help else any(y in true for y in pred)
    return ok, d.help, len(pred)


def conformal(group: list[dict]) -> dict[str, tuple] | None:
    """Leave-one-out CP outcomes (success, help, size) per row id: each row's set uses the
    qhat of the other rows; None when they are too few for EPSILON and DELTA."""
    import numpy as np

    from calibration.conformal import (conditional_epsilon, conformal_quantile,
                                       min_calibration_size)

    n = len(group)
    if n - 1 < min_calibration_size(EPSILON, DELTA):
        return None
    kappa = np.array([1.0 - max(r["scores"][y] for y in r["true"]) for r in group])
    eps_hat = conditional_epsilon(n - 1, EPSILON, DELTA)
    return {r["id"]: _success(r["scores"], r["true"], r["not_listed"],
                              conformal_quantile(np.delete(kappa, i), eps_hat))
            for i, r in enumerate(group)}


def deployed_qhat(planner: str, group: list[dict]) -> float | None:
    """The qhat ``knowno run`` would use for ``group``'s setting: CP fitted on the planner's
    shipped calibration records (``demo.calibration_records``); None when there are none
    of the scorer of ``group``'s rows (another adapter's A/B rows) or for a tempered
    variant. Rows of more than one scorer are an error."""
    from calibration.conformal import ConformalCalibrator
    from calibration.provenance import SCORER, check_same, common_provenance
    from calibration.records import load_records
    from knowno_drake.demo import calibration_records

    if planner not in PLANNERS:
        return None
    for r in group:
        check_same(group[0]["provenance"], r["provenance"], keys=SCORER,
                   expected_from=f"row {group[0]['id']}", got_from=f"row {r['id']}")
    path = calibration_records(group[0]["setting"], formulation="scene" if planner == "scene"
                               else "options")
    if not path.exists():
        return None
    records = load_records(path)
    recorded = common_provenance(records, path) or {}
    if any(recorded.get(k) != group[0]["provenance"].get(k) for k in SCORER):
        return None
    return ConformalCalibrator(EPSILON, DELTA).fit(records).qhat


def ece(group: list[dict], bins: int = 10) -> float:
    """Expected calibration error of the top score against top-1 hits."""
    buckets = defaultdict(list)
    for r in group:
        top = max(r["scores"], key=r["scores"].get)
        buckets[min(bins - 1, int(r["scores"][top] * bins))].append(
            (r["scores"][top], top in r["true"]))
    return sum(abs(statistics.mean(c for c, _ in b) - statistics.mean(h for _, h in b))
               * len(b) for b in buckets.values()) / len(group)


def summary(group: list[dict], cp: list[tuple] | None) -> dict:
    """The numbers of one table row."""
    def rate(values) -> float:
        values = list(values)
        return round(sum(values) / len(values), 3)

    out = {"n": len(group),
           "top1": rate(max(r["scores"], key=r["scores"].get) in r["true"] for r in group),
           "recall": rate(any(y != r["not_listed"] for y in r["true"]) for r in group),
           "confident_error": rate(max(r["scores"][y] for y in r["true"]) < CONFIDENT
                                   for r in group),
           "ece": round(ece(group), 3)}
    if cp is not None:
        out |= {"success": rate(c[0] for c in cp), "help": rate(c[1] for c in cp),
                "set_size": round(statistics.mean(c[2] for c in cp), 2)}
    return out


def variants(all_rows: list[dict], n: int) -> dict[str, list[dict]]:
    """Rows per planner on the first ``n`` scenes of each split that every planner
    measured, with ``scene+T`` recomputed at the fitted temperature."""
    first = {t.id for setting in SETTINGS for split in SPLITS for t in tasks(setting, split, n)}
    out = {p: [r for r in all_rows if r["planner"] == p and r["id"] in first]
           for p in PLANNERS}
    common = set.intersection(*({r["id"] for r in v} for v in out.values() if v))
    out = {p: [r for r in v if r["id"] in common] for p, v in out.items()}  # the same scenes
    scene = out.get("scene") or []
    fit = [r for r in scene if r["split"] == "in-distribution"]
    if fit:
        t = fit_temperature(fit)
        out[f"scene+T (T={t:g})"] = [r | {"scores": tempered(r, t)} for r in scene]
    return {k: v for k, v in out.items() if v}


def commit_label(code: dict | None) -> str:
    """A row's code version as its short commit, "+dirty" when it was; "?" when unknown."""
    if not code or not code.get("commit"):
        return "?"
    return code["commit"][:7] + ("+dirty" if code.get("dirty") else "")


def report(journal: Path, n: int) -> str:
    """generalization.md's text; also writes the numbers as generalization-summary.json."""
    by_planner = variants(rows(journal), n)
    numbers, lines = [], []
    head = ["planner", "setting", "split", "N", "top-1", "recall", "conf. err",
            "ECE", "success", "help", "set size", "median s"]
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    cat_lines = ["| planner | setting | split | category | N | top-1 | recall | conf. err | "
                 "success | help |", "|" + "---|" * 10]
    deployed = ["| planner | setting | qhat | split | N | success | help | set size |",
                "|" + "---|" * 8]
    for planner, mine in by_planner.items():
        for setting in SETTINGS:
            qhat = deployed_qhat(planner, [r for r in mine if r["setting"] == setting])
            for split in SPLITS if qhat is not None else ():
                group = [r for r in mine if r["setting"] == setting and r["split"] == split]
                if group:
                    c = summary(group, [_success(r["scores"], r["true"], r["not_listed"], qhat)
                                        for r in group])
                    numbers.append({"planner": planner, "setting": setting, "split": split,
                                    "calibration": "shipped records", "qhat": qhat, **c})
                    deployed.append("| " + " | ".join(str(x) for x in (
                        planner, setting, round(qhat, 3), split, c["n"], c["success"],
                        c["help"], c["set_size"])) + " |")
            cp_all = conformal([r for r in mine if r["setting"] == setting])
            for split in SPLITS:
                group = [r for r in mine if r["setting"] == setting and r["split"] == split]
                if not group:
                    continue
                cp = [cp_all[r["id"]] for r in group] if cp_all else None
                s = summary(group, cp)
                s["median_s"] = round(statistics.median(r["seconds"] for r in group), 2)
                numbers.append({"planner": planner, "setting": setting, "split": split, **s})
                lines.append("| " + " | ".join(str(x) for x in (
                    planner, setting, split, s["n"], s["top1"], s["recall"],
                    s["confident_error"], s["ece"], s.get("success", "-"), s.get("help", "-"),
                    s.get("set_size", "-"), s["median_s"])) + " |")
                for cat in sorted({r["category"] for r in group}):
                    idx = [i for i, r in enumerate(group) if r["category"] == cat]
                    c = summary([group[i] for i in idx], [cp[i] for i in idx] if cp else None)
                    numbers.append({"planner": planner, "setting": setting, "split": split,
                                    "category": cat, **c})
                    cat_lines.append("| " + " | ".join(str(x) for x in (
                        planner, setting, split, cat, c["n"], c["top1"], c["recall"],
                        c["confident_error"], c.get("success", "-"), c.get("help", "-")))
                        + " |")
    single = {t.id for split in SPLITS for t in tasks("kitchen", split, n)
              if len(t.acceptable) == 1}
    one_lines = ["| planner | split | N | top-1 | recall | conf. err | success | help |",
                 "|" + "---|" * 8]
    for planner, mine in by_planner.items():
        kitchen_rows = [r for r in mine if r["setting"] == "kitchen"]
        cp_all = conformal(kitchen_rows)
        for split in SPLITS:
            group = [r for r in kitchen_rows if r["split"] == split and r["id"] in single]
            if not group:
                continue
            c = summary(group, [cp_all[r["id"]] for r in group] if cp_all else None)
            numbers.append({"planner": planner, "setting": "kitchen", "split": split,
                            "category": "single reading", **c})
            one_lines.append("| " + " | ".join(str(x) for x in (
                planner, split, c["n"], c["top1"], c["recall"], c["confident_error"],
                c.get("success", "-"), c.get("help", "-"))) + " |")
    (journal.parent / "generalization-summary.json").write_text(
        json.dumps(numbers, indent=1) + "\n")
    n = {p: len(v) for p, v in by_planner.items()}
    code = sorted({commit_label(r["provenance"].get("code"))
                   for v in by_planner.values() for r in v})
    return "\n".join([
        "# Generalisation to instructions not trained on",
        "",
        "Made by `python docs/results/generalization.py report` from the rows of "
        "`generalization.jsonl` (`measure`); the numbers are also in "
        "`generalization-summary.json`. Scenes at the validation seed; decisions per "
        f"planner: {n}; measured by the code of commit {', '.join(code)}. CP at 1-eps = "
        f"{1 - EPSILON:g}, delta = {DELTA:g}, calibrated by "
        "leave-one-out on the setting's scenes of all splits together. Confident error: every acceptable label scored "
        f"< {CONFIDENT:g}. Recall: an acceptable action among the four options. Median s: "
        "one decision on one thread, two measuring processes side by side on a 2-core "
        "machine.",
        "", *lines, "", "## Kitchen scenes with a single reading",
        "", "One acceptable action (CP as above, calibrated on all the kitchen scenes).", "",
        *one_lines, "", "## CP as `knowno run` deploys it",
        "", "Calibrated once on the planner's 400 shipped calibration records of the setting "
        "(the samplers' scenarios: `data/records/S-cal.jsonl`, the scene planner's "
        "`S-cal-scene.jsonl`; sorting's scene planner, and an adapter measured for an A/B, have "
        "none), at 1-eps = "
        f"{1 - EPSILON:g}, delta = {DELTA:g}, then applied to every split: the guarantee "
        "holds for scenes drawn like the calibration ones, and the held-out splits show what "
        "happens to success when they are not.", "", *deployed,
        "", "## By category", "", *cat_lines, ""])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    m = sub.add_parser("measure")
    m.add_argument("--planner", choices=PLANNERS, required=True)
    m.add_argument("--settings", default=",".join(SETTINGS))
    m.add_argument("--splits", default=",".join(SPLITS))
    m.add_argument("--n", type=int, default=N, help="scenes per split and setting")
    r = sub.add_parser("report")
    r.add_argument("--n", type=int, default=N, help="scenes per split and setting")
    ap.add_argument("--journal", type=Path, default=JOURNAL, help="the rows' file")
    args = ap.parse_args()
    if args.cmd == "measure":
        measure(args.planner, args.settings.split(","), args.splits.split(","), args.n,
                args.journal)
    else:
        (args.journal.parent / "generalization.md").write_text(report(args.journal, args.n))
    sys.exit(0)


if __name__ == "__main__":
    main()
