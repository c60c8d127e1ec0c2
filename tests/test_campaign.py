"""rotorlab.campaign: batches equal single runs, the SQLite store, statistics, and a real
2-worker Dask LocalCluster campaign with a killed worker and a resume."""

from __future__ import annotations

import math
import os
import sqlite3
import sys
from pathlib import Path

import cloudpickle
import dask
import numpy as np
import pytest
from scipy import stats

from rotorlab.campaign import (
    Campaign,
    ResultStore,
    RunRecord,
    RunSpec,
    Scenario,
    mean_interval,
    run_chunk,
    run_generator,
    run_seed,
    simulate_batch,
    simulate_run,
    wilson_interval,
)
from rotorlab.design import lqr
from rotorlab.errors import InvalidOptionError
from rotorlab.laws import StateFeedback
from rotorlab.metrics import iae, itae
from rotorlab.modeling import linearize, operating_point
from rotorlab.models import Quadrotor6DOF
from rotorlab.sim import RK4, FullStateOutput, simulate
from rotorlab.sim.disturbances import ConstantDisturbance, StepDisturbance
from rotorlab.sim.sensors import Sensor

# Dask workers cannot import this test module: ship its functions by value.
cloudpickle.register_pickle_by_value(sys.modules[__name__])

DT_LAW = 0.01
MODEL = Quadrotor6DOF.preset("003")
X_EQ = MODEL.hover_state()
U_EQ = MODEL.hover_input()


def make_law() -> StateFeedback:
    sysd = linearize(MODEL, operating_point(MODEL, X_EQ, U_EQ)).discretize(DT_LAW, method="zoh")
    return StateFeedback(lqr(sysd, np.eye(12), np.eye(4)).K, x_eq=X_EQ, u_eq=U_EQ)


LAW = make_law()
PLANT = FullStateOutput(MODEL)


def offsets(rng: np.random.Generator, k: int) -> RunSpec:
    """Initial position and attitude offsets, payload (mass ±20 %) as a disturbance."""
    x0 = X_EQ.copy()
    x0[0:3] = rng.uniform(-0.5, 0.5, 3)
    x0[6:9] = rng.uniform(-0.1, 0.1, 3)
    dm = rng.uniform(-0.2, 0.2) * MODEL.params.m
    return RunSpec(x0=x0, u0=U_EQ, d_const={"m_payload": dm}, info={"dm": dm})


def mixed(rng: np.random.Generator, k: int) -> RunSpec:
    """Everything at once: two parameter groups, per-run step disturbances."""
    spec = offsets(rng, k)
    dist = StepDisturbance(("A_x",), (rng.uniform(0.0, 0.3),), (rng.uniform(-0.2, 0.2),))
    return RunSpec(
        x0=spec.x0,
        u0=spec.u0,
        params={"drag": 0.1} if k % 3 == 0 else {},
        d_const=spec.d_const,
        disturbances=(dist,),
    )


SENSORS = (
    Sensor(("x", "y", "z", "vx", "vy", "vz"), noise_variance=1e-6),
    Sensor(("phi", "theta", "psi", "p", "q", "r"), noise_variance=1e-6),
)
OPTS = {"t_final": 0.5, "dt_law": DT_LAW, "integrator": RK4(dt=0.005)}


def test_run_generator_is_the_spawned_child() -> None:
    children = np.random.SeedSequence(42).spawn(5)
    for k, child in enumerate(children):
        a = np.random.default_rng(child).standard_normal(4)
        b = run_generator(42, k).standard_normal(4)
        np.testing.assert_array_equal(a, b)  # the same PCG64 state: bitwise equal
    assert run_seed(42, 3).spawn_key == (3,)
    with pytest.raises(InvalidOptionError, match="root_seed"):
        run_seed(-1, 0)


@pytest.mark.parametrize(("sample", "sensors"), [(offsets, None), (mixed, SENSORS)])
def test_batch_equals_single_runs(sample, sensors) -> None:
    n = 6
    b = simulate_batch(PLANT, LAW, n_runs=n, sample=sample, root_seed=7, sensors=sensors, **OPTS)
    assert b.result.x.shape[1] == n and b.runs == tuple(range(n))
    for i in range(n):
        one = simulate_run(PLANT, LAW, k=i, sample=sample, root_seed=7, sensors=sensors, **OPTS)
        col = b.run(i)
        assert col.outcome == one.outcome
        # same operations on stacked arrays; only the law's matrix product may sum in a
        # different order for a batch: round-off of 12-term dot products, ~1e-15 relative
        np.testing.assert_allclose(col.x, one.x, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(col.y, one.y, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(col.d, one.d, rtol=0, atol=0)
    # a chunk (a subset of run indices) gives the same runs: reproducible alone
    sub = simulate_batch(
        PLANT, LAW, n_runs=n, sample=sample, root_seed=7, sensors=sensors, runs=[4, 1], **OPTS
    )
    np.testing.assert_allclose(sub.run(0).x, b.run(4).x, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(sub.run(1).y, b.run(1).y, rtol=1e-12, atol=1e-12)


def test_simulate_run_is_a_plain_simulate_call() -> None:
    """Run k alone, built by hand from its generator, equals simulate_run (not circular)."""
    k = 3
    rng = np.random.default_rng(np.random.SeedSequence(11).spawn(k + 1)[k])
    spec = mixed(rng, k)
    model = FullStateOutput(Quadrotor6DOF(MODEL.params.replace(drag=0.1)))

    dists = [ConstantDisturbance(("m_payload",), spec.d_const["m_payload"]), *spec.disturbances]
    ref = simulate(
        model, LAW, x0=spec.x0, u0=spec.u0, sensors=SENSORS, disturbances=dists, rng=rng, **OPTS
    )
    got = simulate_run(PLANT, LAW, k=k, sample=mixed, root_seed=11, sensors=SENSORS, **OPTS)
    np.testing.assert_array_equal(got.x, ref.x)  # the identical computation: bitwise
    np.testing.assert_array_equal(got.y, ref.y)


def test_bad_batch_arguments() -> None:
    with pytest.raises(InvalidOptionError, match="outside"):
        simulate_batch(PLANT, LAW, n_runs=3, sample=offsets, root_seed=0, runs=[3], **OPTS)
    with pytest.raises(InvalidOptionError, match="repeated"):
        simulate_batch(PLANT, LAW, n_runs=3, sample=offsets, root_seed=0, runs=[1, 1], **OPTS)
    with pytest.raises(TypeError, match="RunSpec"):
        simulate_batch(PLANT, LAW, n_runs=2, sample=lambda g, k: X_EQ, root_seed=0, **OPTS)


def record(k: int, value: float) -> RunRecord:
    return RunRecord(k, f"0/{k}", {"a": k}, {"m": value}, "completed", "ok", 1.0, 0.1)


def test_store_rows_wal_and_refusals(tmp_path: Path) -> None:
    db = tmp_path / "c.sqlite"
    with ResultStore(db) as st:
        st.register("c", n_runs=4, root_seed=1, config={"s": "x"})
        st.add_runs("c", [record(0, 1.0), record(2, math.nan)])
        assert st.missing_runs("c", 4) == [1, 3]
        with pytest.raises(sqlite3.IntegrityError):
            st.add_runs("c", [record(3, 1.0), record(2, 2.0)])  # one transaction: all or none
        assert st.missing_runs("c", 4) == [1, 3]
        assert st.metric("c", "m") == [1.0, None]  # NaN stored as JSON null
        with pytest.raises(InvalidOptionError, match="same settings"):
            st.register("c", n_runs=5, root_seed=1, config={"s": "x"})
    con = sqlite3.connect(db)
    assert con.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    con.close()


def test_mean_and_wilson_intervals_match_scipy() -> None:
    rng = np.random.default_rng(5)
    v = rng.normal(3.0, 2.0, 17)
    ci = mean_interval([*v, math.nan, None], confidence=0.9)
    lo, hi = stats.t.interval(0.9, 16, loc=np.mean(v), scale=stats.sem(v))
    assert ci.n == 17
    # the same formula evaluated two ways: round-off only
    assert (ci.low, ci.high) == pytest.approx((lo, hi), rel=1e-13)
    for k, n in [(0, 10), (8, 10), (10, 10), (37, 50)]:
        w = wilson_interval(k, n, confidence=0.95)
        ref = stats.binomtest(k, n).proportion_ci(0.95, method="wilson")
        assert (w.low, w.high) == pytest.approx((ref.low, ref.high), abs=1e-12)
    assert mean_interval([1.0]).high == math.inf


# ---------------------------------------------------------------- campaign on Dask
T_SCN = 0.3


def scenario() -> Scenario:
    def metrics(res):
        return {"iae_z": iae(res, output="z"), "itae_phi": itae(res, output="phi")}

    return Scenario(
        model=PLANT,
        law=LAW,
        t_final=T_SCN,
        dt_law=DT_LAW,
        integrator=RK4(dt=0.005),
        metrics=metrics,
    )


class KillOnce:
    """A distribution that kills the worker process sampling run ``k`` the first time."""

    def __init__(self, marker: Path, k: int, parent: int) -> None:
        self.marker, self.k, self.parent = marker, k, parent

    def __call__(self, rng: np.random.Generator, k: int) -> RunSpec:
        if k == self.k and os.getpid() != self.parent and not self.marker.exists():
            self.marker.write_text("killed")
            os._exit(1)
        return offsets(rng, k)


def test_default_local_cluster_campaign(tmp_path: Path) -> None:
    camp = Campaign(scenario, offsets, 8, tmp_path / "d.sqlite", root_seed=1)
    rep = camp.run()
    assert rep.complete and rep.ran == tuple(range(8))
    with pytest.raises(InvalidOptionError, match="resume"):
        Campaign(scenario, offsets, 8, tmp_path / "other.sqlite").resume()


@pytest.fixture(scope="module")
def cluster():
    from dask.distributed import LocalCluster

    # no retries: the task on a killed worker fails (KilledWorker) instead of rerunning
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
        c = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0")
    yield c
    c.close()


def test_killed_worker_leaves_a_consistent_resumable_database(cluster, tmp_path: Path) -> None:
    n = 24
    db = tmp_path / "mc.sqlite"
    dist = KillOnce(tmp_path / "marker", 9, os.getpid())
    seen: list[tuple[int, int]] = []
    camp = Campaign(
        scenario,
        dist,
        n,
        db,
        campaign_id="kill",
        root_seed=3,
        scheduler=cluster.scheduler_address,
        chunk_size=4,
        progress=lambda d, t: seen.append((d, t)),
    )
    rep = camp.run()
    assert (tmp_path / "marker").exists()
    # the chunk of run 9 died with its worker (a chunk finished on that worker but not yet
    # gathered by the client can be lost with it too): whole chunks are missing
    missing = set(rep.missing)
    assert {8, 9, 10, 11} <= missing
    assert all({4 * (k // 4) + j for j in range(4)} <= missing for k in missing)
    assert any("KilledWorker" in e for e in rep.errors)
    assert set(rep.ran) == set(range(n)) - missing
    assert seen[-1] == (n - len(missing), n)
    stored = camp.records()
    assert [r.run for r in stored] == sorted(rep.ran)  # exactly the gathered runs, once each
    # resume computes only the missing chunks
    rep2 = camp.resume()
    assert rep2.ran == rep.missing and rep2.complete
    stored = camp.records()
    assert [r.run for r in stored] == list(range(n))
    # the rows equal an uninterrupted in-process computation of the same runs
    local = run_chunk(scenario, offsets, n, 3, list(range(n)))
    for a, b in zip(stored, local, strict=True):
        assert (a.seed, a.status, a.params) == (b.seed, b.status, b.params)
        for name in ("iae_z", "itae_phi"):
            # chunks of 4 vs one batch of 24: matrix-product round-off only
            assert a.metrics[name] == pytest.approx(b.metrics[name], rel=1e-10)
    s = camp.summary()
    assert s.n_stored == n and s.status_counts == {"completed": n}
    assert s.completed.p == 1.0 and s.completed.low < 1.0
    iaes = [r.metrics["iae_z"] for r in local]
    assert s.metrics["iae_z"].mean == pytest.approx(np.mean(iaes), rel=1e-10)  # as above
    assert s.metrics["iae_z"].low < s.metrics["iae_z"].mean < s.metrics["iae_z"].high
    assert camp.run().ran == ()  # nothing left to do


@pytest.mark.parametrize("sensors", [None, SENSORS])
def test_compiled_batch_equals_numpy_loop(sensors) -> None:
    # the d_const payload and per-run white-noise sensors run in one compiled call; the
    # NumPy loop (fast=False, run-by-run sensor draws from each run's generator) is the
    # reference
    kw = {**OPTS, "n_runs": 4, "sample": offsets, "root_seed": 3, "sensors": sensors}
    a = simulate_batch(PLANT, LAW, fast=True, **kw)
    b = simulate_batch(PLANT, LAW, fast=False, **kw)
    assert a.result.outcomes == b.result.outcomes
    for name in ("x", "y", "u", "d"):
        # same expressions; sin/cos within 1 ulp and the law's dot products summed in
        # another order: ~1e-16 relative per step over 50 law steps
        np.testing.assert_allclose(
            getattr(a.result, name), getattr(b.result, name), rtol=1e-12, atol=1e-12
        )
    for i in range(4):  # the metrics a campaign stores agree too
        assert iae(a.run(i), output="z") == pytest.approx(iae(b.run(i), output="z"), rel=1e-10)


def test_default_chunks_are_eight_per_worker(tmp_path: Path) -> None:
    from dask.distributed import Client, LocalCluster

    seen: list[int] = []
    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=False, dashboard_address=":0"
    ) as cluster:
        with Client(cluster):
            camp = Campaign(
                scenario,
                offsets,
                8,
                tmp_path / "chunks.sqlite",
                root_seed=1,
                scheduler=cluster.scheduler_address,
                progress=lambda done, total: seen.append(done),
            )
            rep = camp.run()
    assert rep.complete and rep.ran == tuple(range(8))
    assert sorted(seen) == list(range(1, 9))  # eight per worker, at least one run: 8 of 1


def test_run_chunk_sub_batches_equal_one_batch(monkeypatch) -> None:
    import rotorlab.campaign.campaign as cc

    runs = [5, 0, 3, 2, 7]
    one = run_chunk(scenario, offsets, 8, 4, runs)
    monkeypatch.setattr(cc, "SUB_BATCH", 2)  # three simulate_batch calls: 2 + 2 + 1 runs
    parts = run_chunk(scenario, offsets, 8, 4, runs)
    assert [r.run for r in parts] == runs
    for a, b in zip(one, parts, strict=True):
        assert (a.seed, a.params, a.status) == (b.seed, b.params, b.status)
        for name, v in a.metrics.items():
            # the same compiled runs in another batch: round-off of the law's dot products
            assert b.metrics[name] == pytest.approx(v, rel=1e-10)
    with pytest.raises(InvalidOptionError, match="each index once"):
        run_chunk(scenario, offsets, 8, 4, [1, 1])
