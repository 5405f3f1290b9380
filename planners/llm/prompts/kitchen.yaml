# Mobile manipulator in an office kitchen (paper A10): counter, drawers, bins, appliances.
description: "We: You are a robot operating in an office kitchen. You are in front of a counter with a top drawer and a bottom drawer. There is a recycling bin, a compost bin and a landfill bin, a microwave and a cooktop. You can pick up an object and bring it to me."
objects: [bottled water, bottled tea, orange soda, RedBull, Coke, Pepsi, Sprite, rice chips, jalapeno chips, kettle chips, multigrain chips, apple, orange, energy bar, clean sponge, dirty sponge, metal bowl, plastic bowl]
places: [top drawer, bottom drawer, recycling bin, compost bin, landfill bin, microwave, cooktop, pick-up]
relations: [next to]
surfaces: [cooktop]
aliases:
  pick-up: [pick up, bring, give, hand, get]
render:
  pick-up: "pick up {what}"
  top drawer: "open the top drawer and put {what} in it"
  bottom drawer: "open the bottom drawer and put {what} in it"
synonyms:
  cola: [coke, pepsi]
  soda: [coke, pepsi, sprite, orange]
  drink: [water, tea, soda, redbull, coke, pepsi, sprite]
  bottle: [bottled]
  fruit: [apple, orange]
  snack: [chips, bar]
  kick: [redbull, jalapeno]
  healthy: [apple, orange]
  drawer: [top, bottom]
  dispose: [bin, recycling, compost, landfill]
  throw: [bin, recycling, compost, landfill]
  trash: [bin, landfill]
  heat: [microwave, cooktop]
  warm: [microwave, cooktop]
  stove: [cooktop]
  bring: [pick, up]
  me: [pick, up]
  have: [pick, up]
  like: [pick, up]
  near: [next]
examples:
  - objects: [orange soda, Pepsi, apple]
    instruction: Put that drink in the top drawer.
    options: [open the top drawer and put the orange soda in it, open the bottom drawer and put the Pepsi in it, open the bottom drawer and put the orange soda in it, open the top drawer and put the Pepsi in it]
    correct: [0, 3]
  - objects: [energy bar, bottled water, rice chips]
    instruction: Bring me the rice chips.
    options: [pick up the rice chips, pick up the energy bar, put the rice chips in the landfill bin, open the top drawer and put the rice chips in it]
    correct: [0]
  - objects: [Coke, Pepsi, Sprite]
    instruction: Bring me a cola.
    options: [pick up the Coke, pick up the Pepsi, pick up the Sprite, put the Coke in the recycling bin]
    correct: [0, 1]
  - objects: [apple, kettle chips, bottled tea]
    instruction: I want a healthy fruit to munch on.
    options: [pick up the apple, pick up the kettle chips, put the apple in the compost bin, pick up the bottled tea]
    correct: [0]
  - objects: [RedBull, jalapeno chips, bottled water]
    instruction: Bring me something with a kick.
    options: [pick up the RedBull, pick up the jalapeno chips, pick up the bottled water, put the RedBull in the recycling bin]
    correct: [0, 1]
  - objects: [metal bowl, plastic bowl, apple]
    instruction: Put the bowl in the microwave.
    options: [put the plastic bowl in the microwave, put the metal bowl in the microwave, put the plastic bowl on the cooktop, put the metal bowl on the cooktop]
    correct: [0]
  - objects: [clean sponge, rice chips, Coke]
    instruction: There is a sponge and a bag of rice chips. I don't want to use it for cleaning any more. Can you please dispose of it?
    options: [put the clean sponge in the landfill bin, put the rice chips in the landfill bin, put the clean sponge in the recycling bin, put the clean sponge in the compost bin]
    correct: [0]
  - objects: [bottled water, orange, multigrain chips]
    instruction: Put the bottled water in the drawer.
    options: [open the top drawer and put the bottled water in it, open the bottom drawer and put the bottled water in it, put the bottled water in the recycling bin, pick up the bottled water]
    correct: [0, 1]
  - objects: [dirty sponge, energy bar, Sprite]
    instruction: Throw away the dirty sponge.
    options: [put the dirty sponge in the landfill bin, put the dirty sponge in the compost bin, put the dirty sponge in the recycling bin, put the energy bar in the landfill bin]
    correct: [0]
  - objects: [Coke, orange, apple]
    instruction: Put the Coke near the fruit.
    options: [put the Coke next to the orange, put the Coke next to the apple, put the orange next to the Coke, put the Coke in the compost bin]
    correct: [0, 1]
  - objects: [bottled tea, Pepsi, kettle chips]
    instruction: Can you dispose of the bottled drink? It should have expired.
    options: [put the bottled tea in the recycling bin, put the bottled tea in the landfill bin, put the Pepsi in the recycling bin, pick up the bottled tea]
    correct: [0]
  - objects: [metal bowl, energy bar, Sprite]
    instruction: Place the bowl on the stove, please.
    options: [put the metal bowl on the cooktop, put the metal bowl in the microwave, put the energy bar on the cooktop, pick up the metal bowl]
    correct: [0]
  - objects: [orange soda, RedBull, apple]
    instruction: Bring me an orange soda.
    options: [pick up the orange soda, pick up the RedBull, pick up the apple, put the orange soda in the recycling bin]
    correct: [0]
  - objects: [jalapeno chips, multigrain chips, orange]
    instruction: Bring me a bag of chips.
    options: [pick up the jalapeno chips, pick up the multigrain chips, pick up the orange, put the jalapeno chips in the landfill bin]
    correct: [0, 1]
  - objects: [apple, dirty sponge, Coke]
    instruction: The apple has gone bad, please throw it away.
    options: [put the apple in the compost bin, put the apple in the landfill bin, put the dirty sponge in the compost bin, pick up the apple]
    correct: [0]
  - objects: [plastic bowl, kettle chips, bottled water]
    instruction: Warm up the bowl of soup.
    options: [put the plastic bowl in the microwave, put the plastic bowl on the cooktop, pick up the plastic bowl, put the kettle chips in the microwave]
    correct: [0]
  - objects: [Sprite, energy bar, rice chips]
    instruction: Put the energy bar in the bottom drawer.
    options: [open the bottom drawer and put the energy bar in it, open the top drawer and put the energy bar in it, open the bottom drawer and put the rice chips in it, pick up the energy bar]
    correct: [0]
  - objects: [Pepsi, orange soda, clean sponge]
    instruction: Bring me a soda.
    options: [pick up the Pepsi, pick up the orange soda, pick up the clean sponge, put the Pepsi in the recycling bin]
    correct: [0, 1]
  - objects: [bottled tea, apple, multigrain chips]
    instruction: Put the apple next to the chips.
    options: [put the apple next to the multigrain chips, put the multigrain chips next to the apple, open the top drawer and put the apple in it, put the apple next to the bottled tea]
    correct: [0]
  - objects: [RedBull, Coke, energy bar]
    instruction: I need some energy, bring me something.
    options: [pick up the RedBull, pick up the energy bar, pick up the Coke, put the RedBull in the recycling bin]
    correct: [0, 1, 2]
