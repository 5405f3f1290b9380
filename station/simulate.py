"""Run a station: an idle wrapper (arms hold home, suction off), timed simulation, and the
Meshcat HTML recording."""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from calibration.atomic import atomic_write
from station.builder import Station


def idle_diagram(station: Station) -> Diagram:
    """``station.diagram`` with every arm commanded to its home pose and suction off; its
    ``observation`` exported."""
    builder = DiagramBuilder()
    inner = builder.AddSystem(station.diagram)
    for r in station.robots:
        src = builder.AddSystem(ConstantVectorSource(np.array(r.home, dtype=float)))
        builder.Connect(src.get_output_port(), inner.GetInputPort(f"{r.name}.position"))
    for g in station.grippers.values():
        src = builder.AddSystem(ConstantVectorSource(np.zeros(1)))
        builder.Connect(src.get_output_port(), inner.GetInputPort(f"{g}.command"))
    builder.ExportOutput(inner.GetOutputPort("observation"), "observation")
    return builder.Build()


def chunk_ends(duration: float, chunk: float) -> list[float]:
    """Times at which a run of ``duration`` s split into ``chunk`` s pieces pauses."""
    n = max(1, int(np.ceil(duration / chunk - 1e-9)))
    return [min(duration, (k + 1) * chunk) for k in range(n)]


@dataclass(frozen=True)
class SimResult:
    """Simulated seconds and the wall-clock and CPU (this process) seconds they took."""

    sim_time: float
    wall_time: float
    cpu_time: float

    @property
    def realtime_factor(self) -> float:
        return self.sim_time / max(self.wall_time, 1e-9)

    @property
    def cpu_realtime_factor(self) -> float:
        """Simulated per CPU second: the speed on an otherwise idle core."""
        return self.sim_time / max(self.cpu_time, 1e-9)


def make_simulator(station: Station, diagram: Diagram) -> Simulator:
    """A Simulator of ``diagram`` (containing ``station``) with the station's Drake
    ``simulator_config`` (its YAML: the integrator); every simulation of a station uses it."""
    simulator = Simulator(diagram)
    ApplySimulatorConfig(station.hardware_scenario.simulator_config, simulator)
    return simulator


def simulate(station: Station, diagram: Diagram, duration: float, *, html: str | None = None,
             on_chunk: Callable[[], None] | None = None,
             chunk: float = 0.1) -> tuple[Simulator, SimResult]:
    """Simulate ``diagram`` (containing ``station``) for ``duration`` s; with ``html``, record
    the run on the station's Meshcat and write the self-contained page there. ``on_chunk``
    is called after every ``chunk`` s of simulated time (progress bars)."""
    simulator = make_simulator(station, diagram)
    if station.config.simulator.target_realtime_rate:
        simulator.set_target_realtime_rate(station.config.simulator.target_realtime_rate)
    recording = html is not None and station.visualizer is not None
    if html is not None and not recording:
        raise ValueError("an HTML recording needs a station built with meshcat=")
    if recording:
        station.visualizer.StartRecording(False)
    simulator.Initialize()
    start, cpu = time.perf_counter(), time.process_time()
    t0 = simulator.get_context().get_time()
    for t in chunk_ends(duration, chunk):
        simulator.AdvanceTo(t0 + t)
        if on_chunk is not None:
            on_chunk()
    result = SimResult(duration, time.perf_counter() - start, time.process_time() - cpu)
    if recording:
        station.visualizer.StopRecording()
        station.visualizer.PublishRecording()
        with atomic_write(html) as f:
            f.write(station.meshcat.StaticHtml())
    return simulator, result
