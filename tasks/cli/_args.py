"""What the command lines share: argument types, the parser, and one error style.

Every bad input or failure ends with one line ``<prog>: error: <what is wrong>`` on stderr and exit
status 2; Ctrl-C ends with ``<prog>: interrupted`` and 130; every warning is one line
``<prog>: WARNING: <what>`` (``tasks.logs.log_as``). ``XCSF_ARM_DEBUG=1`` shows the traceback
of an unexpected error instead.
"""
from __future__ import annotations

import argparse
import os
import sys
from typing import Callable

from tasks.logs import log_as

__all__ = ["EXIT_ERROR", "EXIT_INTERRUPTED", "UsageError", "Problems", "Parser", "integer", "positive", "border",
           "add_plant_options", "plant_kwargs", "plant_meta",
           "compaction_iteration",
           "add_compaction_options", "renamed_option", "arm_file", "degrees", "add_arm_option", "run_command"]

EXIT_ERROR = 2
EXIT_INTERRUPTED = 130


class UsageError(Exception):
    """Bad input found after parsing (one line for the user)."""


class Parser(argparse.ArgumentParser):
    """argparse that reports errors as ``UsageError`` (one line) and never exits by itself on bad input."""

    def error(self, message):  # noqa: D401 - argparse API
        raise UsageError(message)


def integer(name: str, minimum: int):
    """An argparse type: an integer >= ``minimum``; the message names ``name``."""
    def parse(text):
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be an integer, got {text!r}") from None
        if v < minimum:
            raise argparse.ArgumentTypeError(f"{name} must be >= {minimum}, got {v}")
        return v
    parse.__name__ = name
    return parse


def positive(name: str):
    """An argparse type: a positive finite number; the message names ``name``."""
    def parse(text):
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number, got {text!r}") from None
        if not (v > 0 and v < float("inf")):
            raise argparse.ArgumentTypeError(f"{name} must be a positive number, got {text}")
        return v
    parse.__name__ = name
    return parse


def add_plant_options(parser, max_steps: bool = True) -> None:
    """The plant options every command that moves the arm shares: ``--plant``, the continuous plant's
    ``--control-rate`` and ``--time-limit`` (``tasks.plant_modes``, ``tasks.reaching``'s rules in time),
    and the step budget ``--max-steps`` of the other plants."""
    from tasks.plant_modes import DEFAULT_CONTROL_RATE_HZ, PLANT_MODES

    parser.add_argument("--plant", choices=PLANT_MODES, default="kinematic",
                        help="kinematic (the paper's: postures placed), dynamic (the arm settles after each step) "
                             "or continuous (the controller at --control-rate while MuJoCo integrates; rules in time)")
    parser.add_argument("--control-rate", type=positive("control-rate"), default=DEFAULT_CONTROL_RATE_HZ,
                        metavar="HZ", help=f"the continuous plant's control rate (default {DEFAULT_CONTROL_RATE_HZ:g})")
    parser.add_argument("--time-limit", type=positive("time-limit"), default=10.0, metavar="S",
                        help="the continuous plant's time limit per test, simulated seconds (default 10)")
    if max_steps:
        parser.add_argument("--max-steps", type=integer("max-steps", 1), default=1000,
                            help="the step budget per test of the kinematic and dynamic plants (default 1000)")


def plant_kwargs(args) -> dict:
    """What ``add_plant_options`` parsed, as ``run_suite`` takes it."""
    return {"plant_mode": args.plant, "control_rate": args.control_rate, "time_limit_s": args.time_limit}


def plant_meta(args) -> dict:
    """What a results file records of the plant."""
    meta = {"plant": args.plant}
    if args.plant == "continuous":
        meta.update(control_rate_hz=args.control_rate, time_limit_s=args.time_limit)
    return meta


def border(text):
    """An argparse type: a train/test border, a fraction of each joint range in [0, 0.5)."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"border must be a number, got {text!r}") from None
    if not 0.0 <= v < 0.5:
        raise argparse.ArgumentTypeError(f"border must be a fraction in [0, 0.5), got {text}")
    return v


def compaction_iteration(text):
    """An argparse type: the iteration at which compaction starts, or none/never/off."""
    if text.lower() in ("none", "never", "off"):
        return None
    return integer("compaction iteration", 0)(text)


def _compaction_kind(text):
    """An argparse type: a compaction kind (``xcsf.XCSF``'s ``compaction``); a number is the old
    spelling of the iteration, refused with the new one."""
    from xcsf.estimator import COMPACTION_KINDS

    if text.lower() in ("none", "never", "off") or text.strip().lstrip("-").isdigit():
        raise argparse.ArgumentTypeError(f"--compaction takes the compaction kind ({', '.join(COMPACTION_KINDS)}), "
                                         f"as XCSF(compaction=...) does; the iteration at which it starts is "
                                         f"--compaction-iteration {text}")
    if text not in COMPACTION_KINDS:
        raise argparse.ArgumentTypeError(f"unknown compaction kind {text!r}; choose from {', '.join(COMPACTION_KINDS)}")
    return text


def add_compaction_options(parser, iteration_default=None, iterations: bool = False) -> None:
    """``--compaction KIND`` and ``--compaction-iteration N`` (``iterations``: one or more, one per
    run length), the names of ``xcsf.XCSF``'s parameters; the old spellings refused by name."""
    parser.add_argument("--compaction", type=_compaction_kind, default=None, metavar="KIND",
                        help="the compaction kind (XCSF's compaction=; default its default, 'matching')")
    parser.add_argument("--compaction-iteration", type=compaction_iteration, default=iteration_default,
                        nargs="+" if iterations else None, metavar="N",
                        help="iteration at which compaction starts, or 'none' (XCSF's compaction_iteration=; "
                             f"default {iteration_default if iteration_default is not None else 'none'})")
    renamed_option(parser, "--compaction-kind", "--compaction")


class _Renamed(argparse.Action):
    def __init__(self, option_strings, dest, new=None, **kwargs):
        self.new = new
        super().__init__(option_strings, dest, nargs="?", help=argparse.SUPPRESS, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None):
        raise UsageError(f"{option_string} is now {self.new}")


def renamed_option(parser, old: str, new: str) -> None:
    """An option that was renamed: using it is refused with a message naming the new spelling."""
    parser.add_argument(old, action=_Renamed, new=new, dest=f"_renamed_{old.strip('-').replace('-', '_')}",
                        default=None)


def arm_file(text):
    """An argparse type: an arm's MJCF file, a path or a named arm (``tasks.arm_spec.named_arm``:
    a shipped arm, ``dm_control:reacher``, ...); the arm itself is read once the hand and joints
    are known (``tasks.cli._inputs.arm_for``)."""
    from tasks.arm_spec import ArmFileError
    from tasks.arms import named_arm

    try:
        return named_arm(text)
    except ArmFileError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def _joint_list(text):
    names = [t.strip() for t in text.split(",")]
    if not all(names):
        raise argparse.ArgumentTypeError(f"--joints takes comma-separated joint names, got {text!r}")
    return names


def _joint_range(text):
    from tasks.arm_spec import parse_joint_range

    try:
        return parse_joint_range(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def add_arm_option(parser, default_text: str = "the paper's planar arm, models/planar_arm.xml") -> None:
    """The options every arm command shares: ``--arm`` (the MJCF file), and what of it is the arm
    (``add_arm_choices``)."""
    from tasks.arms import FOREIGN_ARMS

    parser.add_argument("--arm", type=arm_file, default=None, metavar="FILE.xml",
                        help=f"the arm: any MJCF file (docs/arms.md), a shipped arm (arm_4dof, arm_7dof) or "
                             f"another project's ({', '.join(FOREIGN_ARMS)}); default {default_text}")
    add_arm_choices(parser)


def add_arm_choices(parser) -> None:
    """What of an arm's file is the arm: ``--hand``, ``--joints``, ``--joint-range`` (``tasks.arm_spec``)."""
    parser.add_argument("--hand", default=None, metavar="NAME",
                        help="the hand point: a site or a body of the arm's file (default: a site named 'hand', "
                             "else the end of the arm's chain)")
    parser.add_argument("--joints", type=_joint_list, default=None, metavar="NAME,...",
                        help="the arm's joints (default: the hinges from the world down to the hand)")
    parser.add_argument("--joint-range", type=_joint_range, action="append", default=None, metavar="NAME=LO:HI",
                        help="a joint's range in degrees (repeatable; an unlimited hinge's default is -180:180)")


def degrees(text):
    """An argparse type: comma-separated joint angles in degrees, e.g. ``30,60,45``."""
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated angles in degrees, got {text!r}") from None
    if not all(v == v and abs(v) != float("inf") for v in values):
        raise argparse.ArgumentTypeError(f"angles must be finite numbers, got {text!r}")
    return values


class Problems:
    """A command's refusals gathered, so that one message names them all (``check`` runs one check
    and keeps its message; ``refuse`` raises them as one ``UsageError``)."""

    def __init__(self):
        self.messages: list[str] = []

    def check(self, check: Callable, *args, **kwargs):
        """``check(*args, **kwargs)``'s value, or None with its refusal kept."""
        try:
            return check(*args, **kwargs)
        except (UsageError, ValueError, OSError) as e:
            message = _one_line(e)
            if message not in self.messages:
                self.messages.append(message)
            return None

    def refuse(self) -> None:
        if self.messages:
            raise UsageError("; ".join(self.messages))


def _one_line(msg) -> str:
    return " ".join(str(msg).split()) or "unknown error"


def fail(prog: str, msg) -> int:
    """Writes ``prog: error: msg`` (one line) to stderr; returns the error exit status."""
    sys.stderr.write(f"{prog}: error: {_one_line(msg)}\n")
    sys.stderr.flush()
    return EXIT_ERROR


def _caused_by_interrupt(e: BaseException) -> bool:
    """Whether a KeyboardInterrupt is among ``e``'s causes (``SystemError: <CPUDispatcher ...>
    returned a result with an exception set`` is how a Ctrl-C inside numba code arrives)."""
    seen = set()
    while e is not None and id(e) not in seen:
        if isinstance(e, KeyboardInterrupt):
            return True
        seen.add(id(e))
        e = e.__cause__ or e.__context__
    return False


def interrupted(prog: str, note: str = "") -> int:
    """Writes ``prog: interrupted`` (one line) to stderr; returns 130."""
    sys.stderr.write(f"{prog}: interrupted{note}\n")
    sys.stderr.flush()
    return EXIT_INTERRUPTED


def run_command(prog: str, parser: argparse.ArgumentParser, commands: dict[str, Callable], argv=None,
                interrupted_note: str = "") -> int:
    """Parses ``argv`` and runs ``commands[args.command](args)``, with the error style above and one
    format for warnings (``log_as``; ``-v``/``--verbose`` where the parser has it shows progress
    messages too)."""
    try:
        args = parser.parse_args(argv)
    except UsageError as e:
        return fail(prog, e)
    except SystemExit as e:  # --help
        return int(e.code or 0)
    if getattr(args, "command", None) is None:
        return fail(prog, f"a command is needed: one of {', '.join(commands)} (see {prog} --help)")
    log_as(prog, bool(getattr(args, "verbose", False)))
    try:
        return commands[args.command](args) or 0
    except KeyboardInterrupt:
        return interrupted(prog, interrupted_note)
    except SystemExit as e:  # a library's sys.exit: one line and the error status, not its code 1
        if e.code in (None, 0):
            return 0
        return fail(prog, e.code if isinstance(e.code, str) else f"exited with status {e.code}")
    except SystemError as e:
        if _caused_by_interrupt(e):  # Ctrl-C inside compiled (numba) code surfaces as SystemError
            return interrupted(prog, interrupted_note)
        if os.environ.get("XCSF_ARM_DEBUG"):
            raise
        return fail(prog, f"unexpected {type(e).__name__}: {e}")
    except (UsageError, ValueError, TypeError, OSError, RuntimeError, ImportError) as e:
        if os.environ.get("XCSF_ARM_DEBUG"):
            raise
        return fail(prog, e)
    except Exception as e:  # noqa: BLE001 - one line, never a traceback (XCSF_ARM_DEBUG=1 shows it)
        if os.environ.get("XCSF_ARM_DEBUG"):
            raise
        return fail(prog, f"unexpected {type(e).__name__}: {e}")
