"""The throughput benchmark script runs end to end (its tiny mode); nothing about speed."""

import pathlib
import subprocess
import sys

SCRIPT = pathlib.Path(__file__).resolve().parents[1] / "benchmarks" / "throughput.py"


def test_throughput_quick_smoke_runs(tmp_path):
    out_json = tmp_path / "smoke.json"
    # generous timeout: a cold Numba cache (engine sources just edited) compiles for a while
    p = subprocess.run([sys.executable, str(SCRIPT), "--quick-smoke", "--quiet",
                        "--json", str(out_json)],
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    lines = p.stdout.splitlines()
    assert any(line.split()[:4] == ["d", "N", "eta", "eps"] and "Mcoll/s" in line
               for line in lines), p.stdout
    assert out_json.exists()
