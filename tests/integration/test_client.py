"""The reference client of docs/client.md (docs/examples/client.py: python-can
and cantools only, no parablend import) drives parablend-fw, in lockstep and
on the device's 1 kHz clock, and `parablend verify` passes its recordings:
the documentation's proof (issue 15)."""
import subprocess
import sys

import pytest

from conftest import ROOT, VECTORS, host, plan_c
from test_run import assert_same_trajectory, load_csv

CLIENT = ROOT / "docs" / "examples" / "client.py"


def client(*args):
    return subprocess.run([sys.executable, str(CLIENT)] + [str(a) for a in args], capture_output=True,
                          text=True, stdin=subprocess.DEVNULL, timeout=600)


def test_the_client_imports_no_parablend_module():
    imports = [l.split()[1] for l in CLIENT.read_text().splitlines() if l.startswith(("import ", "from "))]
    assert set(imports) <= {"argparse", "csv", "random", "socket", "sys", "time", "pathlib", "can",
                            "cantools"}, imports


@pytest.mark.parametrize("mode", ["lockstep", "timer"])
def test_the_reference_client_drives_the_device(fw, channel, tmp_path, mode):
    f = fw("--lockstep") if mode == "lockstep" else fw()
    wp = VECTORS / "paper_formula2.csv"
    rec = tmp_path / "client.csv"
    p = client(wp, "-o", rec, "-c", channel, *(["--timer"] if mode == "timer" else []))
    assert p.returncode == 0, p.stderr + f.stop()
    assert p.stdout.strip() == f"{rec}: 7610 ticks"
    v = host("verify", rec, wp, "--vmax", "10", "--amax", "20", "--ratio", "0.8", "--rate", "1000")
    assert v.returncode == 0, v.stdout + v.stderr
    if mode == "lockstep":   # deterministic: the planner's own trajectory
        assert_same_trajectory(load_csv(rec)[:], load_csv(plan_c(wp))[1:])
