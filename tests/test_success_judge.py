"""The success judge on constructed final states: each kind of target passes where a person
would say it is done, and fails when held above, dropped beside, stacked or knocked over.
The boundary cases sit 1 mm (or 1 degree) either side of each tolerance the judge promises:
resting 1.5 cm, upright 20 degrees, on a place within 10 cm, inside a bin's 1 cm walls, and
the relation strip (4-35 cm along, across less than the along distance and 12 cm)."""
from __future__ import annotations

import math

import pytest

from planners.actions import Action
from conftest import judge
from station.layout import station
from station.objects import get_object
from station.scenario import placements
from knowno_drake.judge import FinalState, ObjectState, disturbed, goal_reached
from knowno_drake.scenarios.base import Task
from knowno_drake.scene import station_config

UP = (0.0, 0.0, 1.0)
ON_SIDE = (0.0, -1.0, 0.0)  # body z lies horizontal: a cylinder or bowl knocked over


def bottom_at(name: str, x: float, y: float, bottom: float, z_row=UP, held_by=None):
    """``name`` centred over (x, y) with its lowest point at height ``bottom``."""
    spec = get_object(name)
    half = 0.5 * sum(abs(a) * e for a, e in zip(z_row, spec.extent))
    return ObjectState((x, y, bottom + half), z_row, held_by)


def resting(name: str, x: float, y: float, surface: float = 0.0, z_row=UP, held_by=None):
    """``name`` with its bottom on a surface at height ``surface``."""
    return bottom_at(name, x, y, surface + 0.001, z_row, held_by)


def state(name: str, **objects) -> FinalState:
    return FinalState(name, {k.replace("_", " "): v for k, v in objects.items()}, "all steps done")


def judged(st: FinalState, obj, target: str, arm=None) -> bool:
    return judge.state_satisfies(st, {"object": obj, "target": target, **({"arm": arm} if arm else {})})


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


def tilted(deg: float) -> tuple[float, float, float]:
    """The z row of a body tilted ``deg`` degrees about the world x axis."""
    t = math.radians(deg)
    return (0.0, -math.sin(t), math.cos(t))


@pytest.mark.parametrize("tilt_deg, fallen", [(5, False), (19, False), (21, True), (45, True), (90, True)])
def test_tilt(tilt_deg, fallen):
    o = ObjectState((0, 0, 0.1), tilted(tilt_deg))
    assert judge.knocked_over("Coke can", o) is fallen
    assert not judge.knocked_over("red block", o) and not judge.knocked_over("mango", o)


# --- each tolerance, 1 mm (1 degree) inside and outside --------------------------------

BIN = station("bimanual").place("left bin").position  # floor top at z = 0.01, walls 0.15 out
FLOOR_TOP = 0.01


def in_left_bin(o: ObjectState) -> bool:
    return judged(state("bimanual", Coke_can=o), "Coke can", "left bin")


@pytest.mark.parametrize("height, inside", [(0.014, True), (0.016, False)])
def test_resting_on_a_bin_floor_is_within_15_mm(height, inside):
    x, y, _ = BIN
    assert in_left_bin(bottom_at("Coke can", x, y, FLOOR_TOP + height)) is inside


@pytest.mark.parametrize("offset, inside", [(0.139, True), (0.141, False)])
def test_inside_a_bin_means_inside_its_1_cm_walls(offset, inside):
    """The floor is 30 cm square with 1 cm walls: the inside ends 14 cm from its centre."""
    x, y, _ = BIN
    for dx, dy in ((offset, 0), (-offset, 0), (0, offset), (0, -offset)):
        assert in_left_bin(resting("Coke can", x + dx, y + dy, FLOOR_TOP)) is inside, (dx, dy)


def test_held_inside_the_bin_is_not_in_it():
    x, y, _ = BIN
    assert not in_left_bin(resting("Coke can", x, y, FLOOR_TOP, held_by="left"))  # not let go
    assert not in_left_bin(bottom_at("Coke can", x, y, FLOOR_TOP + 0.05, held_by="left"))
    assert in_left_bin(resting("Coke can", x, y, FLOOR_TOP))


PLATE = station("tabletop").place("blue plate").position


def on_plate(o: ObjectState) -> bool:
    return judged(state("tabletop", red_bowl=o), "red bowl", "blue plate")


@pytest.mark.parametrize("height, on", [(0.014, True), (-0.014, True), (0.016, False), (-0.016, False)])
def test_resting_on_a_plate_is_within_15_mm_of_it(height, on):
    x, y, z = PLATE
    assert on_plate(bottom_at("red bowl", x, y, z + height)) is on


@pytest.mark.parametrize("distance, on", [(0.099, True), (0.101, False)])
def test_on_a_plate_means_within_10_cm_of_its_centre(distance, on):
    x, y, z = PLATE
    for dx, dy in ((distance, 0), (0, -distance), (distance / math.sqrt(2), distance / math.sqrt(2))):
        assert on_plate(resting("red bowl", x + dx, y + dy, z)) is on, (dx, dy)


@pytest.mark.parametrize("tilt_deg, on", [(19, True), (21, False)])
def test_upright_on_a_plate_is_within_20_degrees(tilt_deg, on):
    x, y, z = PLATE
    assert on_plate(resting("red bowl", x, y, z, tilted(tilt_deg))) is on
    assert not on_plate(resting("red bowl", x, y, z, held_by=""))  # still in the suction cup


@pytest.mark.parametrize("tilt_deg, fallen", [(19, False), (21, True), (-21, True), (90, True)])
def test_a_rod_lies_down_when_its_axis_tilts_20_degrees_up(tilt_deg, fallen):
    t = math.radians(tilt_deg)
    banana = ObjectState((0.4, 0.0, 0.05), (math.sin(t), 0.0, math.cos(t)))
    assert judge.knocked_over("banana", banana) is fallen
    rolled = ObjectState((0.4, 0.0, 0.05), tilted(tilt_deg + 90))  # about its own axis: still lying
    assert not judge.knocked_over("banana", rolled)


def relation(target: str, dx: float, dy: float, bottom: float = 0.001, z_row=UP) -> bool:
    """Green block at (dx, dy) from the blue block at (0.4, 0), bottom at ``bottom``."""
    blue = resting("blue block", 0.4, 0.0)
    green = bottom_at("green block", 0.4 + dx, dy, bottom, z_row)
    return judged(state("tabletop", blue_block=blue, green_block=green), "green block",
                  f"{target} blue block")


@pytest.mark.parametrize("along, across, holds", [
    (0.041, 0.0, True), (0.039, 0.0, False),      # 4 cm at least
    (0.349, 0.0, True), (0.351, 0.0, False),      # 35 cm at most
    (0.2, 0.119, True), (0.2, 0.121, False),      # across: 12 cm at most
    (0.2, -0.119, True), (0.2, -0.121, False),
    (0.08, 0.079, True), (0.08, 0.081, False),    # across: less than along
])
def test_the_relation_strip(along, across, holds):
    """"behind" is +x of the reference, "left of" +y, "front of" -x, "right of" -y."""
    for rel, (ax, ay) in (("behind", (1, 0)), ("left of", (0, 1)), ("front of", (-1, 0)),
                          ("right of", (0, -1))):
        dx, dy = along * ax - across * ay, along * ay + across * ax
        assert relation(rel, dx, dy) is holds, (rel, along, across)
        assert not relation(rel, -dx, -dy)  # the opposite side


@pytest.mark.parametrize("height, tilt_deg, holds", [
    (0.014, 0, True), (0.016, 0, False), (0.001, 19, True), (0.001, 21, False)])
def test_a_relation_needs_the_object_upright_on_the_table(height, tilt_deg, holds):
    can = bottom_at("Sprite can", 0.4, 0.15, height, tilted(tilt_deg))
    st = state("bimanual", Coke_can=resting("Coke can", 0.4, 0.0), Sprite_can=can)
    assert judged(st, "Sprite can", "left of Coke can") is holds


@pytest.mark.parametrize("dx, dy, holds", [
    (0.041, 0.0, True), (0.0, -0.039, False), (0.2, 0.2, True), (-0.24, 0.24, True),
    (0.0, 0.349, True), (-0.351, 0.0, False), (0.25, -0.25, False)])
def test_next_to_is_4_to_35_cm_away_in_any_direction(dx, dy, holds):
    assert relation("next to", dx, dy) is holds


def test_a_displaced_reference_moves_the_goal_with_it():
    """Placed behind the blue block, but the block was pushed: judged where it ended."""
    green = resting("green block", 0.52, 0.0)
    for blue, holds in ((resting("blue block", 0.4, 0.0), True),
                        (resting("blue block", 0.4, 0.2), False),   # pushed aside
                        (resting("blue block", 0.55, 0.0), False)):  # pushed past it
        st = state("tabletop", blue_block=blue, green_block=green,
                   red_block=resting("red block", 0.2, -0.3))
        assert judged(st, "green block", "behind blue block") is holds
    # an untouched neighbour knocked elsewhere changes nothing
    st = state("tabletop", blue_block=resting("blue block", 0.4, 0.0), green_block=green,
               red_block=resting("red block", 0.6, 0.4, 0.0, ON_SIDE))
    assert judged(st, "green block", "behind blue block")


def test_in_a_bowl_that_was_knocked_over_is_not_in_it():
    block = resting("red block", 0.41, 0.1, 0.008)
    upright = state("tabletop", green_bowl=resting("green bowl", 0.4, 0.1), red_block=block)
    fallen = state("tabletop", green_bowl=resting("green bowl", 0.4, 0.1, 0.0, ON_SIDE), red_block=block)
    assert judged(upright, "red block", "green bowl")
    assert not judged(fallen, "red block", "green bowl")


@pytest.mark.parametrize("gap, on", [(0.014, True), (-0.014, True), (0.016, False), (-0.016, False)])
def test_on_a_block_is_within_15_mm_of_its_top(gap, on):
    top = 0.001 + 0.04
    st = state("tabletop", yellow_block=resting("yellow block", 0.4, 0.0),
               red_block=bottom_at("red block", 0.4, 0.0, top + gap))
    assert judged(st, "red block", "yellow block") is on


def test_on_an_object_means_let_go_of_and_upright_there():
    top = 0.001 + 0.04
    block = resting("yellow block", 0.4, 0.0)
    held = state("tabletop", yellow_block=block, red_block=resting("red block", 0.4, 0.0, top, held_by=""))
    assert not judged(held, "red block", "yellow block")  # still in the suction cup
    for tilt_deg, on in ((19, True), (21, False)):
        st = state("bimanual", red_block=resting("red block", 0.4, 0.0),
                   Coke_can=resting("Coke can", 0.4, 0.0, top, tilted(tilt_deg)))
        assert judged(st, "Coke can", "red block") is on


@pytest.mark.parametrize("bottom, inside", [(-0.014, True), (0.064, True), (-0.016, False), (0.066, False)])
def test_in_a_bowl_is_between_its_bottom_and_its_rim(bottom, inside):
    """The bowl is 5 cm tall, its bottom at 0.1 (on something): the block's bottom may be
    anywhere from 1.5 cm under the bowl's bottom to 1.5 cm over its rim."""
    st = state("tabletop", green_bowl=bottom_at("green bowl", 0.4, 0.1, 0.1),
               red_block=bottom_at("red block", 0.41, 0.1, 0.1 + bottom))
    assert judged(st, "red block", "green bowl") is inside


@pytest.mark.parametrize("offset, on", [(0.029, True), (0.031, False)])
def test_on_an_object_means_over_its_footprint(offset, on):
    """A 4 cm block's footprint radius is 2.8 cm, widened to 3 cm."""
    top = 0.001 + 0.04
    st = state("tabletop", yellow_block=resting("yellow block", 0.4, 0.0),
               red_block=resting("red block", 0.4 + offset, 0.0, top))
    assert judged(st, "red block", "yellow block") is on


def test_held_out_for_a_hold_place_by_either_arm_that_serves_it():
    for arm in ("left", "right"):
        held = ObjectState((0.45, 0.0, 0.25), UP, arm)
        assert judged(state("bimanual", mango=held), "mango", "hand-over")
        assert judged(state("bimanual", mango=held), "mango", "hand-over", arm=arm)
    assert judged(state("tabletop", red_block=ObjectState((0.35, 0.0, 0.3), UP, "")), "red block", "pick-up")
    assert not judged(state("tabletop", red_block=resting("red block", 0.35, 0.0)), "red block", "pick-up")


def test_every_object_of_an_entry_must_be_placed():
    x, y, _ = BIN
    both = state("bimanual", Coke_can=resting("Coke can", x - 0.05, y, FLOOR_TOP),
                 Sprite_can=resting("Sprite can", x + 0.05, y, FLOOR_TOP))
    one = state("bimanual", Coke_can=resting("Coke can", x - 0.05, y, FLOOR_TOP),
                Sprite_can=resting("Sprite can", x + 0.3, y, 0.0))
    assert judged(both, ["Coke can", "Sprite can"], "left bin")
    assert not judged(one, ["Coke can", "Sprite can"], "left bin")
    pair = ["green block", "red block"]
    blue = resting("blue block", 0.4, 0.0)
    half = state("tabletop", blue_block=blue, green_block=resting("green block", 0.52, 0.0),
                 red_block=resting("red block", 0.2, 0.3))
    assert not judged(half, pair, "behind blue block")


# --- goal_reached: every step, and only a completed episode --------------------------------

def sorting_state(corn: str, egg: str, finish="all steps done") -> FinalState:
    plates = {p: station("tabletop").place(p).position for p in ("blue plate", "green plate")}
    at = {"corn": plates[corn], "sunny-side-up egg": plates[egg], "pizza": plates["green plate"]}
    return FinalState("tabletop", {n: resting(n, x + dx, y, z) for (n, (x, y, z)), dx in
                                   zip(at.items(), (-0.05, 0.05, 0.0))}, finish)


def test_goal_reached_needs_every_step_and_a_completed_episode():
    """Sorting, three steps: corn and egg liked (blue plate), pizza not (green plate)."""
    from knowno_drake.scenarios import sorting
    from knowno_drake.scenarios.base import Task
    from planners.actions import Action

    task = Task(id="s", setting="sorting", objects=("corn", "sunny-side-up egg", "pizza"),
                instruction="sort", acceptable=sorting.RULE, category="2like1dislike")
    done = (Action(("corn",), "blue plate"), Action(("sunny-side-up egg",), "blue plate"),
            Action(("pizza",), "green plate"))
    assert judge.goal_reached(task, done, sorting_state("blue plate", "blue plate"), 0)
    assert not judge.goal_reached(task, done, sorting_state("blue plate", "green plate"), 0)  # last liked one wrong
    assert not judge.goal_reached(task, done, sorting_state("green plate", "blue plate"), 0)
    assert not judge.goal_reached(task, done, sorting_state("blue plate", "blue plate",
                                                            "execution failed: unreachable"), 0)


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
    ((0.0095, 0.0, 0.0), UP, True),                 # just inside the 1 cm promised
    ((0.0105, 0.0, 0.0), UP, False),                # pushed just over it
    ((0.0, -0.008, 0.008), UP, False),              # 1.13 cm diagonally, up and aside
    ((0.0, 0.0, 0.0), ON_SIDE, False),             # knocked over where it stood
])
def test_nothing_else_may_move(offset, z_row, ok):
    """Task success needs every object the actions do not move where it started."""
    action = (Action(("Coke",), "recycling bin"),)
    st = _done_with(offset, z_row)
    assert goal_reached(NEIGHBOURS, action, st, 5) is ok
    assert disturbed(NEIGHBOURS, action, st, 5) == ([] if ok else ["metal bowl"])
