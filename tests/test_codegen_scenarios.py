"""Issue 12: `rotorlab codegen S` for every scenario whose law can run on a flight computer.

For each: the CLI writes C89 that compiles under the strict flags of the generated
Makefile (gcc -std=c89 -pedantic -Wall -Wextra -Werror) and passes the vectors recorded
from the scenario's own run; and a software-in-the-loop run of the scenario with the
compiled law (through ctypes) gives the metrics of the Python law's run.
"""

from __future__ import annotations

import shutil
import subprocess

import pytest
from typer.testing import CliRunner

from rotorlab.cli import app
from rotorlab.codegen import CompiledLaw
from rotorlab.errors import CapabilityError
from rotorlab.scenarios import flight_law, get_scenario, scenario_names

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")

# refuse with their reason (tests/test_scenario_capabilities.py, tests/test_scenario_robust.py)
NO_C = {"pendulum-swingup", "robust-seastates", "pendulum-ident"}
# the studies refuse too (their own test files): they fly no law of their own
NO_C |= {"quad-steps", "pendulum-delay", "pendulum-spectrum", "heli-observer-poles"}
WITH_C = [n for n in scenario_names() if n not in NO_C]


@pytest.mark.slow
@pytest.mark.parametrize("name", WITH_C)
def test_cli_codegen_compiles_and_passes_the_recorded_run(name, tmp_path):
    res = CliRunner().invoke(app, ["codegen", name, "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    out = subprocess.run(
        ["make", "-s", "-C", str(tmp_path), "test"], capture_output=True, text=True, timeout=300
    )
    assert out.returncode == 0, out.stdout + out.stderr
    last = out.stdout.strip().splitlines()[-1]
    passed, failed = (int(w) for w in last.replace(",", "").split()[::2][:2])
    assert failed == 0 and passed > 100, last


@pytest.mark.slow
@pytest.mark.parametrize("name", WITH_C)
def test_software_in_the_loop_gives_the_python_report(name, tmp_path):
    """The scenario flown with its compiled law: the same metrics to 1e-7 relative.

    Per step the C differs from NumPy by rounding only (1e-12 relative, the emitter tests);
    a closed loop of thousands of steps and metrics taken at thresholds (settling times,
    steady windows) keep that below 1e-7 on these stable loops."""
    fl = flight_law(get_scenario(name))
    compiled = CompiledLaw(fl.law, fl.name, build_dir=tmp_path)
    sil = fl.fly(compiled)
    assert set(sil) == set(fl.report)
    for key, val in fl.report.items():
        if isinstance(val, float):  # NaN where the run ended before a metric's window
            assert sil[key] == pytest.approx(val, rel=1e-7, abs=1e-9, nan_ok=True), key
        else:
            assert sil[key] == val, key


def test_swingup_codegen_says_why(tmp_path):
    res = CliRunner().invoke(app, ["codegen", "pendulum-swingup", "--out", str(tmp_path)])
    assert res.exit_code != 0 and "no C emitter for the swing-up law" in res.output
    with pytest.raises(CapabilityError):
        flight_law(get_scenario("pendulum-swingup"))
