# A kitchen scenario for `knowno sim --station kitchen --scenario examples/kitchen_scenario.yaml`
# or `python examples/kitchen_station.py examples/kitchen_scenario.yaml`.
station: kitchen
objects:
  - {name: Coke, position: [0.3, -0.05]}      # explicit place on the counter (x, y in m)
  - {name: plastic bowl}                      # placed at random (seeded, no overlaps)
  - {name: metal bowl}
random_placement: {seed: 7}
cameras:
  - {name: camera0}                           # default pose; renders when the planner reads it
observation: perception                       # what the planner reads: perception | oracle
plant: {time_step: 0.004, contact_model: point, discrete_contact_approximation: sap}
suction: {rated_force: 15.0, seal_distance: 0.005}
