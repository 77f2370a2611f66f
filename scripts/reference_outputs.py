"""What a redesign must not change: runs the product's commands on small, seeded settings and writes
a digest of every output (records, model files, figure JSON, pictures) so two checkouts can be
compared bit for bit.

    python scripts/reference_outputs.py OUT [--python PY] [--groups a,b,...]
    python scripts/reference_outputs.py --compare OUT_A OUT_B

``--python``: the interpreter of the checkout to run (its venv; default this one). A JSON output
is compared on its content with the wall-clock entries (``*_s`` timings, ``wall_time``) removed; a
model file (``.npz``) on every array and its metadata; a picture on its bytes. The command lines use
the spelling of the checkout they run on: flags renamed since (``--compaction ITER`` ->
``--compaction-iteration``, ``--compaction-kind`` -> ``--compaction``, ``fig4`` -> ``figure4``...)
are translated for an older checkout, found from its ``--help``.
"""
from __future__ import annotations

import argparse
import hashlib
import io
import json
import os
import subprocess
import sys
import time
import zipfile
from pathlib import Path

#: (group, name, command) with the current spelling: ``arm`` = xcsf-arm, ``exp`` = xcsf-experiments.
RUNS = [
    ("paper", "train", ("arm", "train", "--iterations", "20000", "--seed", "0", "--out", "{o}/model.npz")),
    *[("paper", f"reach-{m}", ("arm", "reach", "--model", "{o}/model.npz", "--method", m, "--out",
                               "{o}/reach-" + m + ".json"))
      for m in ("zero", "transpose", "pinv", "oracle", "mink", "plan", "plan-oracle")],
    ("paper", "reach-no-model-oracle", ("arm", "reach", "--method", "oracle", "--test-border", "0.1",
                                        "--out", "{o}/reach-oracle-b01.json")),
    ("paper", "reach-dynamic", ("arm", "reach", "--model", "{o}/model.npz", "--method", "pinv", "--plant",
                                "dynamic", "--out", "{o}/reach-pinv-dynamic.json")),
    ("paper", "reach-locked", ("arm", "reach", "--model", "{o}/model.npz", "--method", "pinv", "--lock-joint",
                               "wrist", "--out", "{o}/reach-pinv-locked.json")),
    ("paper", "reach-posture", ("arm", "reach", "--model", "{o}/model.npz", "--method", "pinv", "--secondary",
                                "posture", "--posture-goal", "45,60,45", "--out", "{o}/reach-pinv-posture.json")),
    ("paper", "compare", ("arm", "compare", "--model", "{o}/model.npz", "--out", "{o}/compare.json")),
    ("paper", "train-compaction", ("arm", "train", "--iterations", "12000", "--seed", "1", "--compaction",
                                   "closest", "--compaction-iteration", "9000", "--checkpoint",
                                   "{o}/ckpt.npz", "--checkpoint-every", "5000", "--out",
                                   "{o}/model-compacted.npz")),
    ("paper", "reach-compacted", ("arm", "reach", "--model", "{o}/model-compacted.npz", "--method", "transpose",
                                  "--test-border", "0.1", "--out", "{o}/reach-compacted.json")),
    ("paper", "train-dynamic", ("arm", "train", "--iterations", "2000", "--seed", "2", "--plant", "dynamic",
                                "--out", "{o}/model-dynamic.npz")),
    ("inverse", "train-inverse", ("arm", "train", "--inverse", "--iterations", "20000", "--seed", "0", "--out",
                                  "{o}/inverse.npz")),
    ("inverse", "reach-inverse", ("arm", "reach", "--model", "{o}/inverse.npz", "--method", "inverse-xcsf",
                                  "--out", "{o}/reach-inverse.json")),
    ("inverse", "train-inverse-direction", ("arm", "train", "--inverse", "--inverse-context", "posture+direction",
                                            "--iterations", "10000", "--seed", "0", "--out",
                                            "{o}/inverse-direction.npz")),
    ("inverse", "reach-inverse-direction", ("arm", "reach", "--model", "{o}/inverse-direction.npz", "--method",
                                            "inverse-xcsf", "--out", "{o}/reach-inverse-direction.json")),
    ("arms", "train-4dof", ("arm", "train", "--arm", "arm_4dof", "--iterations", "20000", "--seed", "0", "--out",
                            "{o}/model-4dof.npz")),
    *[("arms", f"reach-4dof-{m}", ("arm", "reach", "--model", "{o}/model-4dof.npz", "--method", m, "--out",
                                   "{o}/reach-4dof-" + m + ".json"))
      for m in ("zero", "transpose", "pinv", "oracle", "mink")],
    ("arms", "reach-4dof-locked", ("arm", "reach", "--model", "{o}/model-4dof.npz", "--method", "pinv",
                                   "--lock-joint", "yaw", "--out", "{o}/reach-4dof-locked.json")),
    ("arms", "train-7dof", ("arm", "train", "--arm", "arm_7dof", "--iterations", "10000", "--seed", "0", "--out",
                            "{o}/model-7dof.npz")),
    *[("arms", f"reach-7dof-{m}", ("arm", "reach", "--model", "{o}/model-7dof.npz", "--method", m, "--out",
                                   "{o}/reach-7dof-" + m + ".json"))
      for m in ("pinv", "oracle", "plan")],
    ("figures", "figure4", ("exp", "figure4", "--runs", "1", "--iterations", "4000", "--compaction-iteration", "3000",
                            "--record-every", "1000", "--jobs", "1", "--no-progress", "--out", "{o}/figure4")),
    ("figures", "figure56", ("exp", "figure56", "--runs", "1", "--iterations", "4000", "--compaction-iteration",
                             "3000", "--eval-every", "2000", "--jobs", "1", "--no-progress", "--out",
                             "{o}/figure56")),
    ("figures", "figure2", ("exp", "figure2", "--runs", "1", "--iterations", "3000", "--compaction-iteration",
                            "2000", "--n-test", "200", "--jobs", "2", "--no-progress", "--out", "{o}/figure2")),
    ("figures", "figure13", ("exp", "figure13", "--iterations", "3000", "--compaction-iteration", "2000",
                             "--snapshot", "1500", "--n-test", "200", "--jobs", "2", "--no-progress", "--out",
                             "{o}/figure13")),
    ("figures", "figure7", ("exp", "figure7", "--model", "{o}/model.npz", "--method", "pinv", "--out",
                            "{o}/figure7.png")),
    ("figures", "conditions", ("arm", "conditions", "--model", "{o}/model.npz", "--out", "{o}/conditions.png")),
    ("figures", "jacobians", ("arm", "jacobians", "--model", "{o}/model.npz", "--out", "{o}/jacobians.png")),
    ("adapt", "adapt", ("arm", "adapt", "--change", "limb:2:+20%", "--seeds", "1", "--base-iterations", "5000",
                        "--steps", "2000", "--eval-every", "1000", "--no-progress", "--out", "{o}/adapt")),
    ("adapt", "adapt-range", ("arm", "adapt", "--change", "range:elbow:0.5", "--seeds", "1", "--base-iterations",
                              "5000", "--steps", "1000", "--eval-every", "1000", "--conditions", "learning",
                              "--no-progress", "--out", "{o}/adapt-range")),
]

#: The older spellings: (new argument, old argument) per command family, for a checkout before them.
_OLD_FIGURES = {"figure4": ("arm", "fig4"), "figure56": ("arm", "fig56"), "figure7": ("arm", "figure7")}


def _old_spelling(cmd: tuple) -> tuple:
    """The command in the spelling of the checkout before issue 23."""
    family, sub, *rest = cmd
    if sub in _OLD_FIGURES:
        family, sub = _OLD_FIGURES[sub]
    out = []
    i = 0
    while i < len(rest):
        a = rest[i]
        if family == "arm" and a == "--compaction":
            out += ["--compaction-kind", rest[i + 1]]
            i += 2
            continue
        if family == "arm" and a == "--compaction-iteration":
            out += ["--compaction", rest[i + 1]]
            i += 2
            continue
        if family == "exp" and a == "--compaction-iteration":
            out += ["--compaction", rest[i + 1]]
            i += 2
            continue
        if family == "exp" and a == "--compaction":
            out += ["--kinds" if sub == "compaction" else "--kind", rest[i + 1]]
            i += 2
            continue
        out.append(a)
        i += 1
    return (family, sub, *out)


def _is_old(python: str) -> bool:
    text = subprocess.run([python, "-m", "tasks.cli.main", "train", "--help"], capture_output=True, text=True,
                          env=_env()).stdout
    return "--compaction-iteration" not in text


def _env():
    env = dict(os.environ)
    env["MUJOCO_GL"] = "disable"
    env.pop("XCSF_ARM_DEBUG", None)
    return env


_MODULES = {"arm": "tasks.cli.main", "exp": "tasks.cli.experiments"}

#: entries that measure the machine, not the result
_VOLATILE = ("wall_time_s", "wall_s", "planning_s", "elapsed_s", "time_s", "seconds", "cpu_s", "wall_time",
             "command", "created", "date", "timing", "iterations_per_second")


def _canonical_json(obj):
    if isinstance(obj, dict):
        return {k: _canonical_json(v) for k, v in obj.items()
                if not (k in _VOLATILE or k.endswith("_s") and k != "n_s")}
    if isinstance(obj, list):
        return [_canonical_json(v) for v in obj]
    return obj


def _strip_paths(obj, out_dir: str):
    """Paths inside outputs name the output folder: replaced by a placeholder."""
    if isinstance(obj, dict):
        return {k: _strip_paths(v, out_dir) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_strip_paths(v, out_dir) for v in obj]
    if isinstance(obj, str):
        return obj.replace(out_dir, "{out}")
    return obj


def digest_file(path: Path, out_dir: Path) -> str:
    h = hashlib.sha256()
    if path.suffix == ".json":
        data = _strip_paths(_canonical_json(json.loads(path.read_text())), str(out_dir.resolve()))
        data = _strip_paths(data, str(out_dir))
        h.update(json.dumps(data, sort_keys=True).encode())
    elif path.suffix == ".npz":
        with zipfile.ZipFile(path) as z:
            for name in sorted(z.namelist()):
                raw = z.read(name)
                if name.startswith("header") or name.startswith("meta"):
                    try:
                        import numpy as np

                        text = np.load(io.BytesIO(raw), allow_pickle=False).tobytes()
                        h.update(name.encode())
                        h.update(_npz_meta(text, out_dir))
                        continue
                    except Exception:  # noqa: BLE001 - fall back to the raw bytes
                        pass
                h.update(name.encode())
                h.update(raw)
    else:
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


def _npz_meta(raw: bytes, out_dir: Path) -> bytes:
    """A JSON header member with the volatile entries and the output folder removed."""
    try:
        text = raw.decode("utf-8").rstrip("\x00")
        data = json.loads(text)
    except (UnicodeDecodeError, json.JSONDecodeError):
        return raw
    data.pop("digest", None)  # a hash of the rest, the output folder's path included
    data = _strip_paths(_strip_paths(_canonical_json(data), str(out_dir.resolve())), str(out_dir))
    return json.dumps(data, sort_keys=True).encode()


def digest_all(out: Path, log: list) -> None:
    digests = {}
    for path in sorted(out.rglob("*")):
        if path.is_file() and path.suffix in (".json", ".npz", ".png") and path.name != "digests.json":
            digests[str(path.relative_to(out))] = digest_file(path, out)
    (out / "digests.json").write_text(json.dumps({"digests": digests, "log": log}, indent=1))
    print(f"{len(digests)} outputs digested in {out / 'digests.json'}")


def run(out: Path, python: str, groups: set[str] | None) -> None:
    out.mkdir(parents=True, exist_ok=True)
    old = _is_old(python)
    log = []
    for group, name, cmd in RUNS:
        if groups and group not in groups:
            continue
        cmd = _old_spelling(cmd) if old else cmd
        family, *args = cmd
        argv = [python, "-m", _MODULES[family], *[a.format(o=out) for a in args]]
        t0 = time.perf_counter()
        p = subprocess.run(argv, capture_output=True, text=True, env=_env())
        log.append({"group": group, "name": name, "argv": argv[2:], "rc": p.returncode,
                    "wall": round(time.perf_counter() - t0, 1), "stderr": p.stderr[-400:]})
        print(f"{group:8} {name:28} rc={p.returncode} {log[-1]['wall']:7.1f} s", flush=True)
        if p.returncode:
            print(p.stderr[-1000:], file=sys.stderr)
    digest_all(out, log)


def compare(a: Path, b: Path) -> int:
    da = json.loads((a / "digests.json").read_text())["digests"]
    db = json.loads((b / "digests.json").read_text())["digests"]
    same = sorted(k for k in da if db.get(k) == da[k])
    differ = sorted(k for k in da if k in db and db[k] != da[k])
    only_a, only_b = sorted(set(da) - set(db)), sorted(set(db) - set(da))
    print(f"identical: {len(same)}; different: {len(differ)}; only in {a}: {len(only_a)}; only in {b}: {len(only_b)}")
    for k in differ:
        print(f"  differs: {k}")
    for k in only_a:
        print(f"  only in {a}: {k}")
    for k in only_b:
        print(f"  only in {b}: {k}")
    return 0 if not differ else 1


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("out", nargs="?")
    p.add_argument("--python", default=sys.executable)
    p.add_argument("--groups", default=None, help="comma-separated groups (default: all): "
                                                  + ", ".join(sorted({g for g, _, _ in RUNS})))
    p.add_argument("--compare", nargs=2, metavar=("A", "B"))
    p.add_argument("--redigest", action="store_true", help="digest OUT's files again (no runs)")
    a = p.parse_args(argv)
    if a.redigest:
        digest_all(Path(a.out), json.loads((Path(a.out) / "digests.json").read_text())["log"])
        return 0
    if a.compare:
        return compare(Path(a.compare[0]), Path(a.compare[1]))
    if not a.out:
        p.error("give OUT (or --compare A B)")
    run(Path(a.out), a.python, set(a.groups.split(",")) if a.groups else None)
    return 0


if __name__ == "__main__":
    sys.exit(main())
