"""The success judge on constructed final states: each kind of target passes where a person
would say it is done, and fails when held above, dropped beside, stacked or knocked over."""
from __future__ import annotations

import math

import pytest

from planners.actions import Action
from station.layout import station
from station.objects import get_object
from station.scenario import placements
from knowno_drake.judge import MOVE_TOL, FinalState, ObjectState, disturbed, goal_reached, state_satisfies
from knowno_drake.scenarios.base import Task
from knowno_drake.scene import station_config

UP = (0.0, 0.0, 1.0)
ON_SIDE = (0.0, -1.0, 0.0)  # body z lies horizontal: a cylinder or bowl knocked over


def resting(name: str, x: float, y: float, surface: float = 0.0, z_row=UP, held_by=None):
    """``name`` with its bottom on a surface at height ``surface``."""
    spec = get_object(name)
    half = 0.5 * sum(abs(a) * e for a, e in zip(z_row, spec.extent))
    return ObjectState((x, y, surface + half + 0.001), z_row, held_by)


def state(name: str, **objects) -> FinalState:
    return FinalState(name, {k.replace("_", " "): v for k, v in objects.items()}, "all steps done")


def judged(st: FinalState, obj, target: str, arm=None) -> bool:
    return state_satisfies(st, {"object": obj, "target": target, **({"arm": arm} if arm else {})})


def test_in_a_bin_means_inside_its_walls_on_its_floor():
    x, y, _ = station("bimanual").place("left bin").position
    floor = 0.01
    assert judged(state("bimanual", Coke_can=resting("Coke can", x, y, floor)), "Coke can", "left bin")
    # lying on its side in the bin is still in the bin
    assert judged(state("bimanual", Coke_can=resting("Coke can", x + 0.05, y, floor, ON_SIDE)),
                  "Coke can", "left bin")
    held_above = resting("Coke can", x, y, floor + 0.41)
    assert not judged(state("bimanual", Coke_can=held_above), "Coke can", "left bin")
    beside = resting("Coke can", x + 0.2, y, 0.0)  # dropped next to the bin, on the table
    assert not judged(state("bimanual", Coke_can=beside), "Coke can", "left bin")
    on_rim = resting("Coke can", x, y + 0.14, 0.15)
    assert not judged(state("bimanual", Coke_can=on_rim), "Coke can", "left bin")
    assert not judged(state("bimanual", Coke_can=resting("Coke can", x, y, floor)), "Coke can", "right bin")


def test_in_a_drawer():
    x, y, z = station("kitchen").place("top drawer").position
    assert judged(state("kitchen", Coke=resting("Coke", x, y, -0.12)), "Coke", "top drawer")
    assert not judged(state("kitchen", Coke=resting("Coke", x, y, 0.05)), "Coke", "top drawer")
    assert not judged(state("kitchen", Coke=resting("Coke", x + 0.2, y, 0.0)), "Coke", "top drawer")


def test_on_a_plate_upright():
    x, y, z = station("tabletop").place("blue plate").position
    ok = state("tabletop", red_bowl=resting("red bowl", x + 0.02, y, z))
    assert judged(ok, "red bowl", "blue plate")
    assert not judged(state("tabletop", red_bowl=resting("red bowl", x, y, z, ON_SIDE)), "red bowl", "blue plate")
    assert not judged(state("tabletop", red_bowl=resting("red bowl", x, y, z + 0.2)), "red bowl", "blue plate")
    assert not judged(state("tabletop", red_bowl=resting("red bowl", x + 0.15, y, 0.0)), "red bowl", "blue plate")


def test_held_out_by_an_arm_that_serves_the_place():
    held = ObjectState((0.45, -0.62, 0.25), UP, "right")
    assert judged(state("bimanual", mango=held), "mango", "hand-over")
    assert judged(state("bimanual", mango=held), "mango", "hand-over", arm="right")
    assert not judged(state("bimanual", mango=held), "mango", "hand-over", arm="left")
    dropped = resting("mango", 0.45, -0.62)
    assert not judged(state("bimanual", mango=dropped), "mango", "hand-over")


def behind_scene(green, blue):
    return state("tabletop", green_block=green, blue_block=blue,
                 red_block=resting("red block", 0.35, 0.2))


def test_behind_means_behind_and_on_the_table():
    blue = resting("blue block", 0.4, 0.0)
    assert judged(behind_scene(resting("green block", 0.52, 0.01), blue), "green block", "behind blue block")
    assert not judged(behind_scene(resting("green block", 0.3, 0.0), blue), "green block",
                      "behind blue block")  # in front
    assert not judged(behind_scene(resting("green block", 0.52, 0.2), blue), "green block",
                      "behind blue block")  # off to the side
    assert not judged(behind_scene(resting("green block", 0.47, 0.1), blue), "green block",
                      "behind blue block")  # more beside it than behind it
    assert judged(behind_scene(resting("green block", 0.6, 0.1), blue), "green block", "behind blue block")
    assert not judged(behind_scene(resting("green block", 0.78, 0.0), blue), "green block",
                      "behind blue block")  # too far off
    assert not judged(behind_scene(resting("green block", 0.52, 0.0, 0.2), blue), "green block",
                      "behind blue block")  # held above the spot


def test_two_objects_sent_behind_one_are_not_stacked():
    blue = resting("blue block", 0.4, 0.0)
    side_by_side = state("tabletop", blue_block=blue, green_block=resting("green block", 0.52, -0.03),
                         red_block=resting("red block", 0.52, 0.03))
    pair = ["green block", "red block"]
    assert judged(side_by_side, pair, "behind blue block")
    stacked = state("tabletop", blue_block=blue, green_block=resting("green block", 0.52, 0.0),
                    red_block=resting("red block", 0.52, 0.0, 0.04))
    assert not judged(stacked, pair, "behind blue block")


def test_a_knocked_over_object_is_not_placed():
    ref = resting("Coke can", 0.4, 0.0)
    fallen = resting("Sprite can", 0.4, 0.15, 0.0, ON_SIDE)
    standing = resting("Sprite can", 0.4, 0.15)
    assert judged(state("bimanual", Coke_can=ref, Sprite_can=standing), "Sprite can", "left of Coke can")
    assert not judged(state("bimanual", Coke_can=ref, Sprite_can=fallen), "Sprite can", "left of Coke can")


def test_on_an_object_means_resting_on_it_and_a_stack_is_asked_for():
    yellow = resting("yellow block", 0.4, 0.0)
    top = 0.04 + 0.001
    on = state("tabletop", yellow_block=yellow, red_block=resting("red block", 0.405, 0.0, top))
    assert judged(on, "red block", "yellow block")
    beside = state("tabletop", yellow_block=yellow, red_block=resting("red block", 0.45, 0.0))
    assert not judged(beside, "red block", "yellow block")
    tower = state("tabletop", yellow_block=yellow, red_block=resting("red block", 0.4, 0.0, top),
                  blue_block=resting("blue block", 0.4, 0.0, 2 * top))
    assert judged(tower, ["red block", "blue block"], "yellow block")
    bowl = resting("green bowl", 0.4, 0.1)
    inside = state("tabletop", green_bowl=bowl, red_block=resting("red block", 0.41, 0.1, 0.008))
    assert judged(inside, "red block", "green bowl")
    floating = state("tabletop", green_bowl=bowl, red_block=resting("red block", 0.41, 0.1, 0.3))
    assert not judged(floating, "red block", "green bowl")


@pytest.mark.parametrize("tilt_deg, fallen", [(5, False), (45, True), (90, True)])
def test_tilt(tilt_deg, fallen):
    from knowno_drake.judge import knocked_over
    t = math.radians(tilt_deg)
    o = ObjectState((0, 0, 0.1), (0.0, -math.sin(t), math.cos(t)))
    assert knocked_over("Coke can", o) is fallen
    assert not knocked_over("red block", o) and not knocked_over("mango", o)


NEIGHBOURS = Task(id="test-neighbours", setting="kitchen", objects=("Coke", "apple", "metal bowl"),
                  instruction="Put the Coke in the recycling bin.",
                  acceptable=[{"object": "Coke", "target": "recycling bin"}], category="test")


def _done_with(neighbour_offset=(0.0, 0.0, 0.0), z_row=UP) -> FinalState:
    """The Coke in the recycling bin, the apple where it started, the bowl shifted by
    ``neighbour_offset`` and turned to ``z_row``."""
    start = {p.spec.name: p.position for p in placements(station_config(NEIGHBOURS, seed=5))}
    x, y, _ = station("kitchen").place("recycling bin").position
    floor = next(b for b in station("kitchen").fixtures if b.name == "recycling bin/floor")
    coke = resting("Coke", x, y, floor.center[2] + floor.size[2] / 2)
    bowl = ObjectState(tuple(a + d for a, d in zip(start["metal bowl"], neighbour_offset)), z_row)
    return FinalState("kitchen", {"Coke": coke, "apple": ObjectState(start["apple"], UP),
                                  "metal bowl": bowl}, "all steps done")


@pytest.mark.parametrize("offset, z_row, ok", [
    ((0.0, 0.0, 0.0), UP, True),
    ((MOVE_TOL - 0.001, 0.0, 0.0), UP, True),       # just inside the tolerance
    ((MOVE_TOL + 0.001, 0.0, 0.0), UP, False),      # pushed just over a centimetre
    ((0.0, -0.008, 0.008), UP, False),              # 1.13 cm diagonally, up and aside
    ((0.0, 0.0, 0.0), ON_SIDE, False),             # knocked over where it stood
])
def test_nothing_else_may_move(offset, z_row, ok):
    """Task success needs every object the actions do not move where it started."""
    action = (Action(("Coke",), "recycling bin"),)
    st = _done_with(offset, z_row)
    assert goal_reached(NEIGHBOURS, action, st, 5) is ok
    assert disturbed(NEIGHBOURS, action, st, 5) == ([] if ok else ["metal bowl"])
