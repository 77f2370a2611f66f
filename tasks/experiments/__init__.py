"""The paper's experiments: the test functions (``functions``) and their XCSF runs
(``function_runs``, Figures 1-3), the arm's runs (``arm_runs``, Figures 4-6), and the one sweep
runner they share (``sweep``: resumable, on a crash-tolerant process pool or Dask)."""
