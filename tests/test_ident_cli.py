"""``rotorlab identify`` and ``rotorlab run pendulum-ident`` (reference 002 chapter 2)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from rotorlab.cli import app
from rotorlab.ident import cosine_experiment, simulate_experiment, write_log
from rotorlab.ident.rigs import load_params
from rotorlab.models import WheelPendulum, WheelPendulumParams

runner = CliRunner()


def _one_line_error(result, needle):
    assert result.exit_code == 2, result.output
    out = result.output.strip()
    assert "Traceback" not in out
    assert len(out.splitlines()) == 1, out
    assert out.startswith("error: ")
    assert needle in out, out


def _truth() -> WheelPendulumParams:
    """Defaults but the first arm's L1, m1, c1 (J1 = m1 L1^2): what --free L1,m1,c1 finds."""
    d = WheelPendulumParams()
    L1, m1 = d.L1 * 1.05, d.m1 * 0.93
    return d.replace(L1=L1, m1=m1, c1=d.c1 * 1.1, J1=m1 * L1**2)


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    d = tmp_path_factory.mktemp("logs")
    plant = WheelPendulum(_truth())
    paths = []
    for w in (7.0, 45.0, 18.0):
        exp = cosine_experiment(plant, w, amplitude=0.1, t_final=3.0)
        log = simulate_experiment(plant, exp, substeps=4)  # run_experiment's RK4(dt/4)
        paths.append(write_log(log, d / f"cos{w:g}.csv"))
    return paths


def test_identify_writes_parameters_report_and_figures(logs, tmp_path) -> None:
    out = tmp_path / "id"
    result = runner.invoke(
        app,
        [
            "identify", "pendulum", str(logs[0]), str(logs[1]), "--free", "L1,m1,c1",
            "--validate", str(logs[2]), "--out", str(out),
        ],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    assert "fit (validation) cos18: alpha 100.0 %" in result.output
    for f in ("identified.toml", "report.json", "report.txt", "fit_training.png",
              "fit_validation.png", "residuals.png"):  # fmt: skip
        assert (out / f).is_file(), f
    truth = _truth()
    got = load_params(out / "identified.toml", WheelPendulumParams)
    for n in ("L1", "m1", "c1", "J1"):
        # noise-free logs from the same integrator: the optimizer's tolerance
        assert getattr(got, n) == pytest.approx(getattr(truth, n), rel=1e-6), n
    assert got.L2 == WheelPendulumParams().L2  # fixed parameters kept
    text = (out / "identified.toml").read_text()
    assert "L1 = " in text and "identified: std error" in text and "J1 = " in text
    assert "tied: computed from the identified parameters" in text
    rep = json.loads((out / "report.json").read_text())
    assert set(rep["parameters"]) == {"L1", "m1", "c1"}
    assert rep["parameters"]["c1"]["unit"] == "N m s"
    assert rep["validation"][0]["fit_percent"]["beta"] > 99.99


def _identify(log, out):
    return runner.invoke(app, ["identify", "pendulum", str(log), "--free", "L1", "--out", str(out)])


def test_identify_user_errors_are_one_line(logs, tmp_path) -> None:
    good = str(logs[0])
    base = ["identify", "pendulum", good, "--out", str(tmp_path / "o")]
    _one_line_error(runner.invoke(app, [*base, "--free", "L1,L9"]), "no parameter(s) ['L9']")
    _one_line_error(
        runner.invoke(app, ["identify", "tractor", good, "--free", "L1", "--out", str(tmp_path)]),
        "unknown rig 'tractor'",
    )
    _one_line_error(runner.invoke(app, [*base, "--free", ","]), "--free needs")
    _one_line_error(runner.invoke(app, [*base, "--free", "L1", "--x0", "warm"]), "--x0 must be")
    _one_line_error(
        runner.invoke(app, [*base, "--free", "L1", "--free-x0", "gamma"]), "no state(s) ['gamma']"
    )
    bad = tmp_path / "bad.csv"
    bad.write_text("t [s],u [N m],alpha [rad]\n0,0,0\n0.01,0,0\n")
    _one_line_error(
        _identify(bad, tmp_path),
        "missing column(s) ['beta']",
    )
    bad.write_text("t [s],u [N m],alpha [rad],beta [rad]\n0,0,0,0\n0.01,0,nan,0\n")
    _one_line_error(
        _identify(bad, tmp_path),
        "data row 1 (line 3)",
    )
    bad.write_text("t [s],u [N m],alpha [rad],beta [rad]\n0,0,0,0\n0.02,0,0,0\n0.01,0,0,0\n")
    _one_line_error(
        _identify(bad, tmp_path),
        "not strictly increasing at data row 2",
    )
    f = tmp_path / "a-file"
    f.write_text("x")
    _one_line_error(runner.invoke(app, [*base[:3], "--free", "L1", "--out", str(f)]), "--out")
    assert not (tmp_path / "o").exists()  # nothing written on a user error


def test_run_pendulum_ident_reproduces_002s_steps(tmp_path) -> None:
    """The whole 002 pipeline on simulated experiments with 002-like encoders (seed 0)."""
    result = runner.invoke(app, ["run", "pendulum-ident", "--out", str(tmp_path), "--json"])
    assert result.exit_code == 0, result.output
    rep = json.loads(result.output)
    s1, s2, s3 = rep["step1_drop_test"], rep["step2_first_arm"], rep["step3_six_parameters"]
    # step 1: the reduced drop-test model's period is the true free swing's (002: 0.595 s on
    # its rig); its L2 is within 3 % of the truth: the reduced model ignores the coupling
    assert s1["period_s"] == pytest.approx(2 * np.pi * np.sqrt(s1["L2"] / 9.81), rel=0.01)
    assert s1["L2"] == pytest.approx(s1["true_L2"], rel=0.03)
    # step 2: the reduced first-arm model is biased (002's were initial guesses): 10 %
    for n in ("L1", "m1", "c1"):
        assert s2[n] == pytest.approx(s2["true"][n], rel=0.10), n
    # step 3: every parameter within its 95 % interval for this seed, and the well
    # determined ones (se < 1 %) within 1 % of the truth
    for n, r in s3.items():
        assert r["in_ci95"], (n, r)
        if r["std_error"] < 0.01 * r["true"]:
            assert abs(r["relative_error"]) < 0.01, (n, r)
    val = {c["name"]: c["fit_percent"] for c in rep["validation_fit_percent"]}
    assert set(val) == {"cos6", "cos18", "cos30", "cos72"}
    # 002's shape: high fits at low frequency, falling with frequency
    assert val["cos6"]["alpha"] > 90 and val["cos72"]["alpha"] < val["cos6"]["alpha"]
    assert (tmp_path / "identified.toml").is_file() and (tmp_path / "fit_validation.png").is_file()
    # the black-box path (N4SID from PRBS experiments) validates close to the grey box
    # (within 12 points of fit: it has 4 states and the right structure, minus the
    # nonlinearity), ARX(2, 2, 1) lower
    bb = rep["blackbox_validation_fit_percent"]
    assert set(bb) == set(val)
    for name in ("cos18", "cos30"):
        for out in ("alpha", "beta"):
            assert bb[name]["n4sid"][out] > val[name][out] - 12, (name, out)


@pytest.mark.slow
def test_pendulum_mpc_flies_identified_parameters(tmp_path) -> None:
    """Logs of the default pendulum (002-like encoders) -> identify all six from 002's
    initial guesses -> pendulum-mpc designed with them, flown on the default plant: its
    ITAE stays within 5 % of the design on the true parameters (measured: +0.5 % alpha,
    -0.2 % beta for seed 0 with 10 s logs)."""
    from rotorlab.ident import encoders_002, measure_log

    plant = WheelPendulum()
    rng = np.random.default_rng(0)
    paths = []
    for w in (4.0, 7.0, 12.0, 16.0, 45.0, 70.0):
        exp = cosine_experiment(plant, w, amplitude=0.1, t_final=5.0)
        exact = simulate_experiment(plant, exp, substeps=4)
        paths.append(
            str(write_log(measure_log(exact, encoders_002(), rng), tmp_path / f"c{w:g}.csv"))
        )
    init = tmp_path / "init.toml"
    init.write_text(WheelPendulumParams.initial_estimates().to_toml())
    out = tmp_path / "id"
    r = runner.invoke(
        app,
        ["identify", "pendulum", *paths, "--free", "L1,L2,m1,m2,c1,c2", "--initial", str(init),
         "--out", str(out), "--no-plots"],
    )  # fmt: skip
    assert r.exit_code == 0, r.output
    toml = str(out / "identified.toml")
    base = json.loads(runner.invoke(app, ["run", "pendulum-mpc", "--json", "--no-plots"]).output)
    res = runner.invoke(app, ["run", "pendulum-mpc", "--params", toml, "--json", "--no-plots"])
    assert res.exit_code == 0, res.output
    ident = json.loads(res.output)
    assert ident["design_params"] == toml
    for key in ("itae_alpha", "itae_beta"):
        assert ident[key] == pytest.approx(base[key], rel=0.05), key
    assert ident["design"]["K"] != base["design"]["K"]  # the design did change
    # the flight law (codegen's) is the identified design too; campaigns refuse params
    from rotorlab.scenarios import get_scenario

    fl = get_scenario("pendulum-lqr").flight_law(params=toml)
    default = get_scenario("pendulum-lqr").flight_law()
    assert not np.allclose(fl.law.controller.K, default.law.controller.K)
    _one_line_error(
        runner.invoke(app, ["montecarlo", "pendulum-mpc", "--params", toml, "--runs", "2"]),
        "campaigns spread the default parameters",
    )


def test_params_option_errors(tmp_path) -> None:
    _one_line_error(
        runner.invoke(app, ["run", "pendulum-lqr", "--params", str(tmp_path / "none.toml")]),
        "no parameter file",
    )
    bad = tmp_path / "bad.toml"
    bad.write_text("L7 = 1.0\n")
    _one_line_error(runner.invoke(app, ["run", "pendulum-mpc", "--params", str(bad)]), "unknown")
    _one_line_error(
        runner.invoke(app, ["run", "heli-pd", "--params", str(bad)]), "has no option(s) --params"
    )
