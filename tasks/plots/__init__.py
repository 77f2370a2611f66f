"""Matplotlib pictures of the paper's results and of what XCSF learned. They take the numbers they
draw as arguments and import neither MuJoCo nor XCSF: ``arm`` (Figure 7, conditions, Jacobian
field), ``functions`` (Figures 1-3), ``learning_curves`` (Figures 4-6)."""
