"""Random field edits of a saved model and a checkpoint, each with its digest recomputed (the
project's own ``content_digest``), and what the library makes of each edited file.

A digest proves a file whole, not sane, so every edit here carries a valid digest and the
population checks (``xcsf.population_checks``) are what stands between it and the kernels. Each
edited file must be either refused with a ``ModelFileError`` that names a field (a checkpoint may
also be refused as another run's: ``CheckpointMismatch``), or load and then survive use: ``predict``,
``partial_fit`` (a resumed ``fit`` for a checkpoint), ``predict`` again, ``save`` and ``load``, with
finite outputs and the reloaded model predicting exactly as the one in memory. An accepted edit is
recorded as without effect (predictions as the unedited file's, to 1e-9) or as changing them: a
field of learned state set to another value in its range (a weight, a centre, a fitness, the
normalisation, ...), which is a model training could have produced.

    python -m tests.xcsf._model_fuzz EDITS SEED [OUT.json] [--fork]   # from the checkout's root

prints ``edit <i> <description>`` to stderr before each edit, so a crash names the edit that
caused it, and a JSON summary to stdout (or ``OUT.json``); ``--fork`` uses each edited file in a
forked child, so that crashes are counted (to measure a library that has them).
``tests/xcsf/test_model_fuzz.py`` runs it in a child process, so that a segfault fails the test;
``benchmarks/model_fuzz.py`` runs more.
"""
from __future__ import annotations

import collections
import json
import re
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from tests import _ckpt_child as child
from xcsf import XCSF
from xcsf.checkpoint import CheckpointMismatch
from xcsf.conditions import KINDS, write_transform
from xcsf.io import ModelFileError, content_digest

#: The hostile values, as the brief of issue 26 lists them; "flip" negates the element.
FLOAT_VALUES = (0.0, -1.0, float("nan"), float("inf"), float("-inf"), 1e300, -1e300,
                float(2 ** 63 - 1), float(-2 ** 63), "flip")
INT_VALUES = (0, -1, 2 ** 63 - 1, -2 ** 63, 2 ** 62, "flip", "nan")
HEADER_VALUES = (0, -1, 1e300, 2 ** 63 - 1, -2 ** 63, float("nan"), float("inf"), None, "x", True, "flip")
SHAPES = ("drop row", "add row", "drop column", "flatten", "empty")
#: Header entries edited, as paths into the JSON header.
HEADER_FIELDS = (("fitted", "n_iter"), ("fitted", "n_context"), ("fitted", "n_outputs"),
                 ("fitted", "n_features_in"), ("params", "n_max"), ("params", "eps0"),
                 ("params", "nu"), ("params", "beta"), ("params", "n_closest"), ("params", "x0"),
                 ("params", "init_fitness"), ("params", "r0"), ("params", "rls_delta"),
                 ("params", "theta_ga"), ("params", "compaction_iteration"))
CHECKPOINT_FIELDS = (("checkpoint", "position"), ("checkpoint", "step"))
#: Words that name a field in a refusal.
FIELD = re.compile(r"pop_\w+|array \w+|condition_(low|scale)|extra_\w+|header|digest|position|\b(" + "|".join(
    sorted({f for _, f in HEADER_FIELDS + CHECKPOINT_FIELDS} | {"params", "fitted", "rng_state",
                                                              "n_micro", "tau"})) + r")\b")
#: Single edits that must never change predictions if accepted: a cache (the transform) and the
#: counts (the paired edits, described "... with ...", may change them consistently).
SILENT = re.compile(r"(model|checkpoint) (pop_transform|pop_meta)(?!.* with )")
#: The checkpointed fit: iterations, checkpoint interval, reports.
FIT = dict(n_iter=600, checkpoint_every=400, callback_every=100)


def read(path):
    with np.load(path) as z:
        data = {k: z[k] for k in z.files}
    return json.loads(data.pop("header").tobytes().decode()), data


def write(path, header, data):
    header = dict(header)
    header["digest"] = content_digest(header, data)
    np.savez(path, header=np.frombuffer(json.dumps(header).encode(), np.uint8), **data)


def edit_array(a, rng, n_live):
    """A copy of ``a`` with one random element set to a hostile value, or its shape changed."""
    if rng.random() < 0.08:
        how = SHAPES[rng.integers(len(SHAPES))]
        if how == "drop row":
            return a[:-1].copy(), how
        if how == "add row":
            return np.concatenate([a, a[-1:]]), how
        if how == "drop column" and a.ndim > 1:
            return a[:, :-1].copy(), how
        if how == "empty":
            return a[:0].copy(), how
        return a.reshape(-1).copy(), "flatten"
    a = a.copy()
    if a.size == 0:
        return a, "empty array (no element)"
    flat = a.reshape(-1)
    rows = a.shape[0] if a.ndim else 1
    live = 0 < n_live <= rows and rng.random() < 0.75 and a.ndim >= 1 and rows > 3
    row = int(rng.integers(min(n_live, rows))) if live else int(rng.integers(rows))
    per_row = flat.size // rows
    i = row * per_row + int(rng.integers(per_row))
    values = INT_VALUES if a.dtype.kind == "i" else FLOAT_VALUES
    value = values[rng.integers(len(values))]
    if value == "flip":
        flat[i] = -flat[i]
    elif value == "nan":
        a = a.astype(float)
        a.reshape(-1)[i] = np.nan
    else:
        flat[i] = value
    index = np.unravel_index(i, a.shape)
    return a, f"[{','.join(map(str, index))}] = {value}"


def edit_header(header, rng, fields):
    path = fields[rng.integers(len(fields))]
    value = HEADER_VALUES[rng.integers(len(HEADER_VALUES))]
    header = json.loads(json.dumps(header))
    entry = header[path[0]]
    if value == "flip":
        value = -entry[path[1]] if isinstance(entry.get(path[1]), (int, float)) else 1
    entry[path[1]] = value
    return header, f"{'.'.join(path)} = {value!r}"


def paired_edit(header, data, rng, checkpoint):
    """An edit that keeps what a single edit would break consistent, so that the checks behind
    it are reached: a numerosity with the recorded total made to match (it wraps past 2**63), the
    macro-classifier count with the total to match, a stretch or angle with the transform
    recomputed, a gain entry with its mirror, a checkpoint's position with the iteration count."""
    data = dict(data)
    header = json.loads(json.dumps(header))
    meta, n = data["pop_meta"].copy(), int(data["pop_meta"][0])
    kinds = ["numerosity", "n_macro", "geometry", "gain"] + (["position"] if checkpoint else [])
    kind = kinds[rng.integers(len(kinds))]
    if kind == "numerosity":
        num = data["pop_numerosity"].copy()
        row = int(rng.integers(n))
        num[row] = INT_VALUES[rng.integers(5)]
        with np.errstate(over="ignore"):
            meta[1] = num[:n].sum()
        data["pop_numerosity"], data["pop_meta"] = num, meta
        return header, data, f"pop_numerosity[{row}] = {num[row]} with pop_meta[1] = {meta[1]}"
    if kind == "n_macro":
        meta[0] = int(rng.integers(0, data["pop_numerosity"].shape[0] + 1))
        meta[1] = data["pop_numerosity"][:max(0, meta[0])].sum()
        data["pop_meta"] = meta
        return header, data, f"pop_meta[0] = {meta[0]} with pop_meta[1] = {meta[1]}"
    if kind == "geometry":
        name = ("pop_stretch", "pop_angle")[rng.integers(2)]
        edited, what = edit_array(data[name], rng, n)
        if edited.shape != data[name].shape:
            return header, {**data, name: edited}, f"{name}{what}"
        data[name] = edited
        transform = np.array(data["pop_transform"], order="C")
        for r in range(transform.shape[0]):    # the kernels' own function
            try:
                write_transform(transform[r], data["pop_stretch"][r].copy(), data["pop_angle"][r].copy(),
                                KINDS[header["params"]["condition"]])
            except ZeroDivisionError:   # a zero stretch: the old row stays
                pass
        data["pop_transform"] = np.asfortranarray(transform)
        return header, data, f"{name}{what} with pop_transform recomputed"
    if kind == "gain":
        gain = data["pop_gain"].copy()
        row, a, b = int(rng.integers(n)), *rng.integers(gain.shape[1], size=2)
        gain[row, a, b] = gain[row, b, a] = FLOAT_VALUES[rng.integers(9)]
        data["pop_gain"] = gain
        return header, data, f"pop_gain[{row},{a},{b}] and [{row},{b},{a}] = {gain[row, a, b]}"
    value = int(rng.integers(0, 2 * FIT["n_iter"]))
    header["checkpoint"]["position"] = header["fitted"]["n_iter"] = value
    return header, data, f"checkpoint.position = fitted.n_iter = {value}"


def random_edit(header, data, rng, checkpoint):
    """(header, data, description) with one random edit (a paired one a quarter of the time)."""
    if rng.random() < 0.25:
        return paired_edit(header, data, rng, checkpoint)
    names = sorted(data)
    n_fields = len(names) + len(HEADER_FIELDS) + (len(CHECKPOINT_FIELDS) if checkpoint else 0)
    pick = int(rng.integers(n_fields))
    if pick < len(names):
        name = names[pick]
        edited, what = edit_array(data[name], rng, int(data["pop_meta"][0]))
        return header, {**data, name: edited}, f"{name}{what}"
    fields = HEADER_FIELDS + (CHECKPOINT_FIELDS if checkpoint else ())
    header, what = edit_header(header, rng, fields)
    return header, data, what


class _Stop(Exception):
    """Ends the checkpointed fit after its first checkpoint."""


class Fuzz:
    """The unedited model and checkpoint, the inputs used, and the outcome counts."""

    def __init__(self, folder: Path):
        self.folder = folder
        self.x, self.y, self.c = child.fit_data()
        self.model_path, self.ckpt_path = folder / "model.npz", folder / "ckpt.npz"
        model = XCSF(n_max=40, random_state=5).fit(self.x, self.y, context=self.c, n_iter=2000)
        model.save(self.model_path)
        self.base = XCSF.load(self.model_path).predict(self.x[:200], context=self.c[:200])
        self.fit_with_checkpoint(self.ckpt_path)
        resumed = self.fit_with_checkpoint(self.folder / "full.npz", resume=True)
        self.ckpt_base = resumed.predict(self.x[:200], context=self.c[:200])

    def fit_with_checkpoint(self, path, resume=False):
        """The checkpointed fit (``FIT``); without ``resume`` it stops after writing ``path`` at
        iteration 400 of 600, with ``resume=True`` it continues from ``path`` to the end."""
        def stop(model, iteration, errors):
            if not resume and iteration > FIT["checkpoint_every"]:
                raise _Stop
        try:
            return XCSF(n_max=40, random_state=5).fit(
                self.x, self.y, context=self.c, n_iter=FIT["n_iter"], callback=stop,
                callback_every=FIT["callback_every"], checkpoint=path,
                checkpoint_every=FIT["checkpoint_every"], resume=resume)
        except _Stop:
            return None

    def use(self, model, base):
        """The use cycle of an accepted edit: (effect on predictions, what went wrong or None)."""
        xt, ct = self.x[:200], self.c[:200]
        first = model.predict(xt, context=ct)
        if not np.all(np.isfinite(first)):
            return None, "predict gave non-finite values"
        effect = "no effect" if np.allclose(first, base, rtol=1e-9, atol=1e-12) else "predictions changed"
        model.partial_fit(self.x[200:260], self.y[200:260], context=self.c[200:260])
        if not np.all(np.isfinite(model.train_errors_)):
            return effect, "partial_fit gave non-finite errors"
        after = model.predict(xt, context=ct)
        saved = self.folder / "saved.npz"
        model.save(saved)
        again = XCSF.load(saved).predict(xt, context=ct)
        if not (np.all(np.isfinite(after)) and np.array_equal(after, again)):
            return effect, "the reloaded model predicts otherwise"
        return effect, None

    def edit(self, i, rng):
        """Writes the ``i``-th random edit to ``edited.npz``; returns (its path, description,
        whether it is a checkpoint)."""
        checkpoint = bool(rng.random() < 0.3)
        header, data = read(self.ckpt_path if checkpoint else self.model_path)
        header, data, what = random_edit(header, data, rng, checkpoint)
        what = ("checkpoint " if checkpoint else "model ") + what
        print(f"edit {i} {what}", file=sys.stderr, flush=True)
        path = self.folder / "edited.npz"
        write(path, header, data)
        return path, what, checkpoint

    def outcome(self, path, what, checkpoint):
        """(outcome, failure or None) of loading the edited file and using what loads."""
        try:
            if checkpoint:
                model, base = self.fit_with_checkpoint(path, resume=True), self.ckpt_base
            else:
                model, base = XCSF.load(path), self.base
        except CheckpointMismatch:
            return "refused: another run's checkpoint", None
        except ModelFileError as exc:
            if str(exc).startswith("cannot "):   # accepted, then refused when written
                return "accepted, then refused at save", f"{what}: {exc}"
            named = FIELD.search(str(exc))
            failure = None if named else f"{what}: refused without naming a field: {exc}"
            return f"refused: {named.group(0) if named else '?'}", failure
        except Exception as exc:  # noqa: BLE001 - every other outcome is a failure to report
            return f"error at load: {type(exc).__name__}", f"{what}: {type(exc).__name__}: {exc}"
        try:
            effect, problem = self.use(model, base)
        except Exception as exc:  # noqa: BLE001
            effect, problem = None, f"{type(exc).__name__}: {exc}"
        if problem:
            return "accepted, then broke", f"{what}: {problem}"
        if effect == "predictions changed" and re.match(SILENT, what):
            return "accepted silently wrong", f"{what}: accepted, and the predictions changed"
        return f"accepted, {effect}", None


def _forked(fuzz, path, what, checkpoint):
    """``fuzz.outcome`` in a forked child (``--fork``): a crash becomes an outcome."""
    import os
    import signal
    read_end, write_end = os.pipe()
    pid = os.fork()
    if pid == 0:
        os.close(read_end)
        try:
            result = fuzz.outcome(path, what, checkpoint)
        except BaseException as exc:  # noqa: BLE001
            result = ("error", f"{what}: {exc!r}")
        os.write(write_end, json.dumps(result).encode())
        os._exit(0)
    os.close(write_end)
    with os.fdopen(read_end) as fh:
        text = fh.read()
    _, status = os.waitpid(pid, 0)
    if os.WIFSIGNALED(status):
        sig = signal.Signals(os.WTERMSIG(status)).name
        return f"crash ({sig})", f"{what}: {sig}"
    return tuple(json.loads(text))


def run(n: int, seed: int, fork: bool = False) -> dict:
    """``n`` random edits from ``seed``: the summary (edited files, outcomes by kind, the fields
    whose accepted edits changed predictions, failures, CPU seconds). With ``fork``, each edit is
    loaded and used in a forked child, so that a crash is counted rather than fatal."""
    t0 = time.process_time()
    outcomes, changed, failures = collections.Counter(), collections.Counter(), []
    shm = Path("/dev/shm")
    with tempfile.TemporaryDirectory(dir=shm if shm.is_dir() else None) as tmp:
        fuzz = Fuzz(Path(tmp))
        rng = np.random.default_rng(seed)
        for i in range(n):
            path, what, checkpoint = fuzz.edit(i, rng)
            kind, failure = (_forked if fork else Fuzz.outcome)(fuzz, path, what, checkpoint)
            outcomes[kind] += 1
            if kind == "accepted, predictions changed":
                changed[" ".join(re.split(r"[[ ]", what, maxsplit=2)[:2])] += 1
            if failure:
                failures.append(failure)
    refused = sum(v for k, v in outcomes.items() if k.startswith("refused"))
    return {"edited_files": n, "seed": seed, "refused": refused,
            "accepted_no_effect": outcomes["accepted, no effect"],
            "accepted_predictions_changed": outcomes["accepted, predictions changed"],
            "crashes": sum(v for k, v in outcomes.items() if k.startswith("crash")),
            "outcomes": dict(sorted(outcomes.items())), "changed_by_field": dict(sorted(changed.items())),
            "failures": failures, "cpu_seconds": round(time.process_time() - t0, 1)}


if __name__ == "__main__":
    import warnings
    warnings.simplefilter("ignore")   # ConditionRangeWarning of edited normalisations
    args = [a for a in sys.argv[1:] if a != "--fork"]
    result = run(int(args[0]), int(args[1]), fork="--fork" in sys.argv)
    text = json.dumps(result, indent=1)
    if len(args) > 2:
        Path(args[2]).write_text(text + "\n")
    else:
        print(text)
