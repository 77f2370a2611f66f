"""The arm-control testbed: arms (MJCF files, their physics and plant), the learned arm models, the
reaching task and its rules, the closed loop, experiments, renders, plots and commands.

The testbed's list of control methods is assembled in ``tasks.methods``; importing this package
changes no other module's state.
"""
