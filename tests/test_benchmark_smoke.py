"""The throughput benchmark script runs end to end (its tiny mode); nothing about speed."""

import pathlib
import subprocess
import sys

import pytest

SCRIPT = pathlib.Path(__file__).resolve().parents[1] / "benchmarks" / "throughput.py"


def test_throughput_quick_smoke_runs(tmp_path):
    out_json = tmp_path / "smoke.json"
    # generous timeout: a cold Numba cache (engine sources just edited) compiles for a while
    p = subprocess.run(
        [sys.executable, str(SCRIPT), "--quick-smoke", "--quiet", "--json", str(out_json)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert p.returncode == 0, p.stderr
    lines = p.stdout.splitlines()
    assert any(
        line.split()[:4] == ["d", "N", "eta", "eps"] and "Mcoll/s" in line for line in lines
    ), p.stdout
    assert out_json.exists()


def test_throughput_headline_case_runs(tmp_path):
    # the freely cooling headline, shrunk: it must run through and cool (TC keeps it going)
    import json

    out_json = tmp_path / "headline.json"
    p = subprocess.run(
        [
            sys.executable,
            str(SCRIPT),
            "--headline",
            "--headline-n",
            "2000",
            "--headline-cpp",
            "4",
            "--quiet",
            "--json",
            str(out_json),
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert p.returncode == 0, p.stderr
    assert "Headline" in p.stdout
    h = json.loads(out_json.read_text())["headline"]
    assert h["collisions"] == 4000 and 0 < h["temperature_ratio"] < 1


COMPARE = SCRIPT.parent / "compare.py"


@pytest.mark.slow
def test_compare_runs_one_version_against_itself(tmp_path):
    """The A/B tool end to end on the working tree against itself (one private copy, compiled
    once); it prints both rates and their ratio. Slow: the copy compiles the whole engine
    under its own module name, two minutes of a CI worker (the default run keeps the export
    test below, which is what differs between versions)."""
    p = subprocess.run(
        [
            sys.executable,
            str(COMPARE),
            ".",
            ".",
            "--n",
            "300",
            "--rounds",
            "2",
            "--collisions",
            "2000",
            "--store",
            str(tmp_path),
        ],
        cwd=SCRIPT.parents[1],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert p.returncode == 0, p.stderr
    assert "B/A median" in p.stdout and "2 rounds of 2000 collisions" in p.stdout, p.stdout
    copies = [d.name for d in tmp_path.iterdir()]
    assert len(copies) == 1 and copies[0].startswith("tree-"), copies


def test_compare_exports_a_git_revision(tmp_path):
    """A revision is exported with git archive into a copy named by its commit."""
    if (
        subprocess.run(
            ["git", "-C", str(COMPARE.parent), "rev-parse", "HEAD"], capture_output=True
        ).returncode
        != 0
    ):
        pytest.skip("not a git checkout")
    sys.path.insert(0, str(COMPARE.parent))
    try:
        import compare
    finally:
        sys.path.pop(0)
    pkg = compare.export("HEAD", tmp_path)
    assert (pkg / "__init__.py").is_file() and (pkg / "engine" / "loop.py").is_file()
    assert len(pkg.parents[1].name) == 40  # the full commit hash


ANATOMY = SCRIPT.parent / "anatomy.py"


def test_anatomy_quick_smoke_runs():
    p = subprocess.run(
        [sys.executable, str(ANATOMY), "--n", "2000", "--quick"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert p.returncode == 0, p.stderr
    assert "ns per prediction" in p.stdout and "ns per collision" in p.stdout, p.stdout
    rows = [line.split() for line in p.stdout.splitlines() if line.split()[:1] in (["2D"], ["3D"])]
    assert len(rows) == 2 and all(float(r[-1]) > 0 and float(r[-2]) > 0 for r in rows), p.stdout


def _run_example(name, out):
    """examples/<name> in its quick mode, writing into ``out``: its stdout (it must succeed)."""
    script = SCRIPT.parents[1] / "examples" / name
    p = subprocess.run(
        [sys.executable, str(script), str(out), "--quick"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert p.returncode == 0, p.stderr
    return p.stdout


def _rows(stdout, first):
    """The whitespace-split lines of ``stdout`` whose first field is one of ``first``."""
    return [
        line.split() for line in stdout.splitlines() if line.split()[:1] in [[f] for f in first]
    ]


def test_driven_example_runs(tmp_path):
    """examples/driven.py (walls, gravity, white noise) runs end to end in its quick mode and
    writes its three figures."""
    out = _run_example("driven.py", tmp_path)
    assert "white noise" in out and "vibrated bed" in out
    for name in ("walls_profiles.png", "vibrated_bed.png", "white_noise.png"):
        assert (tmp_path / name).stat().st_size > 10_000


def test_rough_example_runs(tmp_path):
    """examples/rough.py (the two-temperature cooling state of rough disks) runs end to end in
    its quick mode, writes its figure, and its ratios come out near the theory."""
    out = _run_example("rough.py", tmp_path)
    assert (tmp_path / "rough_hcs.png").stat().st_size > 10_000
    rows = _rows(out, ("-0.5", "0.0", "0.5", "1.0"))
    assert len(rows) == 4, out
    for row in rows:  # "β  ratio ± err  theory  deviation % ..."
        assert abs(float(row[1]) / float(row[4]) - 1) < 0.15, out


def test_transport_example_runs(tmp_path):
    """examples/transport.py (viscosity, conductivity and self-diffusion against Enskog) runs
    end to end in its quick mode, writes its figure, and lands near Enskog at the low densities
    it runs (self-diffusion above it, as dense hard spheres do: 1.08 and 1.20 measured)."""
    out = _run_example("transport.py", tmp_path)
    assert (tmp_path / "transport.png").stat().st_size > 10_000
    rows = _rows(out, ("0.10", "0.25"))
    assert len(rows) == 2, out
    for row in rows:  # "eta  visc ± err  ratio ± err  cond ± err  ratio ± err  D/D_E ± err (YH)"
        assert abs(float(row[4]) - 1) < 0.25 and abs(float(row[10]) - 1) < 0.25, out
        assert 1.0 < float(row[13]) < 1.4, out


def test_sheared_example_runs(tmp_path):
    """examples/sheared.py (a granular gas in uniform shear flow) runs end to end in its quick
    mode, writes its figure, and its steady temperatures scale as γ̇² near the Navier–Stokes
    balance."""
    out = _run_example("sheared.py", tmp_path)
    assert (tmp_path / "sheared.png").stat().st_size > 10_000
    assert (tmp_path / "sheared_structure.png").stat().st_size > 10_000
    ratios = [
        float(line.split("T/γ̇² = ")[1].split()[0]) for line in out.splitlines() if "T/γ̇² = " in line
    ]
    assert len(ratios) == 2, out
    assert abs(ratios[1] / ratios[0] - 1) < 0.2, out  # T ∝ γ̇²


def test_hcs_transport_example_runs(tmp_path):
    """examples/hcs_transport.py (the dense cooling gas's viscosity and conductivity against
    Garzó & Dufty; quick: η = 0.05 and 0.1, ε = 1 and 0.8, 4 short runs each) runs end to end,
    writes its figure, and its viscosities lie near the theory (quick errors 3–6 %)."""
    out = _run_example("hcs_transport.py", tmp_path)
    assert (tmp_path / "hcs_transport.png").stat().st_size > 10_000
    rows = _rows(out, ("0.05", "0.10"))
    assert len(rows) == 4, out
    for row in rows:  # "eta  N  eps  viscosity ± err  theory  conductivity ± err  theory"
        value, err, expected = float(row[3]), float(row[5]), float(row[6])
        assert abs(value - expected) < 4 * err + 0.05 * expected, out


def test_hcs_viscosity_example_runs(tmp_path):
    """examples/hcs_viscosity.py (the cooling gas's shear viscosity by Green–Kubo, DSMC only in
    its quick mode) runs end to end, writes its figure, and its DSMC values lie near the
    theory (quick errors 2–4 %)."""
    out = _run_example("hcs_viscosity.py", tmp_path)
    assert (tmp_path / "hcs_viscosity.png").stat().st_size > 10_000
    rows = _rows(out, ("1.00", "0.90", "0.80", "0.70", "0.60"))
    assert len(rows) == 5, out
    for row in rows:  # "eps  theory  dsmc ± err  -"
        assert abs(float(row[2]) - float(row[1])) < 5 * float(row[4]), out
