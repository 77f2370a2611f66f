"""Parameters of a fitted model: which take effect from here on, and which are fixed by the fit.

As in scikit-learn, ``set_params`` stores the values given, and ``fit`` starts over with all of
them. On a fitted model the ``LEARNING_KNOBS`` (how it learns) take effect at once: the next
``partial_fit``, ``predict`` and ``save`` use them, so the model in memory and the one saved learn
alike. Every other parameter is fixed by the fit (``n_max`` sizes the population's arrays,
``condition`` its shapes, ``condition_range`` the fitted normalisation, ``x0`` the meaning of the
weights, ``compaction_iteration`` the compacting flag,
``random_state`` the generator that ``partial_fit`` continues, ...): a value set after fitting is
stored for the next ``fit``, and ``partial_fit`` and ``save`` refuse it by name until then (a saved
file would not load, or would learn otherwise than the model in memory).

``set_learning_params`` is the strict form for code that retunes a model on purpose (an arm whose
body changed, ``tasks.adapt``; the compaction comparisons switching kinds): it accepts knobs only
and checks their values at once, leaving the model as it was on a bad one.
"""
from __future__ import annotations

__all__ = ["LEARNING_KNOBS", "set_learning_params", "apply_params", "remember_fitted_params"]

#: What may change on a fitted model: how it learns, not what it is.
LEARNING_KNOBS = ("beta", "alpha", "nu", "eps0", "theta_ga", "tau", "chi", "mu", "theta_del", "delta",
                  "theta_sub", "subsumption", "r0", "rls_delta", "rls_lambda", "compaction", "n_closest")


def _fixed(model) -> dict:
    """The fixed parameters' values as a model file stores them (JSON values)."""
    return {k: v for k, v in model._learning_params().items() if k not in LEARNING_KNOBS}


def remember_fitted_params(model) -> None:
    """Records the parameters a model was just fitted (or loaded) with: its fixed ones, and all of
    them as the ones ``params_`` was built from."""
    model._fitted_params = _fixed(model)
    model._applied_params = model._learning_params()


def apply_params(model) -> None:
    """Makes a fitted ``model``'s current parameters the ones it learns and predicts with.

    Parameters
    ----------
    model : XCSF
        A fitted model.

    Raises
    ------
    ValueError
        Naming the first parameter out of range, or the first fixed parameter that differs from
        the value the model was fitted with; ``model.params_`` is then left as it was.
    """
    current = model._learning_params()
    if getattr(model, "_applied_params", None) == current:
        return   # params_ was built from these values
    model._validate_params()
    fitted = getattr(model, "_fitted_params", None)
    if fitted is None:   # a model pickled before this record existed: its values are the fit's
        remember_fitted_params(model)
        fitted = model._fitted_params
    for name, value in _fixed(model).items():
        if value != fitted[name]:
            raise ValueError(
                f"{name}={getattr(model, name)!r} was set on a model fitted with {name}="
                f"{fitted[name]!r}, and {name} cannot change after fitting (only "
                f"{', '.join(LEARNING_KNOBS)} can): set it back, or call fit to start over with it")
    model.params_ = model._params(model.n_context_)
    model._applied_params = current


def set_learning_params(model, **params):
    """Sets ``params`` (only ``LEARNING_KNOBS``) on a fitted ``model`` for what follows.

    Parameters
    ----------
    model : XCSF
        A fitted model.
    **params
        New values of learning knobs.

    Returns
    -------
    XCSF
        ``model``, which the model file then records with the new values.

    Raises
    ------
    ValueError
        Naming another parameter or a value out of range (the model is left as it was).
    """
    model._check_fitted()
    other = sorted(set(params) - set(LEARNING_KNOBS))
    if other:
        raise ValueError(f"set_learning_params changes only {', '.join(LEARNING_KNOBS)}; not {other}")
    old = {k: getattr(model, k) for k in params}
    model.set_params(**params)
    try:
        apply_params(model)
    except ValueError:
        model.set_params(**old)
        raise
    return model
