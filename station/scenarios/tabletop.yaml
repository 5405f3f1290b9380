# The tabletop station: a UR5 with a suction cup at a table with two plates.
# A manipulation.station Scenario: LoadScenario reads it, MakeHardwareStation builds it
# (station/builder.py). The fixture models are generated from station/layout.py and the
# objects are add_model directives appended per run from station/objects.py.
plant_config:
  # 0.004 s: at 0.005 s (1.25x faster, docs/results/bench-sim_rtf.txt) the suction seal's
  # spring, scaled to the time step, lets a carried Coke can leak off the cup in the kitchen.
  time_step: 0.004
  contact_model: point
  discrete_contact_approximation: sap
# The only continuous states are the drivers' PID integrals, whose integrand (desired minus
# measured position, both held between plant steps) is constant over a step: explicit Euler
# integrates it exactly (to rounding), with one derivative evaluation where RK3 makes three.
simulator_config:
  integration_scheme: explicit_euler
  use_error_control: false
directives:
- add_model: {name: table, file: package://knowno_drake/fixtures/tabletop/table.sdf}
- add_weld: {parent: world, child: table::body}
- add_model: {name: blue_plate, file: package://knowno_drake/fixtures/tabletop/blue_plate.sdf}
- add_weld: {parent: world, child: blue_plate::body}
- add_model: {name: green_plate, file: package://knowno_drake/fixtures/tabletop/green_plate.sdf}
- add_weld: {parent: world, child: green_plate::body}
- add_model: {name: floor, file: package://knowno_drake/fixtures/tabletop/floor.sdf}
- add_weld: {parent: world, child: floor::body}
- add_model:
    name: ur5
    file: package://knowno_drake/robots/ur5_suction.sdf
    default_joint_positions:
      shoulder_pan_joint: [0.0]
      shoulder_lift_joint: [-1.9]
      elbow_joint: [1.9]
      wrist_1_joint: [-1.571]
      wrist_2_joint: [-1.571]
      wrist_3_joint: [0.0]
- add_weld:
    parent: world
    child: ur5::base_link
    X_PC: {translation: [0, 0, 0]}
model_drivers:
  # kp 1600, kd 80: critically damped at 40 rad/s; at kp 200 a 0.5 kg payload, which the
  # driver's model lacks, left the wrist 6 deg behind (docs/design.md, Drivers).
  ur5: !InverseDynamicsDriver
    gains:
      shoulder_pan_joint: {kp: 1600, ki: 5, kd: 80}
      shoulder_lift_joint: {kp: 1600, ki: 5, kd: 80}
      elbow_joint: {kp: 1600, ki: 5, kd: 80}
      wrist_1_joint: {kp: 1600, ki: 5, kd: 80}
      wrist_2_joint: {kp: 1600, ki: 5, kd: 80}
      wrist_3_joint: {kp: 1600, ki: 5, kd: 80}
cameras:
  # From beyond the table (the UR5 stands at x = 0), looking at (0.46, 0, 0).
  camera0:
    name: camera0
    width: 640
    height: 480
    focal: !FovDegrees {y: 55}
    clipping_near: 0.05
    clipping_far: 5.0
    z_near: 0.05
    z_far: 5.0
    X_PB:
      translation: [0.91, 0, 0.9]
      rotation: !Rpy {deg: [153.434949, 0.000000, -90.000000]}
    renderer_name: vtk
    renderer_class: !RenderEngineVtkParams
      default_clear_color: [0.8, 0.9, 1.0]
      lights:
      # Ceiling light straight down: top faces show their true colour from any angle.
      - {type: directional, frame: world, direction: [0, 0, -1], intensity: 1.0}
    background: {rgba: [0.8, 0.9, 1.0, 1.0]}
    rgb: true
    depth: true
visualization:
  publish_period: 0.0333
  publish_proximity: false
  publish_contacts: false
  publish_inertia: false
