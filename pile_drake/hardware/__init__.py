"""The closed loop against hardware over LCM: Drake's iiwa driver messages and camera
images. ``robot_sim`` plays the hardware (the iiwa behind its driver, the pile, a camera)
in its own process; ``controller`` is the diagram that drives a real or simulated robot
through messages alone (docs/hardware.md)."""
