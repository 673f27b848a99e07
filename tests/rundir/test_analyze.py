"""`edmd analyze` / `edmd plot` / `edmd report` driven as subprocesses on small runs: an elastic
run from equal speeds with sub-box counts, and a cooling run (ε = 0.9)."""

import json

import numpy as np
import pytest

from conftest import edmd_command

ELASTIC = """\
[system]
n = 150
packing_fraction = 0.2
velocity_distribution = "equal_speed"
seed = 2
[run]
collisions_per_particle = 30
[record]
thermo_every = 0.5
snapshot_every = 3
subbox_sides = [2.0, 3.0, 4.0]
subbox_every = 0.5
"""

COOLING = """\
[system]
n = 150
packing_fraction = 0.2
seed = 2
[model]
restitution = 0.9
[run]
collisions_per_particle = 30
[record]
thermo_every = 0.5
snapshot_every = 3
"""

KEYS = {
    "edmd_version",
    "run_dir",
    "run",
    "thermo",
    "thermalization",
    "maxwell_boltzmann",
    "subbox",
    "cooling",
    "structure",
    "figures",
}


def edmd(*args, cwd, code=0):
    # the first module of the suite: its first run may compile the whole engine (minutes on a
    # slow machine); the timeout only catches a hang
    r = edmd_command(*args, cwd=cwd, code=code, timeout=900)
    assert "Traceback" not in r.stderr
    return r


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    d = tmp_path_factory.mktemp("analyze")
    for name, text in (("el", ELASTIC), ("cool", COOLING)):
        (d / f"{name}.toml").write_text(text)
        edmd("run", f"{name}.toml", "--out", name, "-q", cwd=d)
    return d


def test_analyze_elastic(runs):
    r = edmd("analyze", "el", "--svg", cwd=runs)
    assert "analysis.json" in r.stdout
    a = json.loads((runs / "el" / "analysis.json").read_text())
    assert KEYS <= set(a)
    assert a["run"]["elastic"] is True
    for k in ("thermo", "thermalization", "maxwell_boltzmann", "subbox", "structure"):
        assert a[k]["status"] == "ok", (k, a[k])
    assert a["cooling"]["status"] == "skipped" and a["cooling"]["reason"]
    mb = a["maxwell_boltzmann"]
    for part in ("last_frame", "pooled"):
        assert abs(mb[part]["temperature"] - 1.0) < 5 * mb[part]["temperature_err"]
        assert {"reduced_chi2", "p_value", "ks_p_value"} <= set(mb[part])
    th = a["thermalization"]
    assert th["found"] and 0 < th["collisions_per_particle"] < 25
    assert th["collisions_per_particle_err"] == pytest.approx(0.5, rel=0.05)
    sb = a["subbox"]
    assert sb["sides"] == [2.0, 3.0, 4.0] and len(sb["relative_std_err"]) == 3
    assert "intercept" in sb["extrapolation"]
    st = a["structure"]
    assert {"rdf", "clusters", "local_density"} <= set(st)
    assert st["clusters"]["largest"] >= 1
    assert a["thermo"]["energy_relative_change"] == pytest.approx(0.0, abs=1e-9)
    for name in (
        "thermo_vs_collisions",
        "thermo_vs_time",
        "mb_last_frame",
        "mb_pooled",
        "thermalization_a2",
        "subbox_fluctuations",
        "structure",
        "snapshot",
    ):
        paths = a["figures"][name]
        assert [p.rsplit(".", 1)[1] for p in paths] == ["png", "svg"]
        for p in paths:
            assert (runs / "el" / p).stat().st_size > 1000


def test_analyze_cooling(runs):
    edmd("analyze", "cool", "-q", cwd=runs)
    a = json.loads((runs / "cool" / "analysis.json").read_text())
    assert KEYS <= set(a)
    assert a["run"]["elastic"] is False
    for k in ("thermalization", "maxwell_boltzmann", "subbox"):
        assert a[k]["status"] == "skipped" and a[k]["reason"], k
    c = a["cooling"]
    assert c["status"] == "ok"
    h = c["haff"]
    assert h["t0"] > 0 and h["t0_err"] > 0 and h["t0_theory"] > 0
    assert 0.7 < h["t0_ratio"] < 1.4
    cr = c["cooling_rate_per_collision"]
    assert cr["theory"] == pytest.approx((1 - 0.9**2) / 2)
    assert abs(cr["rate"] - cr["theory"]) < 0.03
    assert "a2" in c["a2_last_frame"]
    assert (runs / "cool" / "figures" / "cooling_haff.png").exists()


def test_plot_and_report(runs):
    r = edmd("plot", "cool", cwd=runs)
    assert "thermo_vs_collisions.png" in r.stdout and "snapshot.png" in r.stdout
    r = edmd("report", "cool", "--no-movie", "--out", "cool.html", cwd=runs)
    html = (runs / "cool.html").read_text()
    assert "report:" in r.stdout
    assert "<script" not in html and 'src="data:image/png;base64,' in html
    for heading in (
        "Configuration",
        "Thermo log",
        "Cooling (Haff&#x27;s law)",
        "Structure of the last frame",
    ):
        assert f"<h2>{heading}</h2>" in html, heading


def test_errors(tmp_path, runs):
    r = edmd("analyze", str(tmp_path / "missing"), cwd=tmp_path, code=2)
    assert "not a directory" in r.stderr
    r = edmd("report", str(tmp_path), cwd=tmp_path, code=2)
    assert "not a run directory" in r.stderr
    edmd("analyze", cwd=tmp_path, code=2)  # missing argument: usage error


@pytest.mark.parametrize(
    "model,elastic",
    [
        ({"model": "constant", "eps": 1.0}, True),
        ({"model": "constant", "eps": 0.9}, False),
        ({"model": "tc", "eps": 1.0, "tc": 1e-4}, True),  # counted as inelastic before
        ({"model": "tc", "eps": 0.8, "tc": 1e-4}, False),
        ({"model": "viscoelastic", "beta": 0.0}, True),
        ({"model": "viscoelastic", "beta": 0.1}, False),
    ],
)
def test_a_run_is_elastic_when_its_model_says_so(tmp_path, model, elastic):
    from edmd import restitution
    from edmd.rundir.analyze import Run

    (tmp_path / "config.resolved.json").write_text(
        json.dumps({"system": {"n": 100, "dim": 2}, "derived": {"restitution_model": model}})
    )
    run = Run(tmp_path)
    assert run.elastic is elastic
    assert run.elastic == restitution.from_dict(model).elastic


def test_older_run_files_give_the_model_from_the_config_table(tmp_path):
    from edmd.rundir.analyze import AnalysisError, Run

    table = {"model": "viscoelastic", "beta": None, "eps_at": 0.9, "speed": 1.0}
    (tmp_path / "config.resolved.json").write_text(
        json.dumps({"system": {"n": 100, "dim": 2}, "model": {"restitution": table}})
    )
    assert Run(tmp_path).restitution.restitution(1.0) == pytest.approx(0.9, abs=1e-12)
    (tmp_path / "config.resolved.json").write_text(
        json.dumps({"system": {"n": 100, "dim": 2}, "model": {"restitution": {"model": "nope"}}})
    )
    with pytest.raises(AnalysisError, match="restitution model"):
        Run(tmp_path)


# ------------------------------------------------------------- rough particles (issue 17)
def _rough_run(tmp_path, name, roughness, restitution=0.9, **system):
    from edmd.rundir import run as runner

    out = str(tmp_path / name)
    runner.run_directory(
        {
            "system": {"n": 400, "packing_fraction": 0.02, "seed": 2, **system},
            "model": {"restitution": restitution, "roughness": roughness},
            "run": {"collisions_per_particle": 40},
            "record": {"thermo_every": 0.5, "snapshot_every": 10},
        },
        out,
        quiet=True,
    )
    return out


def test_a_rough_run_has_two_temperatures_against_theory(tmp_path):
    from edmd.analysis import theory
    from edmd.rundir.analyze import analyze_directory, report_directory

    out = _rough_run(tmp_path, "rough", {"kind": "constant", "beta": 0.5})
    a = analyze_directory(out)
    assert a["run"]["roughness"] == {"kind": "constant", "beta": 0.5, "inertia": None}
    tt = a["two_temperatures"]
    assert tt["status"] == "ok"
    assert tt["ratio_theory"] == pytest.approx(theory.rough_hcs_temperature_ratio(0.9, 0.5, 2))
    # N = 400: T_rot/T_tr fluctuates by ~7 % from row to row; the mean over 20 collisions
    # per particle lies within 15 % of the Maxwellian value (measured: −6 %; +3 % for seed 3)
    assert abs(tt["ratio_relative_deviation"]) < 0.15
    assert tt["ratio_err"] > 0
    assert tt["cooling_rate_per_collision"] == pytest.approx(
        tt["cooling_rate_per_collision_theory"], rel=0.2
    )
    assert "rough particles" in " ".join(a["cooling"]["notes"])
    html = open(report_directory(out, movie=False)).read()
    assert "<h2>Two temperatures (rough particles)</h2>" in html
    assert "rough (constant: β = 0.5, q = 0.5)" in html


def test_the_theory_ratio_is_skipped_with_a_reason(tmp_path):
    from edmd.rundir.analyze import analyze_directory, report_directory

    out = _rough_run(tmp_path, "walton", {"kind": "walton", "friction": 0.3, "beta": 0.6})
    tt = analyze_directory(out)["two_temperatures"]
    assert tt["status"] == "ok" and tt["ratio_theory"] is None
    assert "constant tangential restitution" in tt["theory_reason"]
    assert "Walton" in tt["theory_reason"]
    html = open(report_directory(out, movie=False)).read()
    assert "no theory ratio" in html


def test_a_rough_run_heated_by_white_noise_has_the_steady_states_ratio(tmp_path):
    from edmd.analysis import theory
    from edmd.rundir import run as runner
    from edmd.rundir.analyze import analyze_directory

    out = str(tmp_path / "heated")
    runner.run_directory(
        {
            "system": {"n": 400, "packing_fraction": 0.02, "seed": 2},
            "model": {
                "restitution": 0.8,
                "roughness": {"kind": "constant", "beta": 0.5},
                "driving": {"kind": "white_noise", "strength": 0.5, "rate": 20.0},
            },
            "run": {"collisions_per_particle": 40},
            "record": {"thermo_every": 0.5, "snapshot_every": 10},
        },
        out,
        quiet=True,
    )
    tt = analyze_directory(out)["two_temperatures"]
    assert tt["ratio_theory"] == pytest.approx(theory.rough_white_noise_temperature_ratio(0.5, 2))
    assert "white-noise steady state" in tt["theory"]
    # N = 400, 20 collisions per particle: within 10 % (DSMC lies 1.4 % below the theory)
    assert abs(tt["ratio_relative_deviation"]) < 0.1
    assert "cooling_rate_per_collision" not in tt


def test_a_rough_mixture_has_temperatures_per_species(tmp_path):
    from edmd.rundir.analyze import analyze_directory, report_directory

    out = _rough_run(
        tmp_path,
        "mixture",
        {"kind": "constant", "beta": 0.5},
        diameters={"distribution": "bidisperse", "small": 1.0, "large": 1.4, "fraction_large": 0.5},
        masses="volume",
    )
    tt = analyze_directory(out)["two_temperatures"]
    assert tt["status"] == "ok" and tt["ratio_theory"] is None  # the theory is for one kind
    sp = tt["species"]
    assert [s["count"] for s in sp] == [200, 200]
    assert [s["diameter"] for s in sp] == pytest.approx([1.0, 1.4], rel=1e-6)
    assert [s["mass"] for s in sp] == pytest.approx([1.0, 1.4**2], rel=1e-6)
    # the thermo rows of the second half (c >= 20 of 40)
    assert tt["species_rows"] >= 10 and tt["species_from_collisions_per_particle"] >= 20
    # in units of the mixture's T_tr, the species' temperatures average to 1 and to its ratio
    assert np.mean([s["T_translational_relative"] for s in sp]) == pytest.approx(1.0, rel=1e-9)
    assert np.mean([s["T_rotational_relative"] for s in sp]) == pytest.approx(
        tt["species_ratio"], rel=1e-9
    )
    # the cooling state's ratio, as in the thermo log's second half (N = 400: within 10 %)
    assert tt["species_ratio"] == pytest.approx(tt["ratio"], rel=0.1)
    for s in sp:
        assert s["T_translational_relative"] > 0 and s["T_rotational_relative"] > 0
        assert s["ratio"] == pytest.approx(
            s["T_rotational_relative"] / s["T_translational_relative"]
        )
        assert 0 < s["T_translational_relative_err"] < 0.1
        assert 0 < s["ratio_err"] < 0.2 * s["ratio"]
    html = open(report_directory(out, movie=False)).read()
    assert "<h2>Two temperatures per species (rough mixture)</h2>" in html
    assert "<th>T_rot / T_tr</th>" in html


def test_a_rough_run_of_one_kind_has_no_species_table(tmp_path):
    from edmd.rundir.analyze import analyze_directory, report_directory

    # masses = "volume" at one diameter: one kind of particle after all
    out = _rough_run(tmp_path, "one", {"kind": "constant", "beta": 0.5}, masses="volume")
    tt = analyze_directory(out)["two_temperatures"]
    assert "species" not in tt and tt["species_reason"].startswith("one species")
    html = open(report_directory(out, movie=False)).read()
    assert "per species" not in html and "one species" in html


def test_a_smooth_run_skips_the_two_temperatures(runs):
    from edmd.rundir.analyze import analyze_directory

    tt = analyze_directory(runs / "cool", figures=False, write=False)["two_temperatures"]
    assert tt["status"] == "skipped" and "smooth particles" in tt["reason"]
