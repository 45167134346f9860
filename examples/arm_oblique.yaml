# The arm experiment with an oblique camera:
#   pile-drake run --scenario examples/arm_oblique.yaml --model linear --json arm.json
# Fields are ClosedLoopScenario's (pile_drake/scenario/); the alternatives are tagged
# variants. The camera pose is in the board frame B (m). The arm needs the slower push
# cycle of pile_drake.arm.config.arm_push_cycle (the Iiwa pusher's default, written out).
pusher: !Iiwa
  push_cycle: {period: 6.0, approach_time: 1.5, lower_time: 0.4, raised_height: 0.05}
camera: !RenderedCamera {eye: [0.75, 0.1, 0.65], target: [0.0, 0.0, 0.0], fov_y: 0.8}
