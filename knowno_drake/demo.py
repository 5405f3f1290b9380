"""``knowno demo``: a few KnowNo episodes through the stations' physics, with a report.

The demo calibrates at 1-epsilon = 0.85, delta = 0.01 on the shipped calibration records
(``data/records/S-cal.jsonl``, 400 scenarios each, collected with the default planner) and
refuses records whose provenance (model, adapter, prompts, options mode, formulation)
differs from the planner it runs. Its episodes are the first scenarios of each setting's
sampler at the demo seed (``scenarios.seeds``), not picked by hand.
"""
from __future__ import annotations

import functools
from contextlib import contextmanager
from pathlib import Path
from typing import Callable, Iterator

from calibration.conformal import CalibrationArtifact, ConformalCalibrator
from calibration.errors import InputError
from calibration.provenance import SCORER, check_same, common_provenance
from calibration.records import load_records
from knowno_drake.scenarios.seeds import scenario_seed
from knowno_drake.episode import EpisodeResult, run_episode
from knowno_drake.planner_system import backend_mcqa
from knowno_drake.human import ConsoleHuman, HumanSystem
from knowno_drake.report import write_reports
from knowno_drake.scenarios import get_setting, sample
from knowno_drake.scenarios.base import Task
from knowno_drake.scenarios.seeds import SEEDS
from knowno_drake.scene import observation_facts
from planners.llm.mcqa import provenance
from planners.llm.scene import SCENE

RECORDS_DIR = Path(__file__).resolve().parent.parent / "data" / "records"
SETTINGS = ("tabletop", "bimanual", "kitchen")
EPSILON, DELTA = 0.15, 0.01
EPISODES_PER_SETTING = 2
DEMO_SEED = SEEDS["demo"].start
INTERACTIVE = ("web", "console", "simulated")  # who answers the robot's questions
FORMULATIONS = ("options", SCENE)  # the planners that have shipped calibration records
HumanFactory = Callable[[Task], HumanSystem]


def demo_scenarios(per_setting: int = EPISODES_PER_SETTING) -> list[tuple[Task, int]]:
    """The first ``per_setting`` scenarios of each setting at the demo seed, each with the
    per-scenario seed ``knowno collect`` would give it (it also seeds MCQA)."""
    return [(s, scenario_seed(DEMO_SEED, s.id))
            for setting in SETTINGS for s in sample(setting, per_setting, DEMO_SEED)]


def calibration_records(setting: str, directory: Path = RECORDS_DIR,
                        formulation: str = "options") -> Path:
    """The shipped calibration records of ``setting`` scored with ``formulation``."""
    return directory / (f"{setting}-cal.jsonl" if formulation == "options"
                        else f"{setting}-cal-{formulation}.jsonl")


def load_calibration(backend_description: dict, *, directory: Path = RECORDS_DIR,
                     epsilon: float = EPSILON, delta: float | None = DELTA,
                     formulation: str = "options") -> dict[str, CalibrationArtifact]:
    """Per demo setting, CP fitted on its shipped records, after checking that they were
    scored by the planner described (``backend.describe()``) with ``formulation``."""
    artifacts = {}
    for setting in SETTINGS:
        path = calibration_records(setting, directory, formulation)
        if not path.exists():
            raise InputError(f"no calibration records of this planner; collect them with `knowno "
                             f"collect --setting {setting} --formulation {formulation} --n 400 "
                             f"--seed 0 --baselines none --out {path}`", path=str(path))
        records = load_records(path)
        recorded = common_provenance(records, path) or {}
        check_same(recorded, provenance(backend_description, setting, "grounded", formulation),
                   expected_from=str(path), got_from="the planner in use",
                   keys=SCORER)
        artifacts[setting] = ConformalCalibrator(epsilon, delta).fit(records)
    return artifacts


@contextmanager
def asking(kind: str, meshcat) -> Iterator[HumanFactory | None]:
    """Who answers (one of INTERACTIVE): a factory of the human system for each scenario,
    None for the simulated person of appendix A4. ``web`` serves the help page beside
    ``meshcat`` (and prints where) for as long as the block runs."""
    def places(s):
        return tuple(s.places or get_setting(s.setting).PLACES)
    if kind == "console":
        yield lambda s: ConsoleHuman(setting=s.setting, places=places(s))
    elif kind == "web":
        from knowno_drake.meshcat_human import HelpPage, MeshcatHuman

        with HelpPage(meshcat) as page:
            print(f"the robot asks for help at {page.url} (live scene: {meshcat.web_url()})", flush=True)
            yield lambda s: MeshcatHuman(page, setting=s.setting, places=places(s))
    else:
        yield None


def recording_name(i: int, scenario: Task) -> str:
    """The file of the ``i``-th episode's Meshcat recording in run_demo's directory."""
    return f"episode-{i}-{scenario.id}.html"


def run_demo(out: Path, *, backend, artifacts: dict[str, CalibrationArtifact], question: Callable,
             meshcat, human_factory: HumanFactory | None = None, scenarios: list[tuple[Task, int]],
             progress: Callable = lambda n=1: None, title: str | None = None,
             formulation: str = "options") -> list[EpisodeResult]:
    """Run each (scenario, seed), record it as Meshcat HTML in ``out``, write ``out/report.md``
    and ``out/report.html``. The planner scores with ``formulation`` (the scene formulation
    reads its facts from the station's observation)."""
    mcqa, results = backend_mcqa(backend, formulation), []
    for i, (s, seed) in enumerate(scenarios, 1):
        facts = functools.partial(observation_facts, s.setting) if formulation == SCENE else None
        results.append(run_episode(s, artifact=artifacts[s.setting], mcqa=mcqa, question=question,
                                   human=human_factory(s) if human_factory else None, meshcat=meshcat,
                                   recording=out / recording_name(i, s), seed=seed, facts=facts))
        progress()
    write_reports(out, title or f"Episodes: the first scenarios of each setting at sampler seed {DEMO_SEED}.",
                  results, artifacts)
    return results
