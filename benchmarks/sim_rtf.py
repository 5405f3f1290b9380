"""Real-time factor of each idle station, without and with on-demand perception, and what
the plant's time step costs.

Per station, the same default config (objects at the seeded places, arms holding home) is
simulated for ``--duration`` s: ``<station>`` without cameras (the oracle observes),
``<station>_perception`` with the station's cameras and the perception observation read
once at t = 0 and then every ``DECISION_S`` s of simulated time, as the planner reads it
once per decision (the cameras render only then). Figures are simulated / wall-clock
seconds; ``_cpu`` is simulated / CPU seconds of this process and ``_wall_over_cpu`` their
ratio (below 1 when other jobs share the machine); ``perception_cost`` is the CPU ratio of
the two runs, of which ``idle_cameras_cost`` (cameras built in but never read: SceneGraph
moves the render engine's copies of the geometry at every pose update) is the part that
is not rendering or segmenting. ``time_step_cost``: the CPU factor of each station without
perception at plant time steps 0.005 s and 0.006 s, beside the YAMLs' 0.004 s. Prints two
lines: ``sim_rtf: tabletop=... tabletop_cpu=... tabletop_wall_over_cpu=...
tabletop_perception=... tabletop_perception_cpu=... tabletop_perception_cost=...x
tabletop_idle_cameras_cost=...x ...`` and ``time_step_cost: ...``.
"""
from __future__ import annotations

import argparse

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import DiagramBuilder, LeafSystem

from planners.actions import Observation
from station.builder import build_station
from station.scenario import default_station_config
from station.simulate import SimResult, idle_diagram, simulate

STATIONS = ("tabletop", "bimanual", "kitchen")
DECISION_S = 5.0  # simulated seconds between decisions: about one episode step's motion
TIME_STEPS = (0.005, 0.006)


class _Decisions(LeafSystem):
    """Reads ``observation`` at t = 0 and every ``DECISION_S`` s, as the planner does."""

    def __init__(self):
        super().__init__()
        self._port = self.DeclareAbstractInputPort("observation", AbstractValue.Make(Observation(())))
        self.DeclarePeriodicPublishEvent(DECISION_S, 0.0, self._decide)

    def _decide(self, context) -> None:
        self._port.Eval(context)


def run(name: str, *, perception: bool, duration: float, time_step: float | None = None,
        read: bool = True) -> SimResult:
    """One timed run; ``read`` False keeps the cameras but never reads them."""
    updates = {"observation": "perception"} if perception else {"cameras": []}
    if time_step is not None:
        updates["drake"] = {"plant_config": {"time_step": time_step}}
    config = default_station_config(name).model_copy(update=updates)
    station = build_station(config)
    builder = DiagramBuilder()
    idle = builder.AddSystem(idle_diagram(station))
    if perception and read:
        decisions = builder.AddSystem(_Decisions())
        builder.Connect(idle.GetOutputPort("observation"), decisions.get_input_port())
    diagram = builder.Build()
    simulate(station, diagram, 0.05)  # warm-up: first contact, first render
    return simulate(station, diagram, duration)[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=10.0, help="simulated seconds per run")
    args = parser.parse_args()
    out, steps = {}, {}
    for name in STATIONS:
        plain = run(name, perception=False, duration=args.duration)
        seen = run(name, perception=True, duration=args.duration)
        for key, r in ((name, plain), (f"{name}_perception", seen)):
            out[key] = f"{r.realtime_factor:.2f}"
            out[f"{key}_cpu"] = f"{r.cpu_realtime_factor:.2f}"
            out[f"{key}_wall_over_cpu"] = f"{r.realtime_factor / r.cpu_realtime_factor:.2f}"
        idle = run(name, perception=True, duration=args.duration, read=False)
        out[f"{name}_perception_cost"] = f"{plain.cpu_realtime_factor / seen.cpu_realtime_factor:.2f}x"
        out[f"{name}_idle_cameras_cost"] = f"{plain.cpu_realtime_factor / idle.cpu_realtime_factor:.2f}x"
        steps[f"{name}_dt0.004_cpu"] = f"{plain.cpu_realtime_factor:.2f}"
        for dt in TIME_STEPS:
            r = run(name, perception=False, duration=args.duration, time_step=dt)
            steps[f"{name}_dt{dt:g}_cpu"] = f"{r.cpu_realtime_factor:.2f}"
    print("sim_rtf: " + " ".join(f"{k}={v}" for k, v in out.items()))
    print("time_step_cost: " + " ".join(f"{k}={v}" for k, v in steps.items()))


if __name__ == "__main__":
    main()
