"""Issue 19: course limits, result store refusals, scheduler checks, the recorded
configuration, per-batch wall time, the per-worker scenario cache and the success rate."""

from __future__ import annotations

import functools
import socket
import sqlite3

import pytest

from rotorlab.campaign import Campaign, ParameterSpread, ResultStore, RunRecord, run_chunk
from rotorlab.campaign import campaign as cc
from rotorlab.errors import InvalidOptionError, ParameterError
from rotorlab.planning.course import MAX_CHECKPOINTS, course_from_dict

BASE = {
    "start": [0.0, 0.0, 1.0],
    "time_limit_s": 10.0,
    "volume_min": [-3.0, -3.0, 0.0],
    "volume_max": [3.0, 3.0, 3.0],
    "checkpoints": [[1.0, 0.0, 1.0], [1.0, 1.0, 1.0]],
}


@pytest.mark.parametrize(
    ("change", "needle"),
    [
        ({"checkpoints": [[0.0, 0.0, 1.0]]}, "from the start"),
        ({"checkpoints": [[1.0, 0.0, 1.0], [1.0, 0.0, 1.0]]}, "from checkpoint 1"),
        ({"radii_m": [0.1, 0.2, 0.3]}, "one radius per checkpoint (2)"),
        ({"radii_m": [[0.1, 0.2]]}, "one radius per checkpoint"),
        ({"time_limit_s": 1e9}, "at most 3600 s"),
        (
            {"checkpoints": [[0.01 * (i % 2), 0.0, 1.0 + 0.01 * i] for i in range(1, 102)]},
            f"at most {MAX_CHECKPOINTS} checkpoints",
        ),
    ],
)
def test_course_limits_say_what_is_wrong(change, needle):
    with pytest.raises(ParameterError, match=None) as exc:
        course_from_dict({**BASE, **change}, source="c.toml")
    assert needle in str(exc.value) and str(exc.value).startswith("c.toml: ")


def test_course_within_the_limits_is_accepted():
    c = course_from_dict({**BASE, "radii_m": [0.1, 0.2], "time_limit_s": 3600.0})
    assert c.segment_lengths.tolist() == [1.0, 1.0]


def test_store_refuses_what_is_not_a_result_store(tmp_path):
    with pytest.raises(InvalidOptionError, match="no result database"):
        ResultStore(tmp_path / "missing.sqlite", create=False)
    assert not (tmp_path / "missing.sqlite").exists()
    with pytest.raises(InvalidOptionError, match="is a directory"):
        ResultStore(tmp_path)
    junk = tmp_path / "junk.sqlite"
    junk.write_text("hello " * 200)
    with pytest.raises(InvalidOptionError, match="not a rotorlab result database"):
        ResultStore(junk)
    other = tmp_path / "other.sqlite"
    with sqlite3.connect(other) as con:
        con.execute("CREATE TABLE t (x)")
    with pytest.raises(InvalidOptionError, match="not a rotorlab result store"):
        ResultStore(other)
    with ResultStore(tmp_path / "ok.sqlite") as st:
        with pytest.raises(InvalidOptionError, match="2\\*\\*63"):
            st.register("c", n_runs=1, root_seed=2**63, config={})
    ResultStore(tmp_path / "ok.sqlite", create=False).close()


def test_check_scheduler_refuses_fast_on_127_0_0_1():
    for bad in ("notanaddress", "tcp://127.0.0.1", "udp://127.0.0.1:1", "tcp://h:99999"):
        with pytest.raises(InvalidOptionError):
            cc.check_scheduler(bad)
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    with pytest.raises(InvalidOptionError, match="no Dask scheduler"):
        cc.check_scheduler(f"127.0.0.1:{port}", timeout=1.0)
    with socket.socket() as silent:
        silent.bind(("127.0.0.1", 0))
        silent.listen()
        addr = f"tcp://127.0.0.1:{silent.getsockname()[1]}"
        with pytest.raises(InvalidOptionError, match="does not answer"):
            cc.check_scheduler(addr, timeout=0.5)
    with pytest.raises(InvalidOptionError, match="2\\*\\*63"):
        Campaign(_scenario, _dist, 2, "x.sqlite", root_seed=2**63)


def _scenario():
    from test_campaign import scenario  # tests/ is on sys.path (rootdir-less test modules)

    return scenario()


def _dist(rng, k):
    from test_campaign import offsets

    return offsets(rng, k)


def test_store_records_the_configuration_not_a_repr(tmp_path):
    spread = ParameterSpread({}, 0.0, x0=[0.0, 1.0], d_const_range={"m_payload": (0.0, 0.2)})
    fn = functools.partial(run_chunk, "a", k=3)
    camp = Campaign(
        fn, spread, 4, tmp_path / "c.sqlite", campaign_id="cid", config={"options": {"p": 1}}
    )
    camp.missing()  # registers the campaign
    with sqlite3.connect(tmp_path / "c.sqlite") as con:
        (cfg,) = con.execute("SELECT config FROM campaigns").fetchone()
    import json

    import rotorlab

    c = json.loads(cfg)
    assert c["campaign_id"] == "cid" and c["options"] == {"p": 1}
    assert c["rotorlab_version"] == rotorlab.__version__
    assert c["scenario_fn"] == {
        "function": "rotorlab.campaign.campaign.run_chunk",
        "args": ["a"],
        "keywords": {"k": 3},
    }
    assert c["distribution"]["type"].endswith("ParameterSpread")
    assert c["distribution"]["d_const_range"] == {"m_payload": [0.0, 0.2]}
    # another rotorlab version may resume; other options may not
    with sqlite3.connect(tmp_path / "c.sqlite") as con:
        con.execute("UPDATE campaigns SET config = ?", (cfg.replace(rotorlab.__version__, "0"),))
    camp.missing()
    with pytest.raises(InvalidOptionError, match="same settings"):
        Campaign(fn, spread, 4, tmp_path / "c.sqlite", campaign_id="cid").missing()


CALLS: list[int] = []


def counted_scenario():
    CALLS.append(1)
    return _scenario()


def test_run_chunk_builds_the_scenario_once_and_times_each_batch(monkeypatch):
    monkeypatch.setattr(cc, "SUB_BATCH", 2)
    monkeypatch.setattr(cc, "_SCENARIOS", {})
    CALLS.clear()
    a = run_chunk(counted_scenario, _dist, 8, 4, [0, 1, 2])
    b = run_chunk(counted_scenario, _dist, 8, 4, [3])
    assert len(CALLS) == 1  # built once in this process, reused by the second chunk
    assert a[0].wall_time == a[1].wall_time  # one vectorized batch of two runs
    assert all(r.wall_time > 0 for r in [*a, *b])


def test_summary_success_rate_counts_every_stored_run(tmp_path):
    db = tmp_path / "s.sqlite"
    camp = Campaign(_scenario, _dist, 5, db, campaign_id="s")
    camp.missing()

    def rec(k, status, finished=None):
        m = {} if finished is None else {"finished": finished, "t": float(k)}
        return RunRecord(k, f"0/{k}", {}, m, status, "", 1.0, 0.1)

    with ResultStore(db) as st:
        st.add_runs(
            "s",
            [
                rec(0, "completed", 1.0),
                rec(1, "completed", 1.0),
                rec(2, "completed", 0.0),
                rec(3, "diverged"),
            ],
        )
    s = camp.summary()
    assert s.success_metric == "finished"
    assert (s.success.k, s.success.n) == (2, 4)  # the diverged run is a failure
    assert (s.completed.k, s.completed.n) == (3, 4)
    assert s.metrics["t"].n == 3
    from rotorlab.cli import _summary_lines

    class Plan:
        campaign_id, varies = "s", "noise"

    lines = _summary_lines("x", Plan, s, db)
    assert any(line.startswith("success (finished = 1") and "2/4" in line for line in lines)
    t_line = next(line for line in lines if line.startswith("t: "))
    assert "95 % confidence interval of the mean" in t_line and "no value: 1 diverged" in t_line
    assert camp.summary(success="t").success.k == 1  # an explicit metric name
