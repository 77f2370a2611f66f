"""Issue 26's cases, before and after: each hostile input or failing write run as a user would run
it, on this checkout and on another (``--before``: its root, whose ``.venv`` is used), each in a
fresh folder and a child process, so that a crash is seen as the signal that ended it.

    python scripts/hostile_cases.py --before /work/ref [--out docs/file-formats/hostile_cases.json]

Per case and tree: the exit status (or the signal), the last line the command said on stderr,
and for a case with an input the command could write over, whether that input is still the same
bytes. Prints a markdown table (case, before, after) and writes both trees' outcomes as JSON. The
model-file fuzz, the big files and the wide inputs have benchmarks of their own
(``benchmarks/model_fuzz.py``, ``big_files.py``, ``wide_inputs.py``); the full disk needs a small
tmpfs, mounted here when this process may (root), skipped otherwise.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CHAIN = """<mujoco><worldbody>{bodies}</worldbody></mujoco>"""


def _chain(n: int) -> str:
    """An arm of ``n`` hinges in a row with a ``hand`` site at its tip."""
    body = '<site name="hand" pos="0.05 0 0"/>'
    for i in reversed(range(n)):
        body = (f'<body name="b{i}" pos="0.05 0 0"><joint name="j{i}" type="hinge" axis="0 0 1" range="-90 90"/>'
                f'<geom type="capsule" fromto="0 0 0 0.05 0 0" size="0.01"/>{body}</body>')
    return CHAIN.format(bodies=body)


#: (name, what it shows, [set-up,] the shell command run in the case's folder, the input that must survive).
#: ``{arm}`` is the tree's xcsf-arm, ``{py}`` its python; every folder holds ``m.npz`` (a model of
#: 500 iterations made by the tree itself) and ``tests.json`` (two valid tests). A case of five
#: entries has a set-up (its fourth-last), run before the input's bytes are taken.
CASES = [
    ("fit, 200 input columns", "the old kernels kept per-call arrays on the stack",
     "{py} -c \"import numpy as np; from xcsf import XCSF; r = np.random.default_rng(0); "
     "X = r.random((40, 200)); m = XCSF(n_max=20, n_iter=40, random_state=0).fit(X, X[:, 0]); "
     "print(np.isfinite(m.predict(X)).all())\"", None),
    ("an arm of 40 joints", "the joint count's limit, checked when the file is read",
     "{arm} train --arm chain40.xml --iterations 200 --n-max 20 --no-progress --out a.npz", None),
    ("reach --out the model itself", "inputs are never outputs",
     "{arm} reach --model m.npz --method pinv --out m.npz", "m.npz"),
    ("reach --out a symbolic link to the model", "the same file by another name",
     "ln -s m.npz link.npz", "{arm} reach --model m.npz --method pinv --out link.npz", "m.npz"),
    ("reach --out a hard link to the model", "the same inode",
     "ln m.npz hard.npz", "{arm} reach --model m.npz --method pinv --out hard.npz", "m.npz"),
    ("reach --out another spelling of the tests file", "the same path spelt otherwise",
     "mkdir -p d", "{arm} reach --model m.npz --method pinv --tests tests.json --out d/../tests.json",
     "tests.json"),
    ("train --out the checkpoint", "an output over an input of train",
     "cp m.npz c.npz", "{arm} train --iterations 600 --checkpoint c.npz --out c.npz", "c.npz"),
    ("set_params(n_max) on a fitted model, then partial_fit", "a parameter the fit fixed",
     "{py} -c \"import numpy as np; from xcsf import XCSF; X = np.random.default_rng(0).random((50, 2)); "
     "m = XCSF(n_max=40, n_iter=50, random_state=0).fit(X, X[:, 0]); m.set_params(n_max=10); "
     "m.partial_fit(X, X[:, 0]); m.save('n.npz'); print('partial_fit and save took it; loaded n_max', "
     "XCSF.load('n.npz').n_max)\"",
     None),
    ("set_params(beta) on a fitted model, saved and loaded", "a learning knob takes effect and is saved",
     "{py} -c \"import numpy as np; from xcsf import XCSF; X = np.random.default_rng(0).random((50, 2)); "
     "m = XCSF(n_max=40, n_iter=50, random_state=0).fit(X, X[:, 0]); m.set_params(beta=0.5); m.save('b.npz'); "
     "print('beta', XCSF.load('b.npz').beta)\"", None),
    ("a truncated model file", "the file named, what is wrong said",
     "head -c 3000 m.npz > cut.npz && {arm} reach --model cut.npz --method pinv --out r.json", None),
    ("a tests file cut off in the middle", "where the JSON breaks",
     "head -c 60 tests.json > cut.json && {arm} reach --method oracle --tests cut.json --out r.json", None),
    ("a tests file with NaN in a goal", "a test's value named",
     "sed 's/0\\.2/NaN/' tests.json > nan.json && {arm} reach --method oracle --tests nan.json --out r.json", None),
    ("a folder given as the tests file", "not a regular file",
     "mkdir -p folder.json && {arm} reach --method oracle --tests folder.json --out r.json", None),
    ("reach --out on a full disk over an old results file", "the old file kept, the error naming it",
     "{full}", "{full_old}"),
]


def _digest(path: Path) -> str | None:
    return hashlib.sha256(path.read_bytes()).hexdigest()[:16] if path.is_file() else None


def _mount_full(folder: Path) -> Path | None:
    """A 64 KiB tmpfs under ``folder`` holding an old results file, or None where it cannot be mounted."""
    mnt = folder / "full"
    mnt.mkdir()
    if os.geteuid() != 0 or subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(mnt)],
                                           capture_output=True).returncode != 0:
        return None
    (mnt / "r.json").write_text('{"old": "results"}\n')
    return mnt


def _prepare(tree: Path, folder: Path, env: dict) -> None:
    arm = tree / ".venv" / "bin" / "xcsf-arm"
    subprocess.run([str(arm), "train", "--iterations", "500", "--seed", "0", "--n-max", "60", "--no-progress",
                    "--out", "m.npz"], cwd=folder, env=env, check=True, capture_output=True)
    (folder / "tests.json").write_text(json.dumps([{"start": [0, 90, 45], "goal": [0.2, 0.5]},
                                                   {"start": [10, 80, 30], "goal": [0.3, 0.2]}]))
    (folder / "chain40.xml").write_text(_chain(40))


def run_tree(tree: Path) -> list[dict]:
    """Every case on ``tree``: its outcome (exit status or signal, the last line said, the input kept)."""
    env = {**os.environ, "MUJOCO_GL": "disable", "PYTHONPATH": str(tree)}
    py, arm = tree / ".venv" / "bin" / "python", tree / ".venv" / "bin" / "xcsf-arm"
    out = []
    template = Path(tempfile.mkdtemp(prefix="hostile-inputs."))
    _prepare(tree, template, env)  # the inputs, made once; each case gets a fresh copy
    for case in CASES:
        name, why, setup, command, keep = case if len(case) == 5 else (*case[:2], None, *case[2:])
        with tempfile.TemporaryDirectory() as tmp:
            folder = Path(tmp)
            shutil.copytree(template, folder, dirs_exist_ok=True)
            full = _mount_full(folder) if command == "{full}" else None
            try:
                if command == "{full}":
                    if full is None:
                        out.append({"case": name, "skipped": "no tmpfs (not root)"})
                        continue
                    command = f"{{arm}} reach --model m.npz --method pinv --test-border 0.1 --out {full}/r.json"
                    keep = str(full / "r.json")
                shell = command.format(py=py, arm=arm)
                if setup:
                    subprocess.run(setup, shell=True, cwd=folder, env=env, check=True)
                kept = folder / keep if keep else None
                before = _digest(kept) if kept else None
                proc = subprocess.run(shell, shell=True, cwd=folder, env=env, capture_output=True, text=True,
                                      timeout=900)
                lines = [t for t in (proc.stderr.strip().splitlines() or proc.stdout.strip().splitlines()) if t]
                code = proc.returncode
                # a shell reports a child's signal as 128 + its number
                crash = signal.Signals(code - 128).name if code > 128 and code - 128 < 65 else None
                out.append({"case": name, "why": why, "exit": code, "signal": crash,
                            "said": lines[-1][:300] if lines else "",
                            "input_kept": None if kept is None else _digest(kept) == before})
            finally:
                if full is not None:
                    subprocess.run(["umount", str(full)], capture_output=True)
    shutil.rmtree(template, ignore_errors=True)
    return out


def _cell(r: dict) -> str:
    if "skipped" in r:
        return "skipped: " + r["skipped"]
    head = f"crash ({r['signal']})" if r["signal"] else f"exit {r['exit']}"
    if r["input_kept"] is False:
        head += ", **input overwritten**"
    said = r["said"].replace("|", "/")
    return f"{head}: {said[:160]}"


def table(before: list[dict], after: list[dict]) -> str:
    lines = ["| case | before | after |", "|---|---|---|"]
    for b, a in zip(before, after):
        lines.append(f"| {a['case']} | {_cell(b)} | {_cell(a)} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", required=True, help="the other checkout's root (with its .venv)")
    ap.add_argument("--out", default=str(ROOT / "docs" / "file-formats" / "hostile_cases.json"))
    a = ap.parse_args(argv)
    before, after = run_tree(Path(a.before).resolve()), run_tree(ROOT)
    print(table(before, after))
    from xcsf._files import write_json

    write_json(a.out, {"before": {"tree": str(Path(a.before).resolve()), "cases": before},
                       "after": {"tree": str(ROOT), "cases": after}}, indent=1, make_folder=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
