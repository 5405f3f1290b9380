# The kitchen station: a UR5 with a suction cup at a counter with drawers, bins, a
# microwave and a cooktop.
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
- add_model: {name: counter, file: package://knowno_drake/fixtures/kitchen/counter.sdf}
- add_weld: {parent: world, child: counter::body}
- add_model: {name: drawer_cabinet, file: package://knowno_drake/fixtures/kitchen/drawer_cabinet.sdf}
- add_weld: {parent: world, child: drawer_cabinet::body}
- add_model: {name: top_drawer, file: package://knowno_drake/fixtures/kitchen/top_drawer.sdf}
- add_weld: {parent: world, child: top_drawer::body}
- add_model: {name: bottom_drawer, file: package://knowno_drake/fixtures/kitchen/bottom_drawer.sdf}
- add_weld: {parent: world, child: bottom_drawer::body}
- add_model: {name: landfill_bin, file: package://knowno_drake/fixtures/kitchen/landfill_bin.sdf}
- add_weld: {parent: world, child: landfill_bin::body}
- add_model: {name: recycling_bin, file: package://knowno_drake/fixtures/kitchen/recycling_bin.sdf}
- add_weld: {parent: world, child: recycling_bin::body}
- add_model: {name: compost_bin, file: package://knowno_drake/fixtures/kitchen/compost_bin.sdf}
- add_weld: {parent: world, child: compost_bin::body}
- add_model: {name: microwave, file: package://knowno_drake/fixtures/kitchen/microwave.sdf}
- add_weld: {parent: world, child: microwave::body}
- add_model: {name: cooktop, file: package://knowno_drake/fixtures/kitchen/cooktop.sdf}
- add_weld: {parent: world, child: cooktop::body}
- add_model: {name: floor, file: package://knowno_drake/fixtures/kitchen/floor.sdf}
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
  # From above the bins (the microwave is beyond the counter, +x; the bins below it, -y), looking at (0.335, -0.075, 0).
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
      translation: [0.385, -0.525, 0.9]
      rotation: !Rpy {deg: [177.155290, 26.565051, -90.000000]}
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
