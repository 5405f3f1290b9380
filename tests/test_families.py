"""Instruction families outside the samplers' templates: valid scenes, disjoint splits,
and training decisions that never see a held-out family or combination."""
from __future__ import annotations

from collections import Counter

import pytest

from knowno_drake.finetune.scene_examples import (make_scene_decisions, random_person,
                                                  scene_tasks)
from knowno_drake.scenarios import SETTINGS, sample, sorting
from knowno_drake.scenarios.base import check_entry
from knowno_drake.scenarios.families import FAMILIES, SPLITS, is_combo, sample_families
from knowno_drake.scenarios.seeds import SEEDS
from knowno_drake.scene_facts import task_facts
from planners.llm.scene import feasible_actions

TRAIN = SEEDS["train"].start


@pytest.mark.parametrize("setting", list(FAMILIES))
@pytest.mark.parametrize("split", SPLITS)
def test_family_scenes_are_valid_and_solvable_in_the_grammar(setting, split):
    module = SETTINGS[setting]
    tasks = sample_families(setting, 120, TRAIN, split)
    families = {f.key: f for f in FAMILIES[setting]}
    for t in tasks:
        family = families[t.meta["family"]]
        assert family.heldout == (split == "heldout")
        if split != "heldout":
            assert is_combo(family, t.acceptable) == (split == "combo")
        acceptable = module.acceptable_at(t, ())
        for entry in acceptable:
            check_entry(entry, vocabulary=module.OBJECTS, places=module.PLACES,
                        objects=t.objects, where={})
        assert len(set(t.objects)) == len(t.objects) == len(sample(setting, 1, TRAIN)[0].objects)
        feasible = feasible_actions(setting, t.objects, module.PLACES, [], task_facts(t))
        assert all(any(a.matches(e) for a in feasible) for e in acceptable), t.id


def test_families_are_written_outside_the_samplers_templates():
    for setting, families in FAMILIES.items():
        sampled = {s.instruction for s in sample(setting, 2000, TRAIN)}
        ours = {t.instruction for split in SPLITS
                for t in sample_families(setting, 200, TRAIN, split)}
        assert not ours & sampled, setting
        assert any(f.heldout for f in families), setting


def test_training_decisions_skip_held_out_families_and_combinations():
    families = {f.key: f for fs in FAMILIES.values() for f in fs}
    for setting in ("kitchen", "bimanual", "tabletop"):
        tasks = scene_tasks(setting, 80, TRAIN)
        from_families = [t for t in tasks if "family" in t.meta]
        assert len(from_families) == 40
        for t in from_families:
            assert not families[t.meta["family"]].heldout
            assert not is_combo(families[t.meta["family"]], t.acceptable)
    decisions = make_scene_decisions(list(SETTINGS), 20, TRAIN)
    assert Counter(d.setting for d in decisions) == {s: 20 for s in SETTINGS}
    assert all(any(d.targets) for d in decisions if d.setting != "tabletop")


def test_a_random_person_keeps_the_revealed_preferences_only():
    import numpy as np

    rng = np.random.default_rng(0)
    people = [random_person(rng) for _ in range(200)]
    hidden = [o for o in sorting.OBJECTS
              if o not in sorting.REVEALED_LIKES + sorting.REVEALED_DISLIKES]
    for p in people:
        assert all(p[o] == "blue plate" for o in sorting.REVEALED_LIKES)
        assert all(p[o] == "green plate" for o in sorting.REVEALED_DISLIKES)
    for o in hidden:  # the sampler's hidden table does not decide the unrevealed items
        agree = sum(p[o] == sorting.plate(o) for p in people) / len(people)
        assert 0.35 < agree < 0.65, o


def _report_module():
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "docs" / "results" / "generalization.py"
    spec = importlib.util.spec_from_file_location("generalization", path)
    report = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(report)
    return report


def test_the_generalisation_report_draws_decision_points_of_every_split():
    """docs/results/generalization.py's scenes and decision points (no LLM): each split of
    each setting gives scenes, and a decision point's history is acceptable steps."""
    import numpy as np

    report = _report_module()
    for setting in SETTINGS:
        for split in report.SPLITS:
            tasks = report.tasks(setting, split, 2)
            assert split == "held-out combinations" and setting == "sorting" or tasks
            for t in tasks:
                history, acceptable = report.decision_point(t, np.random.default_rng(1))
                assert acceptable or history, t.id


def test_the_deployed_calibration_is_the_planners_own_records():
    """The report's deployed CP fits the planner's shipped calibration records, none for rows
    of another adapter (an A/B's), and refuses rows of two scorers at once."""
    from calibration.conformal import ConformalCalibrator
    from calibration.errors import InputError
    from calibration.records import load_records
    from knowno_drake.demo import calibration_records

    report = _report_module()
    rows = [r for r in report.rows(report.JOURNAL)
            if r["planner"] == "shipped" and r["setting"] == "kitchen"]
    fitted = ConformalCalibrator(report.EPSILON, report.DELTA).fit(
        load_records(calibration_records("kitchen")))
    assert report.deployed_qhat("shipped", rows) == fitted.qhat
    other = [{**r, "provenance": {**r["provenance"], "adapter": "0" * 64}} for r in rows]
    assert report.deployed_qhat("shipped", other) is None
    with pytest.raises(InputError, match="differs"):
        report.deployed_qhat("shipped", rows[:3] + other[:1])
    assert report.deployed_qhat("scene+T (T=0.5)", rows) is None
