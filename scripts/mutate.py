"""Mutation run: plausible one-line bugs across xcsf/, control/ and tasks/, each applied alone to a
temporary copy of the tree (never to the tree itself), with the tests that should catch it.

    python scripts/mutate.py                 # every mutant (CPU heavy: numba recompiles a kernel
                                             # module after each kernel mutant, 1-3 min each)
    python scripts/mutate.py --only M07 M12  # some
    python scripts/mutate.py --list          # the mutants and whether each applies to this tree,
                                             # without running anything (exit 1 if one does not)

Prints a table: mutant, file, the bug, caught by which test (the first that failed) or SURVIVED,
seconds; and the share caught. Exit status 0 (a survivor is a finding, not an error).
"""
from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: (id, file, original line fragment (unique in the file), mutated fragment, what the bug is, tests)
MUTANTS = [
    ("M01", "xcsf/learning.py", "alpha * (eps0 / e) ** nu", "alpha * (eps0 / e)",
     "accuracy ignores nu", ["tests/test_issue15_misses.py", "tests/xcsf/test_xcsf_mechanisms.py"]),
    ("M02", "xcsf/learning.py", "kap = 1.0 if e <= eps0", "kap = 1.0 if e < eps0",
     "accuracy 1 only strictly below eps0", ["tests/xcsf/test_xcsf_mechanisms.py", "tests/xcsf/test_xcsf_kernels.py"]),
    ("M03", "xcsf/evolution.py", "return pop.experience[parent] > prm.theta_sub and pop.error[parent] < prm.eps0",
     "return pop.experience[parent] > prm.theta_sub or pop.error[parent] < prm.eps0",
     "subsumption by an inexperienced or inaccurate parent", ["tests/test_issue15_misses.py", "tests/xcsf"]),
    ("M04", "xcsf/evolution.py", "                pop.numerosity[parent] += 1\n",
     "                pop.numerosity[parent] += 2\n", "subsumption adds two micro-classifiers",
     ["tests/test_issue15_misses.py", "tests/xcsf"]),
    ("M05", "xcsf/conditions.py", "    tol = 1e-9\n", "    tol = 1e-2\n",
     "containment tolerance too loose", ["tests/xcsf/test_xcsf_kernels.py", "tests/xcsf/test_xcsf_mechanisms.py"]),
    ("M06", "xcsf/io.py", 'if header["digest"] != content_digest(header, data):', "if False:",
     "digest never checked", ["tests/tasks/test_model_file.py", "tests/xcsf/test_reliability.py"]),
    ("M07", "xcsf/estimator.py", "order = self.rng_.permutation(n)[:n_iter]", "order = np.arange(n)[:n_iter]",
     "fit learns the rows in file order", ["tests/xcsf/test_xcsf_estimator.py", "tests/xcsf"]),
    ("M08", "xcsf/estimator.py", 'np.concatenate(pending) if pending else np.zeros(0)}',
     'np.concatenate(pending)[1:] if pending else np.zeros(0)}',
     "checkpoint drops a pending error", ["tests/test_issue15_misses.py", "tests/xcsf/test_reliability.py"]),
    ("M09", "xcsf/_validation.py", "(hi > 1.0 + RANGE_TOLERANCE)", "(hi > 2.0)",
     "range warning only far above the range", ["tests/xcsf/test_concurrency_and_range.py"]),
    ("M10", "xcsf/_concurrency.py", "    if not wait:\n", "    if False:\n",
     "a second learner waits instead of being refused",
     ["tests/xcsf/test_concurrency_and_range.py"]),
    ("M11", "xcsf/_files.py", "    except ProcessLookupError:\n        return False",
     "    except ProcessLookupError:\n        return True",
     "temporaries of dead writers never cleaned", ["tests/tasks/test_outputs.py"]),
    ("M12", "xcsf/_files.py", "target = Path(os.path.realpath(path)) if path.is_symlink() else path", "target = path",
     "a symlink is replaced by a file", ["tests/tasks/test_outputs.py"]),
    ("M13", "control/_kernels.py", "    f = step / size\n", "    f = step / (size + 1e-3)\n",
     "commands shorter than the step", ["tests/control"]),
    ("M14", "control/_kernels.py", "            w = num[i] / total\n            x0 += w",
     "            w = 1.0 / total\n            x0 += w", "zero-joint inversion ignores numerosity", ["tests/control"]),
    ("M15", "control/_kernels.py", "            z[j] = -(s * s * s)\n", "            z[j] = -(s * s)\n",
     "joint-limit avoidance gradient loses its sign", ["tests/control"]),
    ("M16", "tasks/episodes.py", "MAX_ACTION_DEG = 1.8\n", "MAX_ACTION_DEG = 1.6\n",
     "the task clips actions at 1.6 degrees", ["tests/tasks/test_reaching_task.py", "tests/tasks/test_closed_loop.py"]),
    ("M17", "tasks/closed_loop.py",
     "        physics.set_control_rate(control_rate)\n    context = arm_context(physics, locked_joints, radius)\n",
     "        physics.set_control_rate(control_rate)\n"
     "    context = arm_context(physics, locked_joints, 0.06 if radius is None else radius)\n",
     "suite runner's default radius 0.06", ["tests/test_issue15_misses.py", "tests/tasks/test_closed_loop.py"]),
    ("M18", "tasks/episodes.py", "self.still[rows] = np.where(moved < STILL_DEG, self.still[rows] + 1, 0)",
     "self.still[rows] = np.where(moved < STILL_DEG, self.still[rows] + 1, self.still[rows])",
     "the episode's still count never resets", ["tests/tasks/test_closed_loop.py"]),
    ("M19", "tasks/episodes.py", "STALL_STEPS = 3\n", "STALL_STEPS = 4\n", "stall after 4 still steps",
     ["tests/tasks/test_reaching_task.py", "tests/tasks/test_closed_loop.py"]),
    ("M20", "tasks/episodes.py", 'np.where(distance <= success_radius, "reached"',
     'np.where(distance < success_radius, "reached"',
     "reached only strictly inside the radius", ["tests/tasks/test_reaching_task.py",
                                                 "tests/tasks/test_closed_loop.py"]),
    ("M21", "tasks/tests_file.py", "too_far = r > reach + 1e-9", "too_far = r > reach + 0.1",
     "goals beyond reach accepted", ["tests/tasks/test_reaching_task.py", "tests/tasks/test_big_runs.py"]),
    ("M22", "tasks/metrics.py", "travelled = float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())",
     "travelled = float(np.abs(np.diff(path, axis=0)).sum())", "path length in L1", ["tests/tasks/test_metrics.py"]),
    ("M23", "tasks/learned/base.py", "self._per_radian = 1.0 / math.radians(self.joint_scale_deg)",
     "self._per_radian = 1.0 / self.joint_scale_deg", "Jacobian per degree, not per radian",
     ["tests/tasks/test_forward_model.py"]),
    ("M24", "tasks/learned/record.py", "if n_iter is not None and n_iter != model.n_iter_:", "if False:",
     "a sidecar of another run accepted", ["tests/tasks/test_model_file.py"]),
    ("M25", "tasks/training.py", "n = min(chunk - t % chunk, n_iter - done)", "n = min(chunk, n_iter - done)",
     "sample blocks depend on how training is split", ["tests/tasks/test_forward_model.py"]),
    ("M26", "tasks/reachability.py", "            active = active[best[active] > stop]\n",
     "            active = active[best[active] > stop * 4]\n",
     "reachability stops refining at twice the radius", ["tests/tasks/test_big_runs.py",
                                                         "tests/tasks/test_reaching_task.py"]),
    ("M27", "tasks/cli/_args.py", "EXIT_ERROR = 2\n", "EXIT_ERROR = 1\n", "errors exit 1",
     ["tests/tasks/test_cli.py", "tests/tasks/test_outputs.py"]),
    ("M28", "tasks/cli/main.py",
     "    out = problems.check(out_file, a.out, stdout=True, inputs=inputs)  # None: the JSON goes to stdout\n",
     "    out = problems.check(out_file, a.out, stdout=True, inputs=inputs) if False else None\n",
     "reach writes to stdout whatever --out says",
     ["tests/tasks/test_outputs.py", "tests/tasks/test_cli.py"]),
    ("M29", "tasks/learned/inverse.py", "self._to_maps = math.radians(self.joint_scale_deg) / self.hand_scale",
     "self._to_maps = self.joint_scale_deg / self.hand_scale", "inverse maps per degree, not per radian",
     ["tests/tasks/test_inverse_model.py"]),
    ("M30", "control/direct_inverse.py", "null = np.eye(n) - mean @ np.linalg.pinv(mean)",
     "null = np.eye(n) - mean @ mean.T",
     "inverse's null-space projector without the pseudo-inverse", ["tests/control/test_direct_inverse.py"]),
    ("M31", "control/direct_inverse.py", "w = fit if fit.sum() > 0 else num", "w = num",
     "inverse maps averaged by numerosity", ["tests/control/test_direct_inverse.py"]),
    ("M32", "tasks/learned/record.py",
     'return "inverse" if isinstance(entry, dict) and entry.get("format") == INVERSE_FORMAT else "forward"',
     'return "forward"', "an inverse model file read as a forward one", ["tests/tasks/test_inverse_model.py"]),
    ("M33", "tasks/learned/inverse.py", "return hand_change / self.hand_scale, joint_change_deg / self.joint_scale_deg",
     "return hand_change / self.joint_scale_deg, joint_change_deg / self.joint_scale_deg",
     "inverse model's hand input divided by the joint scale", ["tests/tasks/test_inverse_model.py"]),
    ("M34", "tasks/feeds.py", "    if isinstance(model, wanted):\n", "    if isinstance(model, ArmModel):\n",
     "a model of the wrong kind reaches the loop", ["tests/tasks/test_inverse_model.py"]),
    ("M35", "tasks/training.py", "eps0 = INVERSE_EPS0 if inverse else physics.spec.scaled(PAPER_EPS0)",
     "eps0 = physics.spec.scaled(PAPER_EPS0)", "the inverse model gets the forward model's eps0",
     ["tests/tasks/test_inverse_model.py"]),
    ("M36", "control/direct_inverse.py", "u = u + self.null_gain * np.linalg.norm(u) * (null @ z)",
     "u = u + self.null_gain * (null @ z)", "inverse's null-space term not scaled by the task term",
     ["tests/control/test_direct_inverse.py"]),
    # issue 26: the five survivors of the outside mutation run (M37-M42; the hand check as it is now)
    ("M37", "tasks/arm_spec.py", "        elif name not in on_chain:\n", "        elif name not in tree.joint_id:\n",
     "--joints may name a joint off the chain to the hand", ["tests/tasks/test_arm_spec.py"]),
    ("M38", "tasks/arm_spec.py", "last = int(m.jnt_bodyid[joints[-1]])", "last = int(m.jnt_bodyid[joints[0]])",
     "hinges through the hand looked for on the first joint's body", ["tests/tasks/test_arm_spec.py"]),
    ("M39", "tasks/episodes.py", "            change[:, list(self.rules.locked)] = 0.0  # the task never moves",
     "            pass  # the task never moves", "the task leaves locked joints to the controller",
     ["tests/tasks/test_any_arm.py"]),
    ("M40", "control/planning.py", "end = int(np.flatnonzero(close)[np.argmin(dist[close])])",
     "end = int(np.flatnonzero(close)[np.argmin(err[close])])", "plan ends at the nearest node, not the cheapest",
     ["tests/control/test_planning.py"]),
    ("M41", "control/planned.py", "if (np.linalg.norm(expected - hand) > self.drift_tolerance",
     "if (np.linalg.norm(expected - goal) > self.drift_tolerance", "drift measured against the goal",
     ["tests/control/test_planning.py"]),
    ("M42", "tasks/planning.py", "    return np.swapaxes(rotation, 1, 2) / stretch[:, :, None]\n",
     "    return rotation / stretch[:, :, None]\n", "planner's ellipsoids with R instead of R^T",
     ["tests/tasks/test_planning.py"]),
    # issue 26: a round over what changed since the last one (arms, their files and drive, logs,
    # the population checks, the model file's state, set_params, and issue 26's own code)
    ("M43", "tasks/arm_spec.py", "        if len(names) > MAX_ARM_JOINTS:",
     "        if len(names) > MAX_ARM_JOINTS + 1:",
     "one joint more than the limit accepted", ["tests/tasks/test_foreign_arms.py"]),
    ("M44", "tasks/arm_spec.py", "        if HAND_SITE in self.site_id:\n", "        if False:\n",
     "a site named 'hand' not taken first", ["tests/tasks/test_arm_spec.py", "tests/tasks/test_foreign_arms.py"]),
    ("M45", "tasks/arm_spec.py", "            if name in ranges_given:\n", "            if False:\n",
     "--joint-range ignored", ["tests/tasks/test_arm_spec.py", "tests/tasks/test_foreign_arms.py"]),
    ("M46", "tasks/arm_spec.py", "UNLIMITED_RANGE_DEG = (-180.0, 180.0)", "UNLIMITED_RANGE_DEG = (-90.0, 90.0)",
     "an unlimited hinge gets [-90, 90]", ["tests/tasks/test_arm_spec.py", "tests/tasks/test_foreign_arms.py"]),
    ("M47", "tasks/arms.py", '"suite/manipulator.xml", {"hand": "pinch"}),', '"suite/manipulator.xml", {}),',
     "dm_control:manipulator read without its hand", ["tests/tasks/test_foreign_arms.py"]),
    ("M48", "tasks/arms.py", "        return path.name\n", "        return str(path)\n",
     "records name a shipped arm by its absolute path",
     ["tests/tasks/test_foreign_arms.py", "tests/tasks/test_any_arm.py", "tests/tasks/test_cli.py"]),
    ("M49", "tasks/loaded_arm.py", "    if goal is None:\n", "    if True:\n",
     "a goal marker added where the file has one", ["tests/tasks/test_foreign_arms.py", "tests/tasks/test_arm.py"]),
    ("M50", "tasks/loaded_arm.py", "    if model.nlight == 0:\n", "    if model.nlight < 0:\n",
     "no light added to a file without one", ["tests/tasks/test_foreign_arms.py", "tests/tasks/test_render_3d.py"]),
    ("M51", "tasks/drive.py", "               + data.qfrc_bias[self.dofadr] - data.qfrc_gravcomp[self.dofadr])",
     "               + 0.0)",
     "motors without gravity compensation", ["tests/tasks/test_foreign_arms.py", "tests/tasks/test_arm.py"]),
    ("M52", "tasks/drive.py", "data.ctrl[self.ids] = np.clip(tau / self.gain, self.low, self.high)",
     "data.ctrl[self.ids] = tau / self.gain", "motors beyond their control range",
     ["tests/tasks/test_foreign_arms.py", "tests/tasks/test_arm.py"]),
    ("M53", "tasks/drive.py", "self.w = min(2.0 * math.pi * NATURAL_HZ, 0.25 / float(model.opt.timestep))",
     "self.w = 2.0 * math.pi * NATURAL_HZ", "motor loop frequency not bounded by the time step",
     ["tests/tasks/test_foreign_arms.py", "tests/tasks/test_arm.py", "tests/tasks/test_continuous.py"]),
    ("M54", "tasks/physics.py", "            stuck = stuck + 1 if last_error - error < STALL_PROGRESS * tol else 0\n",
     "            stuck = stuck + 1\n", "a settling arm counted as stuck while it closes in",
     ["tests/tasks/test_arm.py", "tests/tasks/test_arm_spec.py"]),
    ("M55", "tasks/physics.py", "            if stuck >= STALL_CHECKS:\n",
     "            if stuck >= 100 * STALL_CHECKS:\n",
     "a blocked arm settles for the whole step budget", ["tests/tasks/test_arm.py"]),
    ("M56", "tasks/physics.py", 'if plant_mode != "kinematic" and self.drive is None:',
     'if False:', "an arm without actuators let into the dynamic plant",
     ["tests/tasks/test_foreign_arms.py", "tests/tasks/test_cli.py"]),
    ("M57", "tasks/logs.py", "    root.setLevel(logging.INFO if verbose else logging.WARNING)\n",
     "    root.setLevel(logging.INFO)\n", "progress messages printed without --verbose",
     ["tests/tasks/test_foreign_arms.py", "tests/tasks/test_cli.py"]),
    ("M58", "tasks/logs.py", 'f"{category.__name__}: {message}"', 'f"{message}"', "warnings lose their category",
     ["tests/tasks/test_foreign_arms.py"]),
    ("M59", "xcsf/population_checks.py", "    if n_micro != total or n_micro > n_max + 1:",
     "    if n_micro > n_max + 1:", "the micro count not checked against the numerosities",
     ["tests/xcsf/test_population_checks.py"]),
    ("M60", "xcsf/population_checks.py", '(live["angle"] >= 0) & (live["angle"] <= 2 * math.pi)',
     '(live["angle"] >= 0)', "angles beyond 2 pi accepted", ["tests/xcsf/test_population_checks.py"]),
    ("M61", "xcsf/population_checks.py", "(ts >= 0) & (ts <= n_iter) & (ts == np.floor(ts))",
     "(ts >= 0) & (ts <= n_iter)",
     "fractional time stamps accepted", ["tests/xcsf/test_population_checks.py"]),
    ("M62", "xcsf/population_checks.py", '_first_bad("gain", gain == np.swapaxes(gain, 1, 2), gain,',
     '_first_bad("gain", gain == gain, gain,', "asymmetric gain matrices accepted",
     ["tests/xcsf/test_population_checks.py"]),
    ("M63", "xcsf/persistence.py", "    check_population(str(path), pop, model)\n", "    pass\n",
     "a population read from a file is not checked", ["tests/xcsf/test_population_checks.py"]),
    ("M64", "xcsf/persistence.py", "    check_population(where, model.population_, model)\n", "    pass\n",
     "a population is saved unchecked", ["tests/xcsf/test_population_checks.py", "tests/xcsf/test_sklearn.py"]),
    ("M65", "xcsf/persistence.py", 'params.setdefault("compaction", "closest")',
     'params.setdefault("compaction", "matching")', "old files read with today's default compaction kind",
     ["tests/xcsf/test_reliability.py"]),
    ("M66", "xcsf/persistence.py", "return Layout(members, min(n_iter, MAX_ITERATIONS))",
     "return Layout(members, MAX_ITERATIONS)", "extra arrays not bounded by the iterations run",
     ["tests/xcsf/test_reliability.py"]),
    ("M67", "xcsf/retune.py", "        if value != fitted[name]:\n", "        if False:\n",
     "a fixed parameter changed after fitting accepted", ["tests/xcsf/test_sklearn.py"]),
    ("M68", "xcsf/retune.py", "    model.params_ = model._params(model.n_context_)\n", "    pass\n",
     "set_params of a knob not applied to what is learned", ["tests/xcsf/test_sklearn.py"]),
    ("M69", "xcsf/retune.py", "        model.set_params(**old)\n", "        pass\n",
     "a refused retune leaves the bad value set", ["tests/xcsf/test_sklearn.py", "tests/tasks/test_adapt.py"]),
    ("M70", "xcsf/_files.py", "        return (sa.st_dev, sa.st_ino) == (sb.st_dev, sb.st_ino)\n",
     "        return os.path.realpath(a) == os.path.realpath(b)\n", "a hard link to an input not seen as the input",
     ["tests/tasks/test_inputs_never_outputs.py"]),
    ("M71", "tasks/cli/_inputs.py", '            files.append((f"--{option}", getattr(args, option)))\n',
     "            pass\n", "--tests and --results not counted as inputs", ["tests/tasks/test_inputs_never_outputs.py"]),
    ("M72", "xcsf/_files.py", 'kept = "the old file is kept" if existed else "no file was written"',
     'kept = "the old file is kept"', "a failed write claims an old file that never was",
     ["tests/tasks/test_failed_writes.py"]),
    ("M73", "tasks/training.py", "due = 0 if every is None or position == n_iter else position % every",
     "due = 0 if every is None else position % every", "a finished run's checkpoint expects pending errors",
     ["tests/tasks/test_failed_writes.py", "tests/tasks/test_reliability.py"]),
    ("M74", "tasks/results.py", '(", " if self.n_records else "") + _record_json(record)',
     '", " + _record_json(record)',
     "a comma before the first record", ["tests/tasks/test_big_files.py"]),
    ("M75", "tasks/tests_file.py", "if end is not None and (self.eof or not _may_go_on(value, self.buf, end)):",
     "if end is not None:", "a value at the end of a piece taken before it ends", ["tests/tasks/test_big_files.py"]),
    ("M76", "tasks/tests_file.py", 'return int(text) if len(text.lstrip("-")) <= _MAX_INT_DIGITS else _Huge(text)',
     "return int(text)", "huge integers reach the arrays", ["tests/tasks/test_big_files.py"]),
    ("M77", "tasks/closed_loop.py", "        if sink is None:\n            records.append(r)\n",
     "        records.append(r)\n        if sink is None:\n            pass\n",
     "records kept although a sink takes them",
     ["tests/tasks/test_big_files.py"]),
    ("M78", "tasks/tests_file.py", "    if not stat.S_ISREG(mode):\n", "    if stat.S_ISDIR(mode):\n",
     "a device read as a tests file", ["tests/tasks/test_big_files.py"]),
]


def copy_tree(dest: Path) -> None:
    files = subprocess.run(["git", "ls-files", "-co", "--exclude-standard"], cwd=ROOT, capture_output=True,
                           text=True, check=True).stdout.splitlines()
    for name in files:
        src = ROOT / name
        if src.is_file():
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / name)


def problem(mutant, root: Path = ROOT) -> str | None:
    """Why ``mutant`` cannot run on the tree at ``root`` (its fragment not found exactly once, or a
    test path missing), or None."""
    _, path, old, new, _, tests = mutant
    target = root / path
    if not target.is_file():
        return f"NOT APPLIED ({path} is not there)"
    found = target.read_text().count(old)
    if found != 1:
        return f"NOT APPLIED (fragment found {found} times)"
    missing = [t for t in tests if not (root / t).exists()]
    if missing:
        return f"NOT APPLIED (no {', '.join(missing)})"
    return None


def first_failure(output: str) -> str | None:
    m = re.search(r"^(?:FAILED|ERROR) (\S+)", output, re.M)
    return m.group(1) if m else None


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="+", default=None, metavar="ID")
    ap.add_argument("--list", action="store_true")
    ap.add_argument("--timeout", type=int, default=900, help="seconds per mutant")
    a = ap.parse_args(argv)
    chosen = [m for m in MUTANTS if a.only is None or m[0] in a.only]
    if a.list:
        problems = [problem(m) for m in chosen]
        for (mid, path, _, _, what, tests), why in zip(chosen, problems):
            print(f"{mid}  {path:<25} {what}  [{' '.join(tests)}]  {why or 'applies'}")
        print(f"\n{sum(why is None for why in problems)} of {len(chosen)} mutants apply to this tree")
        return 1 if any(problems) else 0
    work = Path(tempfile.mkdtemp(prefix="xcsf-mutate."))
    try:
        copy_tree(work)
        env = {**os.environ, "PYTHONPATH": str(work), "MUJOCO_GL": "disable"}
        rows, caught = [], 0
        for mid, path, old, new, what, tests in chosen:
            why = problem((mid, path, old, new, what, tests), work)
            if why:
                rows.append((mid, path, what, why, 0.0))
                continue
            target = work / path
            text = target.read_text()
            target.write_text(text.replace(old, new))
            t0 = time.perf_counter()
            try:
                p = subprocess.run([sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:warnings",
                                    "-p", "no:cacheprovider", *tests], cwd=work, env=env, capture_output=True,
                                   text=True, timeout=a.timeout)
                verdict = first_failure(p.stdout) if p.returncode else "SURVIVED"
                verdict = verdict or (f"caught (pytest exit {p.returncode})" if p.returncode else "SURVIVED")
            except subprocess.TimeoutExpired:
                verdict = "TIMEOUT (counted as caught: the suite does not pass)"
            finally:
                target.write_text(text)  # the copy back as it was, for the next mutant
            dt = time.perf_counter() - t0
            caught += verdict != "SURVIVED" and not verdict.startswith("NOT APPLIED")
            rows.append((mid, path, what, verdict, dt))
            print(f"{mid}  {path:<25} {what:<48} {verdict}  ({dt:.0f} s)", flush=True)
        applied = sum(1 for r in rows if not r[3].startswith("NOT APPLIED"))
        print()
        print("| mutant | file | bug | caught by | s |")
        print("|---|---|---|---|---|")
        for mid, path, what, verdict, dt in rows:
            print(f"| {mid} | {path} | {what} | {verdict} | {dt:.0f} |")
        print(f"\ncaught {caught} of {applied} applied mutants")
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
