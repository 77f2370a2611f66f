"""control.direct_inverse.LocalInverse: the command of learned local inverse maps (no XCSF here)."""

import numpy as np
import pytest

from control import NoLocalModel, PseudoInverse
from control.direct_inverse import LocalInverse
from control.methods import INVERSE, METHODS
from tests.control._arms import PAPER_RANGES as RANGES

# postures well inside the ranges and the analytic Jacobian of the paper's arm (limbs 1.4, 1.4, 0.8)
POSTURES = np.array([[0.0, 50.0, 50.0], [45.0, 75.0, 70.0], [100.0, 30.0, 100.0]])
LIMBS = np.array([1.4, 1.4, 0.8])


def jacobian(q_deg):
    phi = np.cumsum(np.radians(q_deg))
    dx, dy = -LIMBS * np.sin(phi), LIMBS * np.cos(phi)
    return np.stack([np.cumsum(dx[::-1])[::-1], np.cumsum(dy[::-1])[::-1]])


def good(q):
    J = jacobian(q)
    return dict(maps=np.linalg.pinv(J)[None], numerosity=np.ones(1), fitness=np.ones(1), posture_deg=q,
                hand=np.zeros(2), goal=np.array([0.3, -0.2]))


def call(controller, a):
    return controller(a["maps"], a["numerosity"], a["fitness"], a["posture_deg"], a["hand"], a["goal"])


@pytest.mark.parametrize("gain", [0.0, 2.0])
@pytest.mark.parametrize("q", POSTURES)
def test_exact_inverse_maps_give_the_undamped_pseudo_inverse_command(q, gain):
    # B = pinv(J): B d is pinv(J) d and I - B B^+ is pinv's null-space projector I - J^+ J
    args = good(q)
    u = call(LocalInverse(null_gain=gain, joint_ranges_deg=RANGES), args)
    ref = PseudoInverse(damping=0.0, null_gain=gain, joint_ranges_deg=RANGES)(jacobian(q)[None], np.ones(1),
                                                                              np.ones(1), q, args["hand"],
                                                     args["goal"])
    np.testing.assert_allclose(u, ref, rtol=1e-9, atol=1e-12)
    assert np.linalg.norm(u) == pytest.approx(1.8)


def test_mean_map_weights_by_fitness():
    B1, B2 = np.ones((3, 2)), 3 * np.ones((3, 2))
    mean = LocalInverse(joint_ranges_deg=RANGES).mean_map(np.stack([B1, B2]), np.array([5.0, 1.0]), np.array([1.0,
                                                                                                              3.0]))
    np.testing.assert_allclose(mean, 2.5 * np.ones((3, 2)))   # (1*1 + 3*3) / 4: fitness, not numerosity


def test_registry_has_the_inverse_kind():
    m = METHODS["inverse-xcsf"]
    assert m.needs == INVERSE and m.model_kind == "inverse" and m.needs_model
    assert {METHODS[n].model_kind for n in ("zero", "transpose", "pinv")} == {"forward"}
    assert METHODS["oracle"].model_kind is None and not METHODS["oracle"].needs_model


@pytest.mark.parametrize("field, value, word", [
    ("maps", np.zeros((1, 3)), "shape"),
    ("maps", np.full((1, 3, 2), np.nan), "NaN"),
    ("numerosity", np.ones(2), "numerosity"),
    ("fitness", -np.ones(1), "non-negative"),
    ("posture_deg", np.ones(4), "posture_deg"),
    ("goal", np.array([np.inf, 0.0]), "goal"),
    ("hand", np.zeros(3), "hand"),
])
def test_bad_input_raises_value_error_naming_it(field, value, word):
    with pytest.raises(ValueError, match=word):
        call(LocalInverse(joint_ranges_deg=RANGES), {**good(POSTURES[0]), field: value})


def test_empty_match_set_and_locked_joints_are_refused():
    with pytest.raises(NoLocalModel):
        call(LocalInverse(joint_ranges_deg=RANGES), {**good(POSTURES[0]), "maps": np.zeros((0, 3, 2)),
                                                     "numerosity": np.zeros(0),
                              "fitness": np.zeros(0)})
    with pytest.raises(ValueError, match="cannot hold joints still"):
        LocalInverse(locked_joints=(1,), joint_ranges_deg=RANGES)
    with pytest.raises(ValueError, match="joint_ranges_deg"):
        call(LocalInverse(joint_ranges_deg=RANGES), {**good(POSTURES[0]), "maps": np.ones((1, 4, 2)),
                                                     "posture_deg": np.ones(4)})
