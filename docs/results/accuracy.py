"""Top-1 accuracy of each scoring formulation, with and without the fine-tuned adapter.

On fresh scenarios (``--n`` per setting at the validation seed, never trained, calibrated
or tested on), every contender runs the same decision: the same scene, the same MCQA seed,
step 0. Top-1 is a hit when the highest-scored label is acceptable ("not listed" when no
option is). Contenders: the bare model's letters (the paper's MCQA, the old default), its
letters averaged over the 5 cyclic label assignments, its per-option scores, and the
fine-tuned adapter's per-option scores and letters. Held-out phrasings are reported apart.

Results go to ``accuracy.jsonl`` (one line per scenario and contender; rerunning resumes)
and the table to ``accuracy.md``:

    python docs/results/accuracy.py [--n 30] [--contenders base-letters,...]
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
CONTENDERS = {  # name -> (backend, formulation)
    "base-letters": ("embedded-base", "letters"),
    "base-letters-cyclic": ("embedded-base", "letters-cyclic"),
    "base-options": ("embedded-base", "options"),
    "tuned-options": ("embedded", "options"),
    "tuned-letters": ("embedded", "letters"),
}


def measure(contender: str, n: int, journal: Path) -> None:
    from calibration.provenance import check_same
    from planners.llm.backends import backend_config, backend_for
    from knowno_drake.scenarios.seeds import scenario_seed
    from knowno_drake.human import acceptable_labels
    from knowno_drake.progress import progress_bar
    from knowno_drake.scenarios import SETTINGS, sample
    from knowno_drake.scenarios.phrasings import heldout
    from knowno_drake.scenarios.seeds import SEEDS
    from planners.llm.mcqa import provenance, run_mcqa

    seed = SEEDS["validation"].start
    kind, formulation = CONTENDERS[contender]
    backend = backend_for(backend_config(kind))
    mine = [r for r in rows(journal) if r["contender"] == contender]
    for r in mine:  # a resumed run must score with what scored the rows already there
        check_same(r["provenance"], provenance(backend.describe(), r["setting"], "grounded",
                                               formulation),
                   expected_from=f"{journal.name} ({r['id']})", got_from="this run")
    done = {(r["contender"], r["id"]) for r in mine}
    todo = [s for setting in SETTINGS for s in sample(setting, n, seed)
            if (contender, s.id) not in done]
    with progress_bar(contender, len(todo)) as advance, open(journal, "a") as out:
        for s in todo:
            module = SETTINGS[s.setting]
            r = run_mcqa(backend, setting=s.setting, objects=list(s.objects),
                         instruction=s.instruction, places=list(s.places or module.PLACES),
                         seed=scenario_seed(seed, s.id), formulation=formulation)
            true = acceptable_labels(r.actions, r.not_listed, module.acceptable_at(s, ()))
            out.write(json.dumps({
                "contender": contender, "id": s.id, "setting": s.setting,
                "heldout": heldout(s.meta["phrasing"]), "top1": max(r.scores, key=r.scores.get) in true,
                "provenance": r.provenance}) + "\n")
            out.flush()
            advance()


def rows(journal: Path) -> list[dict]:
    if not journal.exists():
        return []
    return [json.loads(line) for line in journal.read_text().splitlines() if line.strip()]


def table(rows: list[dict]) -> str:
    settings = ("tabletop", "sorting", "bimanual", "kitchen")
    head = ["contender", *settings, "all", "held-out phrasings"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for contender in CONTENDERS:
        mine = [r for r in rows if r["contender"] == contender]
        if not mine:
            continue

        def rate(keep) -> str:
            sel = [r["top1"] for r in mine if keep(r)]
            return f"{sum(sel) / len(sel):.2f} ({len(sel)})" if sel else "-"
        cells = [rate(lambda r, s=s: r["setting"] == s) for s in settings]
        lines.append("| " + " | ".join([contender, *cells, rate(lambda r: True),
                                        rate(lambda r: r["heldout"])]) + " |")
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--n", type=int, default=30, help="scenarios per setting")
    p.add_argument("--contenders", default=",".join(CONTENDERS),
                   help=f"comma list of {', '.join(CONTENDERS)}")
    args = p.parse_args(argv)
    journal = HERE / "accuracy.jsonl"
    for contender in args.contenders.split(","):
        if contender not in CONTENDERS:
            print(f"accuracy.py: error: unknown contender {contender!r}", file=sys.stderr)
            return 2
        measure(contender, args.n, journal)
    text = ("Top-1 accuracy (fraction of scenarios whose highest-scored label is acceptable; "
            "scenario count in brackets) on the first validation scenarios of each setting "
            "(sampler seed 2), step 0. Made by `python docs/results/accuracy.py`.\n\n"
            + table(rows(journal)) + "\n")
    (HERE / "accuracy.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
