"""The plant modes: what one control step of the arm means (``tasks.physics.ArmPhysics.move``).

- ``'kinematic'``: the wanted posture is set directly, as in the paper's simulation;
- ``'dynamic'``: the arm's actuators are given the wanted posture and the arm is simulated until it
  has settled;
- ``'continuous'``: the controller runs at a fixed control rate while MuJoCo integrates in between;
  its joint change per control period is a joint-velocity command the actuators track
  (``tasks.drive``), and it sees the measured posture and hand. Its episodes follow rules in time
  (``tasks.reaching``: reached within the radius, slow, for a hold time; a time limit).

A module of its own, without MuJoCo, so that the command lines can offer the choices at once.
"""
PLANT_MODES = ("kinematic", "dynamic", "continuous")
#: The plant modes that simulate the arm's dynamics (and so need its actuators).
SIMULATED_MODES = ("dynamic", "continuous")
#: The continuous plant's control rate unless one is given (Hz).
DEFAULT_CONTROL_RATE_HZ = 50.0
