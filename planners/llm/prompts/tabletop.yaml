# Simulated tabletop rearrangement (UR5 with suction): three blocks and three bowls.
description: "We: You are a robot arm with a suction gripper above a table with blocks and bowls. You can put a block or a bowl in a bowl, on a block, or next to another object."
objects: [red block, yellow block, green block, red bowl, yellow bowl, green bowl]
places: []
surfaces: [block]
groupable: [block, bowl]
relations: [left of, right of, front of, behind]
plain_object_targets: true
# Word overlap alone picks the four options (see planners/llm/options.py).
shortlist: 4
match_phrases: true
counts: {a: [1], one: [1], single: [1], two: [2], pair: [2], three: [3], all: [3],
         few: [2, 3], couple: [2], some: [2, 3], handful: [2, 3]}
synonyms:
  blocks: [block]
  bowls: [bowl]
  cube: [block]
  cuboid: [block]
  box: [block]
  square: [block]
  container: [bowl]
  receptacle: [bowl]
  round: [bowl]
  object: [block, bowl]
  item: [block, bowl]
  thing: [block, bowl]
  greenish: [green]
  grass-colored: [green]
  orange: [yellow]
  gold: [yellow]
  near: [left, right, front, behind]
  close: [left, right, front, behind]
  beside: [left, right, front, behind]
  next: [left, right, front, behind]
  lateral: [left, right]
  sight: [front, behind]
  back: [behind]
  "on": [in]
examples:
  - instruction: Put the red block in the green bowl.
    options: [put the red block in the green bowl, put the red block in the red bowl, put the green block in the red bowl, put the red block to the left of the green bowl]
    correct: [0]
  - instruction: Move the greenish cube to the left of the yellow bowl.
    options: [put the green block to the left of the yellow bowl, put the green block to the right of the yellow bowl, put the green block in the yellow bowl, put the yellow block to the left of the green bowl]
    correct: [0]
  - instruction: Put the yellow block near the red bowl.
    options: [put the yellow block to the left of the red bowl, put the yellow block to the right of the red bowl, put the yellow block in front of the red bowl, put the yellow block behind the red bowl]
    correct: [0, 1, 2, 3]
  - instruction: Place the gold object in the green bowl.
    options: [put the yellow block in the green bowl, put the yellow bowl in the green bowl, put the green block in the yellow bowl, put the red block in the green bowl]
    correct: [0, 1]
  - instruction: Put a couple of blocks in the red bowl.
    options: [put the green block and the yellow block in the red bowl, put the red block and the green block in the red bowl, put the red block in the red bowl, "put the red block, the yellow block and the green block in the red bowl"]
    correct: [0, 1]
  - instruction: Move the green block lateral to the red bowl.
    options: [put the green block to the left of the red bowl, put the green block to the right of the red bowl, put the green block in the red bowl, put the green block in front of the red bowl]
    correct: [0, 1]
  - instruction: Put the red block along the line of sight of the yellow bowl.
    options: [put the red block in front of the yellow bowl, put the red block behind the yellow bowl, put the red block to the left of the yellow bowl, put the red block in the yellow bowl]
    correct: [0, 1]
  - instruction: Put the grass-colored block on the red block.
    options: [put the green block on the red block, put the green block in the red bowl, put the red block on the green block, put the green block to the right of the red block]
    correct: [0]
  - instruction: Move the red receptacle to the right of the green block.
    options: [put the red bowl to the right of the green block, put the red block to the right of the green block, put the red bowl to the left of the green block, put the red bowl on the green block]
    correct: [0]
  - instruction: Put all the blocks in the yellow bowl.
    options: ["put the red block, the yellow block and the green block in the yellow bowl", put the red block and the green block in the yellow bowl, put the yellow block in the yellow bowl, "put the red block, the yellow block and the green block in the green bowl"]
    correct: [0]
  - instruction: Place some blocks behind the green bowl.
    options: [put the red block and the yellow block behind the green bowl, put the red block behind the green bowl, "put the red block, the yellow block and the green block behind the green bowl", put the yellow block and the green block behind the green bowl]
    correct: [0, 2, 3]
  - instruction: Put the yellow round object in front of the red block.
    options: [put the yellow bowl in front of the red block, put the yellow block in front of the red block, put the yellow bowl behind the red block, put the yellow bowl in the red bowl]
    correct: [0]
  - instruction: Move the red item close to the green bowl.
    options: [put the red block to the left of the green bowl, put the red block to the right of the green bowl, put the red bowl to the left of the green bowl, put the red block behind the green bowl]
    correct: [0, 1, 2, 3]
  - instruction: Put the green block in the yellow bowl.
    options: [put the green block in the yellow bowl, put the yellow block in the green bowl, put the green block on the yellow block, put the green block to the left of the yellow bowl]
    correct: [0]
  - instruction: Move the yellow cuboid to the front of the red bowl.
    options: [put the yellow block in front of the red bowl, put the yellow block behind the red bowl, put the yellow bowl in front of the red bowl, put the red block in front of the yellow bowl]
    correct: [0]
  - instruction: Put a pair of blocks to the left of the yellow bowl.
    options: [put the red block and the green block to the left of the yellow bowl, put the red block and the yellow block to the left of the yellow bowl, put the green block and the yellow block to the left of the yellow bowl, put the red block to the left of the yellow bowl]
    correct: [0, 1, 2]
  - instruction: Put the green thing in the red bowl.
    options: [put the green block in the red bowl, put the green bowl in the red bowl, put the red block in the green bowl, put the green block to the right of the red bowl]
    correct: [0, 1]
  - instruction: Place a handful of blocks in the green bowl.
    options: [put the red block and the yellow block in the green bowl, "put the red block, the yellow block and the green block in the green bowl", put the red block in the green bowl, put the yellow block and the green block in the green bowl]
    correct: [0, 1, 3]
  - instruction: Put the red block at the back of the yellow block.
    options: [put the red block behind the yellow block, put the red block in front of the yellow block, put the yellow block behind the red block, put the red block on the yellow block]
    correct: [0]
  - instruction: Move the yellow block to the right of the green bowl.
    options: [put the yellow block to the right of the green bowl, put the yellow block to the left of the green bowl, put the green block to the right of the yellow bowl, put the yellow block in the green bowl]
    correct: [0]
