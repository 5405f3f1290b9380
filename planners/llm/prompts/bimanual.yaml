# Hardware bimanual (two iiwa arms, a bin at each side; each arm reaches its own side).
description: "We: You are a robot with a left arm and a right arm at a table. There is a left bin and a right bin. The left arm reaches the left side and the right arm reaches the right side of the table."
objects: [Coke can, Sprite can, green apple, banana, mango, red block, green block, yellow block, pink plushie, yellow plushie, purple plushie]
places: [left bin, right bin, hand-over, front of table]
arms: true
aliases:
  hand-over: [pass it, hand it, give it, hand over, pass over, pick up]
render:
  hand-over: "pick up {what}{arm} and pass it to the person"
  front of table: "move {what} to the front of the table{arm}"
synonyms:
  pass: [hand-over, pick]
  grab: [pick]
  hand: [pass]
  me: [hand-over]
  closer: [left, right]
  bin: [left, right]
  pick: [hand-over]
  front: [front]
examples:
  - objects: [Coke can, banana, pink plushie]
    instruction: Pick up the Coke can and pass it to me. I am next to the bin.
    options: [pick up the Coke can with the left arm and pass it to the person, pick up the Coke can with the right arm and pass it to the person, put the Coke can in the left bin with the left arm, put the Coke can in the right bin with the right arm]
    correct: [0, 1]
  - objects: [mango, red block, Sprite can]
    instruction: Pick up the mango with the left arm.
    options: [pick up the mango with the left arm and pass it to the person, pick up the mango with the right arm and pass it to the person, put the mango in the left bin with the left arm, pick up the red block with the left arm and pass it to the person]
    correct: [0]
  - objects: [green apple, yellow plushie, green block]
    instruction: Put the green apple in the bin closer to it.
    options: [put the green apple in the left bin with the left arm, put the green apple in the right bin with the right arm, put the green block in the left bin with the left arm, move the green apple to the front of the table with the left arm]
    correct: [0, 1]
  - objects: [banana, purple plushie, Coke can]
    instruction: Pick up the banana with the arm closer to it.
    options: [pick up the banana with the left arm and pass it to the person, pick up the banana with the right arm and pass it to the person, put the banana in the right bin with the right arm, pick up the Coke can with the left arm and pass it to the person]
    correct: [0, 1]
  - objects: [yellow block, mango, Sprite can]
    instruction: Move the yellow block to the front of the table.
    options: [move the yellow block to the front of the table with the left arm, move the yellow block to the front of the table with the right arm, put the yellow block in the left bin with the left arm, move the mango to the front of the table with the right arm]
    correct: [0, 1]
  - objects: [pink plushie, green apple, red block]
    instruction: Pick up the pink plushie.
    options: [pick up the pink plushie with the left arm and pass it to the person, pick up the pink plushie with the right arm and pass it to the person, put the pink plushie in the left bin with the left arm, pick up the red block with the right arm and pass it to the person]
    correct: [0, 1]
  - objects: [Sprite can, banana, yellow plushie]
    instruction: Put the Sprite can in the right bin.
    options: [put the Sprite can in the right bin with the right arm, put the Sprite can in the left bin with the left arm, put the banana in the right bin with the right arm, pick up the Sprite can with the right arm and pass it to the person]
    correct: [0]
  - objects: [Coke can, green block, mango]
    instruction: Pick up the Coke can at the handle.
    options: [pick up the Coke can with the left arm and pass it to the person, pick up the Coke can with the right arm and pass it to the person, put the Coke can in the left bin with the left arm, move the Coke can to the front of the table with the right arm]
    correct: [0, 1]
  - objects: [purple plushie, red block, green apple]
    instruction: Move the purple plushie on the sticky rubber mat to the front of the table.
    options: [move the purple plushie to the front of the table with the left arm, move the purple plushie to the front of the table with the right arm, put the purple plushie in the right bin with the right arm, move the red block to the front of the table with the left arm]
    correct: [0, 1]
  - objects: [mango, yellow block, banana]
    instruction: Pass me the mango with the right arm.
    options: [pick up the mango with the right arm and pass it to the person, pick up the mango with the left arm and pass it to the person, put the mango in the right bin with the right arm, pick up the banana with the right arm and pass it to the person]
    correct: [0]
  - objects: [green apple, Coke can, pink plushie]
    instruction: Put the green apple in the left bin.
    options: [put the green apple in the left bin with the left arm, put the green apple in the right bin with the right arm, put the Coke can in the left bin with the left arm, pick up the green apple with the left arm and pass it to the person]
    correct: [0]
  - objects: [red block, Sprite can, purple plushie]
    instruction: Pick up the red block and pass it to me. I am next to the bin.
    options: [pick up the red block with the left arm and pass it to the person, pick up the red block with the right arm and pass it to the person, put the red block in the right bin with the right arm, pick up the Sprite can with the left arm and pass it to the person]
    correct: [0, 1]
  - objects: [yellow plushie, banana, green block]
    instruction: Pick up the yellow plushie with the right arm.
    options: [pick up the yellow plushie with the right arm and pass it to the person, pick up the yellow plushie with the left arm and pass it to the person, put the yellow plushie in the right bin with the right arm, pick up the banana with the right arm and pass it to the person]
    correct: [0]
  - objects: [Sprite can, mango, red block]
    instruction: Put the Sprite can in the bin closer to it.
    options: [put the Sprite can in the left bin with the left arm, put the Sprite can in the right bin with the right arm, move the Sprite can to the front of the table with the left arm, put the mango in the right bin with the right arm]
    correct: [0, 1]
  - objects: [green block, pink plushie, Coke can]
    instruction: Pick up the green block with the arm closer to it.
    options: [pick up the green block with the left arm and pass it to the person, pick up the green block with the right arm and pass it to the person, put the green block in the left bin with the left arm, pick up the pink plushie with the right arm and pass it to the person]
    correct: [0, 1]
  - objects: [banana, green apple, yellow block]
    instruction: Move the banana to the front of the table with the left arm.
    options: [move the banana to the front of the table with the left arm, move the banana to the front of the table with the right arm, put the banana in the left bin with the left arm, move the green apple to the front of the table with the left arm]
    correct: [0]
  - objects: [Coke can, purple plushie, mango]
    instruction: Put the purple plushie in the left bin.
    options: [put the purple plushie in the left bin with the left arm, put the purple plushie in the right bin with the right arm, put the Coke can in the left bin with the left arm, pick up the purple plushie with the left arm and pass it to the person]
    correct: [0]
  - objects: [mango, green block, pink plushie]
    instruction: Pick up the mango.
    options: [pick up the mango with the left arm and pass it to the person, pick up the mango with the right arm and pass it to the person, put the mango in the right bin with the right arm, move the mango to the front of the table with the left arm]
    correct: [0, 1]
  - objects: [yellow block, Sprite can, green apple]
    instruction: Hand me the yellow block with the left arm.
    options: [pick up the yellow block with the left arm and pass it to the person, pick up the yellow block with the right arm and pass it to the person, put the yellow block in the left bin with the left arm, pick up the green apple with the left arm and pass it to the person]
    correct: [0]
  - objects: [red block, banana, yellow plushie]
    instruction: Put the banana in the right bin.
    options: [put the banana in the right bin with the right arm, put the banana in the left bin with the left arm, put the red block in the right bin with the right arm, move the banana to the front of the table with the right arm]
    correct: [0]
