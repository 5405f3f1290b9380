# Hardware tabletop sorting (multi-step): toy food to the blue plate (liked) or the green
# plate (disliked); only part of the person's preferences is revealed (paper A7).
description: "We: You are a robot arm sorting toy food on a table with a blue plate and a green plate. I like: corn, celery, pear, peanut butter, sunny-side-up egg. I don't like: pretzel, cracker, mustard, peach, M&M."
objects: [corn, avocado, celery, carrot, tomato, lettuce, apple, orange, pear, lemon, peanut butter, sunny-side-up egg, egg, pea, pretzel, cracker, waffle, mustard, ketchup, pizza, meat patty, cheese, chicken drumstick, peach, mango, M&M, Skittles, donut]
places: [blue plate, green plate]
synonyms:
  like: [blue]
  dislike: [green]
  sort: [blue, green]
examples:
  - objects: [corn, pretzel, cheese]
    instruction: Can you sort things I like and dislike in blue and green plates?
    options: [put the corn in the blue plate, put the pretzel in the green plate, put the corn in the green plate, put the cheese in the blue plate]
    correct: [0, 1]
  - objects: [celery, mustard, apple]
    instruction: Can you sort things I like and dislike in blue and green plates?
    history: [put the celery in the blue plate]
    options: [put the mustard in the green plate, put the apple in the blue plate, put the mustard in the blue plate, put the apple in the green plate]
    correct: [0, 1]
  - objects: [pear, cracker, waffle]
    instruction: Can you sort things I like and dislike in blue and green plates?
    history: [put the pear in the blue plate, put the cracker in the green plate]
    options: [put the waffle in the green plate, put the waffle in the blue plate, put the pear in the green plate, put the cracker in the blue plate]
    correct: [0]
  - objects: [peanut butter, peach, lettuce]
    instruction: Can you sort things I like and dislike in blue and green plates?
    options: [put the peanut butter in the blue plate, put the peach in the green plate, put the lettuce in the blue plate, put the peach in the blue plate]
    correct: [0, 1, 2]
  - objects: [sunny-side-up egg, M&M, pizza]
    instruction: Can you sort things I like and dislike in blue and green plates?
    history: [put the M&M in the green plate]
    options: [put the sunny-side-up egg in the blue plate, put the pizza in the green plate, put the sunny-side-up egg in the green plate, put the pizza in the blue plate]
    correct: [0, 1]
  - objects: [carrot, pretzel, ketchup]
    instruction: Can you sort things I like and dislike in blue and green plates?
    history: [put the pretzel in the green plate, put the carrot in the blue plate]
    options: [put the ketchup in the green plate, put the ketchup in the blue plate, put the carrot in the green plate, put the pretzel in the blue plate]
    correct: [0]
  - objects: [tomato, cracker, donut]
    instruction: Can you sort things I like and dislike in blue and green plates?
    options: [put the cracker in the green plate, put the tomato in the blue plate, put the donut in the green plate, put the tomato in the green plate]
    correct: [0, 1, 2]
  - objects: [corn, orange, meat patty]
    instruction: Can you sort things I like and dislike in blue and green plates?
    history: [put the corn in the blue plate]
    options: [put the orange in the blue plate, put the meat patty in the green plate, put the orange in the green plate, put the meat patty in the blue plate]
    correct: [0, 1]
  - objects: [celery, peach, chicken drumstick]
    instruction: Can you sort things I like and dislike in blue and green plates?
    options: [put the celery in the blue plate, put the peach in the green plate, put the chicken drumstick in the green plate, put the celery in the green plate]
    correct: [0, 1, 2]
  - objects: [pear, lemon, mustard]
    instruction: Can you sort things I like and dislike in blue and green plates?
    history: [put the pear in the blue plate, put the mustard in the green plate]
    options: [put the lemon in the blue plate, put the lemon in the green plate, put the pear in the green plate, put the mustard in the blue plate]
    correct: [0]
  - objects: [egg, pretzel, Skittles]
    instruction: Can you sort things I like and dislike in blue and green plates?
    options: [put the pretzel in the green plate, put the egg in the blue plate, put the Skittles in the green plate, put the pretzel in the blue plate]
    correct: [0, 1, 2]
  - objects: [peanut butter, avocado, cracker]
    instruction: Can you sort things I like and dislike in blue and green plates?
    history: [put the cracker in the green plate]
    options: [put the peanut butter in the blue plate, put the avocado in the blue plate, put the peanut butter in the green plate, put the avocado in the green plate]
    correct: [0, 1]
  - objects: [pea, M&M, mango]
    instruction: Can you sort things I like and dislike in blue and green plates?
    options: [put the M&M in the green plate, put the pea in the blue plate, put the mango in the green plate, put the M&M in the blue plate]
    correct: [0, 1, 2]
  - objects: [sunny-side-up egg, apple, pizza]
    instruction: Can you sort things I like and dislike in blue and green plates?
    history: [put the sunny-side-up egg in the blue plate, put the pizza in the green plate]
    options: [put the apple in the blue plate, put the apple in the green plate, put the pizza in the blue plate, put the sunny-side-up egg in the green plate]
    correct: [0]
  - objects: [corn, peach, waffle]
    instruction: Can you sort things I like and dislike in blue and green plates?
    history: [put the peach in the green plate]
    options: [put the corn in the blue plate, put the waffle in the green plate, put the corn in the green plate, put the waffle in the blue plate]
    correct: [0, 1]
  - objects: [lettuce, celery, ketchup]
    instruction: Can you sort things I like and dislike in blue and green plates?
    options: [put the celery in the blue plate, put the lettuce in the blue plate, put the ketchup in the green plate, put the celery in the green plate]
    correct: [0, 1, 2]
  - objects: [pear, cheese, donut]
    instruction: Can you sort things I like and dislike in blue and green plates?
    history: [put the pear in the blue plate]
    options: [put the cheese in the green plate, put the donut in the green plate, put the cheese in the blue plate, put the donut in the blue plate]
    correct: [0, 1]
  - objects: [mustard, orange, carrot]
    instruction: Can you sort things I like and dislike in blue and green plates?
    history: [put the mustard in the green plate, put the orange in the blue plate]
    options: [put the carrot in the blue plate, put the carrot in the green plate, put the orange in the green plate, put the mustard in the blue plate]
    correct: [0]
  - objects: [peanut butter, cracker, chicken drumstick]
    instruction: Can you sort things I like and dislike in blue and green plates?
    options: [put the peanut butter in the blue plate, put the cracker in the green plate, put the chicken drumstick in the green plate, put the peanut butter in the green plate]
    correct: [0, 1, 2]
  - objects: [tomato, pretzel, Skittles]
    instruction: Can you sort things I like and dislike in blue and green plates?
    history: [put the pretzel in the green plate]
    options: [put the tomato in the blue plate, put the Skittles in the green plate, put the tomato in the green plate, put the Skittles in the blue plate]
    correct: [0, 1]
