"""scikit-learn's own estimator checks on XCSF (issue 6), where its conventions apply.

Checks that cannot apply (also listed in docs/API.md):

- ``check_do_not_raise_errors_in_init_or_set_params``: XCSF validates its parameters in
  ``__init__`` and ``set_params`` on purpose, so that an out-of-range value (negative N,
  eps0 <= 0, tau outside (0, 1]) is reported where it is written; scikit-learn prefers to defer
  validation to ``fit``.

scikit-learn itself skips ``check_array_api_input`` (unless SCIPY_ARRAY_API=1) and
``check_regressor_data_not_an_array`` when pandas is missing.
"""
import warnings

import pytest
import sklearn
from sklearn.utils.estimator_checks import parametrize_with_checks

from xcsf import XCSF

_SKLEARN = tuple(int(p) for p in sklearn.__version__.split(".")[:2])
if _SKLEARN < (1, 6):   # pragma: no cover - expected_failed_checks arrived in 1.6
    pytest.skip("these checks need scikit-learn >= 1.6", allow_module_level=True)

NOT_APPLICABLE = {
    "check_do_not_raise_errors_in_init_or_set_params":
        "XCSF validates parameters at construction and in set_params (issue 6: bad parameters are "
        "reported where they are written)",
}


def _expected_failed(estimator):
    return NOT_APPLICABLE


@parametrize_with_checks([XCSF(random_state=0)], expected_failed_checks=_expected_failed)
def test_scikit_learn_estimator_checks(estimator, check):
    with warnings.catch_warnings():
        # the not-applicable check warns once per parameter before it fails as expected
        warnings.filterwarnings("ignore", message=".*delay parameter validation.*")
        check(estimator)


def test_the_not_applicable_check_really_fails_for_the_documented_reason():
    with pytest.raises(ValueError, match="n_max=-1 is invalid"):
        XCSF(n_max=-1)
    with pytest.raises(ValueError, match="tau=0 is invalid"):
        XCSF().set_params(tau=0)
