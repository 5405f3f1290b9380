"""What the station examples share: their command line and the Meshcat run."""
from __future__ import annotations

import argparse
from pathlib import Path

from station.builder import Station, build_station
from station.scenario import default_station_config, load_station_config
from station.simulate import simulate
from station.viewer import new_meshcat
from knowno_drake.commands.args import add_renamed


def parse_args(station: str, doc: str, duration: float = 3.0) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=doc,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    add_renamed(parser, "--station-config", "--scenario", metavar="FILE", nargs="+",
                help="station config YAML, then overlays (default: the station's "
                f"default config over station/scenarios/{station}.yaml)")
    parser.add_argument("--duration", type=float, default=duration, metavar="T",
                        help=f"simulated seconds (default {duration:g})")
    parser.add_argument("--html", default=f"out/{station}.html", metavar="OUT",
                        help=f"where to write the Meshcat recording (default out/{station}.html)")
    return parser.parse_args()


def build(station: str, args: argparse.Namespace, **updates) -> Station:
    """The station of ``args.station_config`` (or the default config, with ``updates``) shown in
    a new Meshcat, whose URL is printed."""
    config = load_station_config(*args.station_config) if args.station_config else \
        default_station_config(station).model_copy(update=updates)
    meshcat = new_meshcat()
    print(f"meshcat: {meshcat.web_url()}")
    return build_station(config, meshcat=meshcat)


def run(station: Station, diagram, args: argparse.Namespace):
    """Simulate ``diagram`` for ``args.duration`` s recording to ``args.html``."""
    Path(args.html).parent.mkdir(parents=True, exist_ok=True)
    simulator, result = simulate(station, diagram, args.duration, html=args.html)
    print(f"realtime_factor={result.realtime_factor:.2f}; recording in {args.html}")
    return simulator
