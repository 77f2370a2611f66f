"""What the commands read and write, in one place: the model a method needs, the arm a command runs
on (the model's own unless ``--arm`` says otherwise), a saved suite run's records, a suite run with
its table, the files a command reads (``input_files``) and the one check of its outputs
(``out_file``, ``out_folder``: writable, and never one of those inputs). Each refusal is a
``UsageError`` or a ``ValueError``/``OSError`` naming the problem, one line."""
from __future__ import annotations

import os
import sys

from tasks.cli._args import UsageError

__all__ = ["load_model_for", "arm_for", "records_from_results", "postures_of", "run_tests", "input_files",
           "out_file", "out_folder"]


def input_files(args, arm=None, suite: bool = False) -> list[tuple[str, object]]:
    """The files a command reads, as (option, path) pairs for ``out_file`` and ``out_folder``: every
    ``--model``, ``--tests``, ``--results``, the arm's MJCF file (``arm``, an ``ArmSpec`` once read
    (``arm_for``); else ``--arm``'s; else the paper's arm), and with ``suite`` (the command runs an
    arm's standard suite, no ``--tests``) the committed suite file it reads (``suite_file``)."""
    from tasks import paper_arm  # (not MuJoCo: a render picks its GL backend after this)

    files: list[tuple[str, object]] = []
    models = getattr(args, "model", None)
    for path in ([models] if isinstance(models, (str, os.PathLike)) else models or []):
        files.append(("--model", path))
    for option in ("tests", "results"):
        if getattr(args, option, None):
            files.append((f"--{option}", getattr(args, option)))
    given = getattr(args, "arm", None)
    if arm is not None:
        arm_path = arm.path
    elif isinstance(given, tuple):
        arm_path = given[0]
    elif given is not None and hasattr(given, "path"):
        arm_path = given.path
    else:
        arm_path = paper_arm.MODEL_PATH
    if arm_path is not None:
        files.append(("--arm" if given is not None else "the arm's file", arm_path))
        if suite and not getattr(args, "tests", None):
            from tasks.suites import suite_file

            if suite_file(arm_path).is_file():
                files.append(("the arm's suite", suite_file(arm_path)))
    return files


def out_file(path, what: str = "--out", stdout: bool = False, reserved=(), inputs=()):
    """The one check of an output file, before any work (``xcsf._files.check_output_file``): writable,
    not a folder or a device, and not the same file as one of ``inputs`` (``input_files``)."""
    from xcsf._files import check_output_file

    return check_output_file(path, what, stdout=stdout, reserved_suffixes=reserved, inputs=inputs)


def out_folder(path, what: str = "--out", writes=(), inputs=()):
    """The one check of an output folder, before any work (``xcsf._files.check_output_folder``): the
    files ``writes`` (names or patterns) the command writes there are none of ``inputs``."""
    from xcsf._files import check_output_folder

    return check_output_folder(path, what, writes=writes, inputs=inputs)


def load_model_for(path, method: str | None = None):
    """The model file ``path`` as ``method`` needs it: a method on the true Jacobian needs none (None
    without a path); a method on a learned model needs one of its kind (the other kind refused by
    name); without a method, a forward model (what the pictures draw)."""
    from tasks.methods import get_method, needs_model_message

    m = get_method(method) if method is not None else None
    if m is not None and not m.needs_model and not path:
        return None
    if not path:
        raise UsageError(needs_model_message(m))
    from tasks.learned import load_model

    try:
        return load_model(path, "forward" if m is None else m.model_kind)
    except (ValueError, OSError) as e:  # ModelLoadError is a ValueError
        raise UsageError(f"cannot load model: {e}") from None


def arm_for(args, model=None, meta: dict | None = None):
    """The arm a command runs on, an ``ArmSpec`` (None: the paper's arm): ``--arm`` read with
    ``--hand``, ``--joints`` and ``--joint-range``, and checked against the model where one is given
    (a model is refused on an arm it was not trained on); else the arm the model was trained on; else
    the arm a results file's ``meta`` names; else the paper's."""
    from tasks.arm_spec import ArmSpec

    arm, hand, joints = getattr(args, "arm", None), getattr(args, "hand", None), getattr(args, "joints", None)
    ranges = dict(getattr(args, "joint_range", None) or ())
    if arm is None:
        if hand is not None or joints is not None or ranges:
            raise UsageError("--hand, --joints and --joint-range choose the arm of --arm (a model's arm is the one "
                             "it was trained on)")
        if model is not None:
            spec = model.arm()
            if spec is None:
                raise UsageError(f"the model's arm file {model.arm_record['file']} is not there: give the arm with "
                                 "--arm")
            return spec
        name = (meta or {}).get("arm")
        if name and name != "planar_arm.xml":
            from tasks.cli._args import arm_file

            path, defaults = arm_file(name)
            choices = (meta or {}).get("arm_choices") or defaults
            return ArmSpec.from_mjcf(path, choices.get("hand"), choices.get("joints"))
        return None
    path, defaults = arm
    spec = ArmSpec.from_mjcf(path, hand if hand is not None else defaults.get("hand"),
                             joints if joints is not None else defaults.get("joints"), ranges)
    for name in spec.unlimited:
        if name not in ranges:
            import logging

            logging.getLogger("tasks.cli").warning("joint %r of %s is unlimited: it gets the range [-180, 180] degrees "
                                                   "(--joint-range %s=LO:HI for another)", name, spec.path.name, name)
    if model is not None:
        model.check_arm(spec)
    return spec


def records_from_results(path, indices=None) -> tuple[list, str | None, dict]:
    """(records, method, meta) of a results file (``tasks.results.save_results``), the records
    ``indices`` only where given."""
    from tasks import results

    try:
        data = results.load_results(path)
    except ValueError as e:
        raise UsageError(str(e)) from None
    records = list(data.get("tests") or [])
    meta = data.get("meta") or {}
    if indices:
        by_index = {int(r["index"]): r for r in records}
        missing = [i for i in indices if i not in by_index]
        if missing:
            raise UsageError(f"{path}: has no test {missing[0]}")
        records = [by_index[i] for i in dict.fromkeys(indices)]
    if not records:
        raise UsageError(f"{path}: no test records")
    return records, data.get("summary", {}).get("method"), meta


def postures_of(record) -> list:
    """A test record's joint-angle trajectory."""
    for key in ("postures", "trajectory_deg", "trajectory"):
        if key in record:
            return record[key]
    raise UsageError(f"test record {record.get('index')} has no joint-angle trajectory ('postures')")


def run_tests(method: str, tests, model, plant: str | dict, max_steps: int, arm=None, stream=None):
    """``run_suite`` of the tests with its table on ``stream`` (default stdout); (summary, records).
    ``plant``: a plant mode, or ``_args.plant_kwargs`` of a command's options."""
    from tasks import closed_loop, results

    stream = stream or sys.stdout
    plant = plant if isinstance(plant, dict) else {"plant_mode": plant}
    try:
        summary, records = closed_loop.run_suite(model, method, tests, max_steps=max_steps, arm=arm, **plant)
    except (ValueError, TypeError) as e:
        raise UsageError(str(e)) from None
    stream.write(results.format_table([summary]) + "\n")
    stream.flush()
    return summary, records


def arm_name(arm) -> str:
    """How records and tables name an arm: its file's name as a record names it (the paper's for None)."""
    from tasks.arms import arm_name_of

    return "planar_arm.xml" if arm is None else arm_name_of(arm.path)


def arm_meta(arm) -> dict:
    """What a results file records of the arm: its name, the hand point, the success radius, the
    choices it was read with (so that a render of the results finds the same arm)."""
    from tasks.physics import arm_spec
    from tasks.reach_tests import success_radius

    spec = arm_spec(arm)
    return {"arm": arm_name(arm), "hand": str(spec.hand), "success_radius": success_radius(spec),
            "arm_choices": {"hand": spec.chosen_hand, "joints": spec.chosen_joints and list(spec.chosen_joints)}}
