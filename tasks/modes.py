"""The plant modes: what one control step of the arm means (``tasks.arm.ArmPhysics.move``).

- ``'kinematic'``: the wanted posture is set directly, as in the paper's simulation;
- ``'dynamic'``: the position servos are given the wanted posture and the arm is simulated until it
  has settled.

And the conditions of ``xcsf-arm adapt`` with what the arm may practise on while it learns
(``tasks.experiments.adapt_runs``). A module of its own so that the command lines can offer the
choices without importing MuJoCo.
"""
PLANT_MODES = ("kinematic", "dynamic")
ADAPT_CONDITIONS = ("learning", "frozen", "scratch_acting", "scratch_babbling")
ADAPT_PRACTICE = ("suite", "random")
