"""``knowno sim``: simulate an idle station, write its Meshcat recording, print the speed."""
from __future__ import annotations

from calibration.atomic import check_output, read_text, reading
from calibration.errors import InputError
from knowno_drake.commands import args as argtypes
from knowno_drake.progress import progress_bar


def register(sub) -> None:
    p = sub.add_parser(
        "sim", help="simulate an idle station and record it as HTML",
        description="Build a station (Drake Diagram) from its default scenario or a scenario "
        "YAML file, simulate it idle (arms holding home, suction off) and write a "
        "self-contained Meshcat HTML recording. Prints realtime_factor=SIM_TIME/WALL_TIME.")
    p.add_argument("--station", choices=["bimanual", "tabletop", "kitchen"], required=True,
                   help="which station to build")
    argtypes.add_renamed(p, "--station-config", "--scenario", metavar="FILE",
                         help="station config YAML (its 'station' must match --station); "
                         "default: the station's default config")
    p.add_argument("--duration", type=argtypes.duration, default=2.0, metavar="T",
                   help=f"simulated seconds (default 2, at most {argtypes.DURATION_MAX_S:g})")
    p.add_argument("--html", metavar="OUT", required=True,
                   help="where to write the self-contained HTML recording")
    p.add_argument("--meshcat", action="store_true",
                   help="also show the run live in Meshcat (prints its URL; runs at real time)")
    argtypes.add_meshcat_host(p)
    p.add_argument("--no-cameras", action="store_true",
                   help="drop the scenario's cameras (faster)")
    p.set_defaults(run=run)


def run(args) -> int:
    check_output(args.html, option="--html", inputs={"station config": args.station_config})
    if args.station_config:
        read_text(args.station_config, "station config")  # readable UTF-8 text, or an error naming it

    from station.builder import build_station
    from station.scenario import default_station_config, load_station_config
    from station.simulate import chunk_ends, idle_diagram, simulate
    from station.viewer import new_meshcat

    if args.station_config:
        with reading(args.station_config, "station config"):
            scenario = load_station_config(args.station_config)
    else:
        scenario = default_station_config(args.station)
    if scenario.station != args.station:
        raise InputError(f"scenario is for station {scenario.station!r}, not {args.station!r}",
                         path=args.station_config, field="station")
    updates = {"cameras": []} if args.no_cameras else {}
    if args.meshcat:
        updates["simulator"] = scenario.simulator.model_copy(update={"target_realtime_rate": 1.0})
    scenario = scenario.model_copy(update=updates)
    meshcat = new_meshcat(args.meshcat_host)
    if args.meshcat:
        print(f"meshcat: {meshcat.web_url()}")
    station = build_station(scenario, meshcat=meshcat)
    with progress_bar(f"sim {args.station}", len(chunk_ends(args.duration, 0.1))) as advance:
        _, result = simulate(station, idle_diagram(station), args.duration, html=args.html,
                             on_chunk=advance)
    print(f"wrote {args.html}")
    print(f"realtime_factor={result.realtime_factor:.2f}")
    return 0
