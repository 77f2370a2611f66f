"""The experiment runner (runs, sweeps on a process pool and on Dask, resuming, averaging) and the
``xcsf-experiments`` command."""
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import tasks.experiments.function_runs as ex
from tasks.cli.experiments import main
from tasks.experiments.function_runs import RunSpec, aggregate, load_records, run_one, run_sweep, spec_path

ROOT = Path(__file__).resolve().parents[2]


def tiny(**kw):
    base = dict(function="f2", k=2, m=2, a=1.0, b=1.0, n_max=100, iterations=2500,
                compaction_iteration=2000, eval_every=500, n_test=200, seed=0)
    base.update(kw)
    return RunSpec(**base)


def curves_equal(r1, r2):
    return r1["curves"] == r2["curves"] and r1["final"] == r2["final"]


# ---------------------------------------------------------------------------------------- specs
def test_spec_identity_and_roundtrip():
    s = tiny(params={"beta": 0.2, "tau": 0.5})
    assert s == tiny(params={"tau": 0.5, "beta": 0.2})
    assert s.name() == tiny(params={"tau": 0.5, "beta": 0.2}).name()
    assert s.name().startswith("f2_k2_m2_a1_b1_N100_it2500_c2000_s0_")
    assert tiny(seed=1).name() != tiny(seed=0).name()
    assert tiny(b=2.0).name() != tiny().name()
    assert RunSpec.from_dict(json.loads(json.dumps(s.to_dict()))) == s
    assert s.xcsf_kwargs() == {"beta": 0.2, "tau": 0.5, "n_max": 100, "eps0": 0.01,
                               "compaction_iteration": 2000, "random_state": 0}
    assert "seed" not in s.config()


@pytest.mark.parametrize("kw, match", [
    (dict(function="f9"), "function='f9'"),
    (dict(function="f3", m=3, k=2), "m <= k"),
    (dict(m=0), "m=0"),
    (dict(iterations=0), "iterations=0"),
    (dict(seed=-1), "seed=-1"),
    (dict(snapshots=(3000,)), "snapshot iteration 3000"),
    (dict(compaction_iteration=-5), "compaction_iteration=-5"),
    (dict(params={"n_max": 5}), "params may not set"),
    (dict(a=float("nan")), "a=nan"),
])
def test_spec_validation(kw, match):
    with pytest.raises(ValueError, match=match):
        tiny(**kw)


# ---------------------------------------------------------------------------------------- one run
def test_run_one_curves_and_determinism():
    spec = tiny(snapshots=(1500,), keep_final_population=True)
    r1 = run_one(spec)
    c = r1["curves"]
    assert c["iterations"] == [500, 1000, 1500, 2000, 2500]
    assert len(c["test_error"]) == len(c["macro"]) == len(c["micro"]) == 5
    assert all(np.isfinite(c["test_error"])) and all(e > 0 for e in c["test_error"])
    assert all(1 <= m <= u <= 100 for m, u in zip(c["macro"], c["micro"]))
    assert r1["final"]["macro"] == c["macro"][-1] and r1["final"]["summary"]["iterations"] == 2500
    comp = r1["compaction"]
    assert comp["iteration"] == 2000 and comp["macro_before"] == c["macro"][3]
    assert comp["macro_after"] == c["macro"][-1]
    assert r1["final"]["summary"]["compacting"] is True
    # populations: the snapshot and the final one, sized like the macro count at that time
    assert len(r1["populations"]["1500"]["center"]) == c["macro"][2]
    assert len(r1["populations"]["final"]["center"]) == c["macro"][-1]
    rot = np.asarray(r1["populations"]["final"]["rotation"])
    np.testing.assert_allclose(rot @ rot.transpose(0, 2, 1), np.broadcast_to(np.eye(2), rot.shape),
                               atol=1e-12)
    r2 = run_one(spec)
    assert curves_equal(r1, r2) and r1["populations"] == r2["populations"]
    r3 = run_one(tiny(seed=1, snapshots=(1500,), keep_final_population=True))
    assert r3["curves"]["test_error"] != c["test_error"]
    json.dumps(r1)   # JSON-able


def test_run_one_uneven_eval_points_and_no_compaction():
    r = run_one(tiny(iterations=1300, compaction_iteration=None, eval_every=500, function="f1"))
    assert r["curves"]["iterations"] == [500, 1000, 1300]
    assert r["compaction"] is None and r["final"]["summary"]["compacting"] is False


def test_run_one_test_error_matches_model():
    """The recorded error is the mean absolute error on the run's own fixed test set."""
    spec = tiny(iterations=1000, eval_every=1000, compaction_iteration=None)
    from tasks.experiments.functions import sample
    from xcsf import XCSF
    test = sample(spec.function, spec.n_test, spec.k, spec.m, spec.a, spec.b,
                  np.random.default_rng(np.random.SeedSequence([spec.seed, 0])))
    rng = np.random.default_rng(np.random.SeedSequence([spec.seed, 1]))
    model = XCSF(**spec.xcsf_kwargs())
    ctx, inp, out = sample(spec.function, 1000, spec.k, spec.m, spec.a, spec.b, rng)
    model.partial_fit(inp, out, context=ctx)
    err = np.abs(model.predict(test[1], context=test[0]) - test[2]).mean()
    assert run_one(spec)["curves"]["test_error"] == [err]


# ---------------------------------------------------------------------------------------- sweeps
def sweep_specs():
    return [tiny(seed=0), tiny(seed=1), tiny(seed=0, function="f1", m=1)]


def test_process_sweep_saves_resumes_and_aggregates(tmp_path):
    specs = sweep_specs()
    recs = run_sweep(specs, tmp_path, backend="process", jobs=2, progress=False)
    files = sorted(tmp_path.glob("*.json"))
    assert [f.name for f in files] == sorted(f"{s.name()}.json" for s in specs)
    assert not list(tmp_path.glob("*.tmp"))
    # the worker processes computed exactly what an in-process run computes
    assert curves_equal(recs[1], run_one(specs[1]))
    saved = json.loads(spec_path(specs[0], tmp_path).read_text())
    assert curves_equal(saved, recs[0])

    # resume: delete one file; only that run is computed again
    mtimes = {f.name: f.stat().st_mtime_ns for f in files}
    victim = spec_path(specs[1], tmp_path)
    victim.unlink()
    recs2 = run_sweep(specs, tmp_path, backend="process", jobs=2, progress=False)
    assert victim.exists()
    for f in files:
        if f != victim:
            assert f.stat().st_mtime_ns == mtimes[f.name]
    assert all(curves_equal(a, b) for a, b in zip(recs, recs2))

    # aggregate: the mean over the two seeds of the f2 config, from the files themselves
    agg = aggregate(tmp_path)
    assert len(agg["configs"]) == 2
    f2 = next(e for e in agg["configs"] if e["config"]["function"] == "f2")
    assert f2["n_runs"] == 2 and f2["seeds"] == [0, 1]
    per_run = [json.loads(spec_path(s, tmp_path).read_text()) for s in specs[:2]]
    for key in ("test_error", "macro", "micro"):
        rows = np.array([r["curves"][key] for r in per_run], float)
        np.testing.assert_allclose(f2[key]["mean"], rows.mean(axis=0), rtol=0, atol=1e-15)
        np.testing.assert_allclose(f2[key]["std"], rows.std(axis=0), rtol=0, atol=1e-12)
    assert f2["final"]["macro"] == pytest.approx(np.mean([r["final"]["macro"] for r in per_run]))
    assert f2["compaction"]["macro_before"] == pytest.approx(
        np.mean([r["compaction"]["macro_before"] for r in per_run]))
    f1 = next(e for e in agg["configs"] if e["config"]["function"] == "f1")
    assert f1["n_runs"] == 1 and f1["test_error"]["std"] == [0.0] * 5
    assert aggregate(recs)["configs"][0]["test_error"] == f2["test_error"]


def test_resume_counts_runs_and_recomputes_bad_files(tmp_path, monkeypatch):
    calls = []
    real = ex.run_one

    def counting(spec):
        calls.append(spec.name())
        return real(spec)

    monkeypatch.setattr(ex, "run_one", counting)
    specs = sweep_specs()
    run_sweep(specs, tmp_path, backend="serial", progress=False)
    assert len(calls) == 3
    calls.clear()
    run_sweep(specs, tmp_path, backend="serial", progress=False)
    assert calls == []
    spec_path(specs[2], tmp_path).unlink()
    spec_path(specs[0], tmp_path).write_text('{"truncated')          # a file cut off mid-write
    with pytest.warns(UserWarning, match="unreadable"):
        run_sweep(specs, tmp_path, backend="serial", progress=False)
    assert sorted(calls) == sorted([specs[0].name(), specs[2].name()])


def test_failed_run_keeps_the_others(tmp_path, monkeypatch):
    real = ex.run_one

    def flaky(spec):
        if spec.seed == 1:
            raise FloatingPointError("boom")
        return real(spec)

    monkeypatch.setattr(ex, "run_one", flaky)
    specs = sweep_specs()
    with pytest.raises(RuntimeError, match="1 of 3 runs failed.*boom"):
        run_sweep(specs, tmp_path, backend="serial", progress=False)
    assert spec_path(specs[0], tmp_path).exists() and spec_path(specs[2], tmp_path).exists()
    assert not spec_path(specs[1], tmp_path).exists()


def test_dask_local_cluster_matches_process_engine(tmp_path):
    pytest.importorskip("distributed")
    specs = sweep_specs()
    dask_recs = run_sweep(specs, tmp_path / "dask", backend="dask", jobs=2, progress=False,
                          cluster_kwargs={"processes": False})
    assert len(list((tmp_path / "dask").glob("*.json"))) == 3
    serial = [run_one(s) for s in specs]
    for d, s in zip(dask_recs, serial):
        assert curves_equal(d, s)
    # the process pool gave the same curves in the test above; here compare on one run directly
    proc = run_sweep(specs[:1], tmp_path / "proc", backend="process", jobs=1, progress=False)
    assert curves_equal(proc[0], dask_recs[0])


def test_dask_with_an_existing_client(tmp_path):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        recs = run_sweep(sweep_specs()[:1], tmp_path, backend="dask", address=client, progress=False)
        assert client.status == "running"   # a client we were handed is not closed
        recs2 = run_sweep(sweep_specs()[:1], tmp_path / "b", backend="dask",
                          address=cluster.scheduler_address, progress=False)
    assert curves_equal(recs[0], recs2[0])



def test_load_records_skips_other_json(tmp_path):
    run_sweep(sweep_specs()[:1], tmp_path, backend="serial", progress=False)
    (tmp_path / "figure2.json").write_text(json.dumps({"configs": []}))
    (tmp_path / "broken.json").write_text("{")
    assert len(load_records(tmp_path)) == 1


def test_ellipse_geometry_matches_the_model():
    """The drawn ellipse (at scale 1) is the model's matching boundary d2 = 1."""
    from tasks.experiments.functions import sample
    from tasks.plots.functions import ellipse_params
    from xcsf import XCSF
    from xcsf.learning import distances

    ctx, inp, out = sample("f3", 3000, 2, 2, rng=0)
    model = XCSF(n_max=80, random_state=0).fit(inp, out, context=ctx)
    pop = model.classifiers()
    c, w, h, ang = ellipse_params(pop, scale=1.0)
    c2, w2, h2, _ = ellipse_params(pop, scale=0.2)
    np.testing.assert_allclose(w2, 0.2 * w)
    np.testing.assert_allclose(h2, 0.2 * h)
    np.testing.assert_array_equal(c2, c)
    n = len(c)
    d2 = np.empty(model.population_.center.shape[0])
    for i in range(n):
        t = np.radians(ang[i])
        u = np.array([np.cos(t), np.sin(t)])
        v = np.array([-np.sin(t), np.cos(t)])
        for point in (c[i] + 0.5 * w[i] * u, c[i] - 0.5 * w[i] * u, c[i] + 0.5 * h[i] * v,
                      c[i] + 0.5 * w[i] * np.cos(0.3) * u + 0.5 * h[i] * np.sin(0.3) * v):
            distances(model.population_, model.params_, point, d2)
            assert d2[i] == pytest.approx(1.0, rel=1e-9)


# ---------------------------------------------------------------------------------------- command
def test_figure2_command(tmp_path, capsys):
    out = tmp_path / "fig2"
    rc = main(["figure2", "--runs", "1", "--iterations", "1500", "--compaction-iteration", "1000",
               "--n-max", "60", "--eval-every", "500", "--n-test", "100", "--backend", "serial",
               "--no-progress", "--out", str(out)])
    assert rc == 0
    assert len(list((out / "runs").glob("*.json"))) == 18
    agg = json.loads((out / "figure2.json").read_text())
    assert len(agg["configs"]) == 18
    assert {(e["config"]["function"], e["config"]["m"], e["config"]["a"]) for e in agg["configs"]} \
        == {(f, m, a) for f in ("f1", "f2", "f3") for m in (1, 2, 3) for a in (1.0, 2.0)}
    assert all(e["config"]["k"] == 3 and e["config"]["b"] == 1.0 for e in agg["configs"])
    png = out / "figure2.png"
    assert png.stat().st_size > 10_000 and png.read_bytes()[:4] == b"\x89PNG"
    printed = capsys.readouterr().out
    assert "f3 m=3 a=2 b=1" in printed and "macro before" in printed


def test_figure13_command(tmp_path, capsys):
    out = tmp_path / "fig13"
    rc = main(["figure13", "--iterations", "1500", "--compaction-iteration", "1000", "--snapshot", "900",
               "--n-max", "60", "--eval-every", "500", "--n-test", "100", "--backend", "serial",
               "--no-progress", "--out", str(out)])
    assert rc == 0
    for name in ("figure1.png", "figure3.png"):
        assert (out / name).read_bytes()[:4] == b"\x89PNG"
    summary = json.loads((out / "figure13.json").read_text())
    assert [(r["function"], r["m"]) for r in summary["runs"]] == [("f1", 1), ("f3", 1), ("f3", 2)]
    assert summary["runs"][1]["b"] == pytest.approx(2 * np.pi)
    recs = load_records(out / "runs")
    assert len(recs) == 3 and all({"900", "final"} <= set(r["populations"]) for r in recs)
    assert all(r["spec"]["k"] == 2 for r in recs)


@pytest.mark.parametrize("argv, match", [
    (["figure2", "--runs", "0"], "--runs must be >= 1"),
    (["figure2", "--backend", "spark"], "invalid choice: 'spark'"),
    (["figure2", "--iterations", "ten"], "--iterations must be an integer"),
    (["figure9"], "invalid choice: 'figure9'"),
    ([], "required"),
])
def test_bad_arguments_exit_with_one_line(argv, match, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and match in err[0]


def test_bad_values_report_one_line_without_traceback(tmp_path):
    env = dict(os.environ, PYTHONPATH=str(ROOT), MUJOCO_GL="disable")
    proc = subprocess.run(
        [sys.executable, "-m", "tasks.cli.experiments", "figure13", "--iterations", "1000",
         "--snapshot", "2000", "--out", str(tmp_path)],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode != 0
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "--snapshot (2000) must not exceed --iterations (1000)" in lines[0]


# ---------------------------------------------------------------------------------------- the claims
@pytest.mark.slow
def test_f2_full_run_reaches_target_error():
    """Figure 2(b): f2 with N = 6400 ends below 0.01 after 500k iterations (compaction at 400k)."""
    rec = run_one(RunSpec("f2", k=3, m=1, a=1.0, b=1.0, n_max=6400, iterations=500_000,
                          compaction_iteration=400_000, seed=0))
    assert rec["final"]["test_error"] < 0.01
    assert rec["compaction"]["macro_after"] < 0.5 * rec["compaction"]["macro_before"]
    assert rec["compaction"]["error_after"] <= rec["compaction"]["error_before"] * 1.05


def test_result_files_are_readable_by_others(tmp_path):
    from xcsf._files import write_json

    old = os.umask(0o022)
    try:
        write_json(tmp_path / "r.json", {"a": 1})
    finally:
        os.umask(old)
    assert (tmp_path / "r.json").stat().st_mode & 0o777 == 0o644
    assert json.loads((tmp_path / "r.json").read_text()) == {"a": 1}
    assert [p.name for p in tmp_path.iterdir()] == ["r.json"]
