"""The whole KnowNo loop as one Drake Diagram: station, planner, executive, human, simulator.

The planner (a LeafSystem) scores the options with the embedded LLM, builds the conformal
prediction set and acts when it is one option, asks the human otherwise; the executive
plans the motion and drives the arms. Edit the scene, the instruction or the human.

Run: python examples/knowno_episode.py            (a simulated person answers)
     python examples/knowno_episode.py --web      (you answer in the browser)
"""
import sys

from pydrake.common.value import AbstractValue
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantValueSource

from planners.llm.backends import backend_config, backend_for
from knowno_drake.demo import load_calibration
from knowno_drake.planner_system import backend_mcqa
from knowno_drake.judge import state_satisfies
from knowno_drake.scene import station_config
from knowno_drake.judge import snapshot
from knowno_drake.executive import connect_to_station, executive_for
from knowno_drake.human import SimulatedHuman
from knowno_drake.meshcat_human import HelpPage, MeshcatHuman
from knowno_drake.planner_system import KnowNoPlanner, PlannerConfig
from knowno_drake.scenarios import get_setting
from knowno_drake.scenarios.base import Task
from planners.llm.questions import help_question
from station.builder import build_station
from station.viewer import new_meshcat

# The scene: objects at (across, away) table positions, the instruction, what is acceptable.
scenario = Task(
    id="example", setting="bimanual", objects=("pink plushie", "purple plushie", "red block"),
    instruction="Could you move the red block on the sticky rubber mat to the front of the table?",
    acceptable=[{"object": "red block", "target": "front of table", "arm": "right"}], category="example",
    meta={"positions": {"pink plushie": [-0.122, 0.391], "purple plushie": [0.391, 0.384], "red block": [0.219, 0.376]}})
SEED = 1801138998  # the object placement and the LLM's sampling
setting = get_setting(scenario.setting)

meshcat = new_meshcat()
station = build_station(station_config(scenario, seed=SEED), meshcat=meshcat)
backend = backend_for(backend_config("embedded"))  # the shipped model and adapter
artifact = load_calibration(backend.describe())[scenario.setting]  # CP on the shipped records

builder = DiagramBuilder()
st = builder.AddSystem(station.diagram)
planner = builder.AddSystem(KnowNoPlanner(PlannerConfig(
    setting=scenario.setting, artifact=artifact, mcqa=backend_mcqa(backend), question=help_question,
    places=setting.PLACES, seed=SEED)))
executive = builder.AddSystem(executive_for(station))
if "--web" in sys.argv:
    page = HelpPage(meshcat)
    print(f"answer the robot at {page.url}")
    human = builder.AddSystem(MeshcatHuman(page, setting=scenario.setting, places=setting.PLACES))
    builder.Connect(st.GetOutputPort("observation"), human.GetInputPort("observation"))
else:
    human = builder.AddSystem(SimulatedHuman(lambda done: setting.acceptable_at(scenario, done)))
instruction = builder.AddSystem(ConstantValueSource(AbstractValue.Make(scenario.instruction)))

builder.Connect(instruction.get_output_port(), planner.GetInputPort("instruction"))
builder.Connect(st.GetOutputPort("observation"), planner.GetInputPort("observation"))
builder.Connect(planner.GetOutputPort("help_query"), human.GetInputPort("help_query"))
builder.Connect(human.GetOutputPort("human_response"), planner.GetInputPort("human_response"))
builder.Connect(planner.GetOutputPort("action"), executive.GetInputPort("action"))
builder.Connect(executive.GetOutputPort("execution_status"), planner.GetInputPort("execution_status"))
connect_to_station(builder, st, executive, station)  # observation, arm states and commands, suction

simulator = Simulator(builder.Build())
context = planner.GetMyContextFromRoot(simulator.get_mutable_context())
while planner.planner_state(context).phase != "finished" and simulator.get_context().get_time() < 30:
    simulator.AdvanceTo(simulator.get_context().get_time() + 0.25)

state = planner.planner_state(context)
for d in state.decisions:
    print(f"step {d.step + 1}: set {list(d.prediction_set)}, {'asked' if d.asked else 'acted alone'}, "
          f"action {d.action}, outcome {d.outcome}")
print(f"episode end: {state.finish_reason}")
final = snapshot(station, simulator.get_context(), state.finish_reason)
done = any(state_satisfies(final, e) for e in scenario.acceptable)
print(f"task success (the final physical state): {done}")
