"""``xcsf-arm arm FILE [--hand NAME] [--joints A,B] [--joint-range NAME=LO:HI]``: what the testbed
reads from an arm's MJCF file, before anything is trained on it: the joints and their ranges, the
hand point and how it was found, the hand space (the plane and its basis, or 3-D), the reach, the
success radius and the error threshold the defaults scale to it, the file's actuators and what the
simulated plant drives with them, the degrees of freedom held, and what the testbed adds at load
time. Exit 0; a file whose arm cannot be read lists every problem in one line and exits 2."""
from __future__ import annotations

import sys

from tasks.cli._args import add_arm_choices, arm_file

__all__ = ["add_arm_parser", "cmd_arm", "describe"]


def add_arm_parser(sub) -> None:
    p = sub.add_parser("arm", help="what the testbed reads from an arm's MJCF file (joints, hand, plane, actuators)",
                       description=__doc__.split("\n\n")[0])
    from tasks.arms import FOREIGN_ARMS

    p.add_argument("file", type=arm_file, metavar="FILE.xml",
                   help=f"an MJCF file, a shipped arm (arm_4dof, ...) or another project's ({', '.join(FOREIGN_ARMS)})")
    add_arm_choices(p)


def describe(spec, loaded=None) -> str:
    """The lines ``xcsf-arm arm`` prints of an arm (``ArmSpec``) and, where given, of it as loaded."""
    from tasks.drive import DriveError, ServoDrive, drive_class
    from tasks.reach_tests import SUCCESS_RADIUS
    from tasks.training import PAPER_EPS0

    rows = [("file", str(spec.path)), ("digest", f"sha256 {spec.digest}")]
    ranges = ", ".join(f"{n} [{lo:g}, {hi:g}]" + (" (unlimited in the file)" if n in spec.unlimited else "")
                       for n, (lo, hi) in zip(spec.joint_names, spec.ranges_deg))
    rows.append(("joints", f"{spec.n_joints}: {ranges}"))
    rows.append(("hand", f"{spec.hand}" + ("" if spec.chosen_hand is None else " (as chosen)")))
    if spec.hand_dims == 2:
        basis = "; ".join(f"{name} = ({', '.join(f'{c:.6g}' for c in row)})"
                          for name, row in zip(("u", "v"), spec.plane_basis))
        rows.append(("space", f"planar: every hinge's axis parallel, goals {spec.goal_names()} (basis {basis})"))
    else:
        rows.append(("space", "3-D: goals [x, y, z]"))
    radius, eps0 = spec.scaled(SUCCESS_RADIUS), spec.scaled(PAPER_EPS0)
    rows.append(("reach", f"{spec.reach:.6g} (limbs {', '.join(f'{x:.4g}' for x in spec.limb_lengths)})"))
    rows.append(("defaults", f"success radius {radius:g}, eps0 {eps0:g} (the paper's {SUCCESS_RADIUS:g} and "
                             f"{PAPER_EPS0:g} scaled by reach {spec.reach:.4g} / 3.6)"))
    acts = ", ".join(f"{n}: {a[0]} {a[1]!r}" if a else f"{n}: none" for n, a in zip(spec.joint_names, spec.actuators))
    rows.append(("actuators", acts))
    try:
        rows.append(("dynamic", "the file's position servos" if drive_class(spec) is ServoDrive else
                     "the file's motors through PD with gravity compensation (tasks.drive)"))
    except DriveError as e:
        rows.append(("dynamic", f"cannot drive it: {e}"))
    rows.append(("held", ", ".join(spec.held_joints) or "none (every joint is the arm's)"))
    if loaded is not None:
        rows.append(("adds", "; ".join(loaded.added) or "nothing (the file has a goal marker, a camera and a light)"))
    if spec.controller_damping is not None:
        rows.append(("damping", f"{spec.controller_damping:g} (the file's controller_damping)"))
    width = max(len(k) for k, _ in rows)
    return "\n".join([spec.describe()] + [f"  {k:<{width}}  {v}" for k, v in rows])


def cmd_arm(a) -> int:
    from tasks.arm_spec import ArmSpec
    from tasks.loaded_arm import load_arm

    path, defaults = a.file
    ranges = dict(a.joint_range or ())
    spec = ArmSpec.from_mjcf(path, a.hand if a.hand is not None else defaults.get("hand"),
                             a.joints if a.joints is not None else defaults.get("joints"), ranges)
    sys.stdout.write(describe(spec, load_arm(spec)) + "\n")
    return 0
