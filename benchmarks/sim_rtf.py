"""Real-time factor of each idle station over 5 s of simulated time, without and with cameras.

``<station>`` is simulated / wall-clock seconds (``_cam``: cameras rendering at 4 fps); ``<station>_cpu`` is simulated / CPU seconds
of this process (the speed on an otherwise idle core: other jobs on a shared machine move
the wall-clock figure, not this one). Baseline in the same run: each station without its
objects (arms, fixtures, controllers, suction only); ``contact_cost`` and ``camera_cost``
are median CPU-time ratios. Prints one line: ``sim_rtf: bimanual=... bimanual_cpu=...
bimanual_cam=... bimanual_empty=... ... contact_cost=...x camera_cost=...x``.
"""
from __future__ import annotations

import argparse
import statistics

from station.builder import build_station
from station.scenario import default_scenario
from station.simulate import idle_diagram, simulate

STATIONS = ("bimanual", "tabletop", "kitchen")


def run(name: str, *, cameras: bool, objects: bool, duration: float):
    scenario = default_scenario(name)
    # With cameras: sampled at 4 fps, as a recording or a periodic perception loop would.
    updates = {"cameras": [c.model_copy(update={"fps": 4.0}) for c in scenario.camera_configs()]
               if cameras else []}
    if not objects:
        updates["objects"] = []
    station = build_station(scenario.model_copy(update=updates))
    diagram = idle_diagram(station)
    simulate(station, diagram, 0.05)  # warm-up (first contact, first render)
    return simulate(station, diagram, duration)[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--duration", type=float, default=5.0, help="simulated seconds per run")
    args = parser.parse_args()
    out, cpu = {}, {}
    for name in STATIONS:
        for suffix, cameras, objects in (("", False, True), ("_cam", True, True),
                                         ("_empty", False, False)):
            r = run(name, cameras=cameras, objects=objects, duration=args.duration)
            out[name + suffix], cpu[name + suffix] = r.realtime_factor, r.cpu_realtime_factor
            if not suffix:
                out[f"{name}_cpu"] = r.cpu_realtime_factor
    contact = statistics.median(cpu[f"{n}_empty"] / cpu[n] for n in STATIONS)
    camera = statistics.median(cpu[n] / cpu[f"{n}_cam"] for n in STATIONS)
    fields = " ".join(f"{k}={v:.2f}" for k, v in out.items())
    print(f"sim_rtf: {fields} contact_cost={contact:.2f}x camera_cost={camera:.2f}x")


if __name__ == "__main__":
    main()
