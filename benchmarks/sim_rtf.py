"""Real-time factor of each idle station over 5 s of simulated time, without and with cameras.

Baseline in the same run: each station without its objects (arms, fixtures, controllers,
suction only), so the ratio shows what object contact costs; the camera ratio shows what
rendering costs. Prints one line: ``sim_rtf: bimanual=... tabletop=... kitchen=...
bimanual_cam=... ... bimanual_empty=... ... contact_cost=... camera_cost=...``.
"""
from __future__ import annotations

import argparse
import statistics

from station.builder import build_station
from station.scenario import default_scenario
from station.simulate import idle_diagram, simulate

STATIONS = ("bimanual", "tabletop", "kitchen")


def rtf(name: str, *, cameras: bool, objects: bool, duration: float) -> float:
    scenario = default_scenario(name)
    updates = {} if cameras else {"cameras": []}
    if not objects:
        updates["objects"] = []
    station = build_station(scenario.model_copy(update=updates))
    diagram = idle_diagram(station)
    simulate(station, diagram, 0.05)  # warm-up (first contact, first render)
    _, result = simulate(station, diagram, duration)
    return result.realtime_factor


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--duration", type=float, default=5.0, help="simulated seconds per run")
    args = parser.parse_args()
    out = {}
    for name in STATIONS:
        out[name] = rtf(name, cameras=False, objects=True, duration=args.duration)
        out[f"{name}_cam"] = rtf(name, cameras=True, objects=True, duration=args.duration)
        out[f"{name}_empty"] = rtf(name, cameras=False, objects=False, duration=args.duration)
    contact = statistics.median(out[f"{n}_empty"] / out[n] for n in STATIONS)
    camera = statistics.median(out[n] / out[f"{n}_cam"] for n in STATIONS)
    fields = " ".join(f"{k}={v:.2f}" for k, v in out.items())
    print(f"sim_rtf: {fields} contact_cost={contact:.2f}x camera_cost={camera:.2f}x")


if __name__ == "__main__":
    main()
