# The bimanual station: two iiwa 7 with rigid hands either side of a table, a bin each.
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
- add_model: {name: table, file: package://knowno_drake/fixtures/bimanual/table.sdf}
- add_weld: {parent: world, child: table::body}
- add_model: {name: left_bin, file: package://knowno_drake/fixtures/bimanual/left_bin.sdf}
- add_weld: {parent: world, child: left_bin::body}
- add_model: {name: right_bin, file: package://knowno_drake/fixtures/bimanual/right_bin.sdf}
- add_weld: {parent: world, child: right_bin::body}
- add_model: {name: floor, file: package://knowno_drake/fixtures/bimanual/floor.sdf}
- add_weld: {parent: world, child: floor::body}
- add_model:
    name: iiwa_left
    file: package://knowno_drake/robots/iiwa7.sdf
    default_joint_positions:
      iiwa_joint_1: [0.0]
      iiwa_joint_2: [0.35]
      iiwa_joint_3: [0.0]
      iiwa_joint_4: [-1.6]
      iiwa_joint_5: [0.0]
      iiwa_joint_6: [1.2]
      iiwa_joint_7: [0.0]
- add_weld:
    parent: world
    child: iiwa_left::iiwa_link_0
    X_PC: {translation: [0, 0.4, 0]}
- add_model:
    name: iiwa_right
    file: package://knowno_drake/robots/iiwa7.sdf
    default_joint_positions:
      iiwa_joint_1: [0.0]
      iiwa_joint_2: [0.35]
      iiwa_joint_3: [0.0]
      iiwa_joint_4: [-1.6]
      iiwa_joint_5: [0.0]
      iiwa_joint_6: [1.2]
      iiwa_joint_7: [0.0]
- add_weld:
    parent: world
    child: iiwa_right::iiwa_link_0
    X_PC: {translation: [0, -0.4, 0]}
model_drivers:
  iiwa_left: !InverseDynamicsDriver
    gains:
      iiwa_joint_1: {kp: 200, ki: 5, kd: 30}
      iiwa_joint_2: {kp: 200, ki: 5, kd: 30}
      iiwa_joint_3: {kp: 200, ki: 5, kd: 30}
      iiwa_joint_4: {kp: 200, ki: 5, kd: 30}
      iiwa_joint_5: {kp: 200, ki: 5, kd: 30}
      iiwa_joint_6: {kp: 200, ki: 5, kd: 30}
      iiwa_joint_7: {kp: 200, ki: 5, kd: 30}
  iiwa_right: !InverseDynamicsDriver
    gains:
      iiwa_joint_1: {kp: 200, ki: 5, kd: 30}
      iiwa_joint_2: {kp: 200, ki: 5, kd: 30}
      iiwa_joint_3: {kp: 200, ki: 5, kd: 30}
      iiwa_joint_4: {kp: 200, ki: 5, kd: 30}
      iiwa_joint_5: {kp: 200, ki: 5, kd: 30}
      iiwa_joint_6: {kp: 200, ki: 5, kd: 30}
      iiwa_joint_7: {kp: 200, ki: 5, kd: 30}
cameras:
  # From the far left corner, under the arms (which reach out over the table at y = +-0.4), looking at (0.46, 0.2, 0).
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
      translation: [1, 0.9, 1]
      rotation: !Rpy {deg: [156.136109, -34.992020, -90.000000]}
    renderer_name: vtk
    renderer_class: !RenderEngineVtkParams
      default_clear_color: [0.8, 0.9, 1.0]
      lights:
      # Ceiling light straight down: top faces show their true colour from any angle.
      - {type: directional, frame: world, direction: [0, 0, -1], intensity: 1.0}
    background: {rgba: [0.8, 0.9, 1.0, 1.0]}
    rgb: true
    depth: true
  # From the far right corner (perception keeps each object's largest view), looking at (0.46, -0.2, 0).
  camera1:
    name: camera1
    width: 640
    height: 480
    focal: !FovDegrees {y: 55}
    clipping_near: 0.05
    clipping_far: 5.0
    z_near: 0.05
    z_far: 5.0
    X_PB:
      translation: [1, -0.9, 1]
      rotation: !Rpy {deg: [156.136109, 34.992020, -90.000000]}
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
