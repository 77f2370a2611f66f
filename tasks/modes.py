"""The plant modes: what one control step of the arm means (``tasks.arm.ArmPhysics.move``).

- ``'kinematic'``: the wanted posture is set directly, as in the paper's simulation;
- ``'dynamic'``: the position servos are given the wanted posture and the arm is simulated until it
  has settled.

A module of its own so that the command lines can offer the choice without importing MuJoCo.
"""
PLANT_MODES = ("kinematic", "dynamic")
