"""The plant modes: what one control step of the arm means (``tasks.physics.ArmPhysics.move``).

- ``'kinematic'``: the wanted posture is set directly, as in the paper's simulation;
- ``'dynamic'``: the position servos are given the wanted posture and the arm is simulated until it
  has settled.

A module of its own, without MuJoCo, so that the command lines can offer the choices at once.
"""
PLANT_MODES = ("kinematic", "dynamic")
