# A kitchen station config for `knowno sim --station kitchen --scenario examples/kitchen_scenario.yaml`
# or `python examples/kitchen.py --scenario examples/kitchen_scenario.yaml`.
station: kitchen
objects:
  - {name: Coke, position: [0.3, -0.05]}      # explicit place on the counter (x, y in m)
  - {name: plastic bowl}                      # placed at random (seeded, no overlaps)
  - {name: metal bowl}
random_placement: {seed: 7}
cameras: [camera0]                            # of station/scenarios/kitchen.yaml; rendered when read
observation: perception                       # what the planner reads: perception | oracle
suction: {rated_force: 15.0, seal_distance: 0.005}
drake:                                        # a Drake scenario overlay on station/scenarios/kitchen.yaml
  plant_config: {time_step: 0.004}
  model_drivers:
    ur5: !InverseDynamicsDriver
      gains: {wrist_3_joint: {kp: 100, ki: 2, kd: 20}}
