"""The conditions of the adapt experiment (``tasks.experiments.adapt_runs``, ``xcsf-arm adapt``):
what learns after the body changes, and what the arm practises on while it learns. A module of its
own, without MuJoCo, so that the command line can offer the choices at once.

- ``learning``: the carried-over model learns from every movement it makes;
- ``frozen``: the carried-over model, no learning;
- ``scratch_acting``: a fresh model of the changed body learning the same way while acting;
- ``scratch_babbling``: a fresh model trained on babbling samples of the changed body.

Practice: the ``suite`` itself, or ``random`` tests of the changed body.
"""
CONDITIONS = ("learning", "frozen", "scratch_acting", "scratch_babbling")
ACT_ON = ("suite", "random")
