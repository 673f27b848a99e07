"""The package's layers import only downwards (docs: DESIGN.md, "Layout"): every import in every
module of src/edmd, at module level or inside a function, is read with ``ast`` and checked
against the layer order

    errors < engine < models (restitution, boundary, driving, io.files) < state (+ io formats,
    moments)
    < simulation < init < observe < analysis < rundir < sweep < demo < cli

The imports that break it today are listed in KNOWN_UPWARD with the reason; the list may only
shrink (a listed import that is gone fails the test too, so that it is crossed off)."""

import ast
import pathlib

import edmd

SRC = pathlib.Path(edmd.__file__).resolve().parent

#: layer of each module, by the longest matching dotted prefix (higher = further from the engine)
LAYERS = {
    # the errors import nothing: the bottom layer, which the engine's plain-Python checks
    # (edmd.engine.validate) raise from too
    "edmd.errors": -1,
    "edmd.engine": 0,
    # models and small utilities every layer may use
    "edmd._version": 1,
    "edmd.restitution": 1,
    "edmd.roughness": 1,
    "edmd.boundary": 1,
    "edmd.driving": 1,
    "edmd.io.files": 1,
    "edmd.state": 2,
    # kinetic moments of velocity snapshots (T, a2), shared by the observers and the analyses
    "edmd.moments": 2,
    # file formats: trajectory (GSD) and config (TOML) know the State and the models
    "edmd.io": 2,
    "edmd.simulation": 4,
    "edmd.reference": 4,  # the brute-force oracle: a second simulation
    "edmd.dsmc": 4,  # homogeneous DSMC of the Boltzmann equation: a third, velocities only
    # random states and lattice starts: above simulation because melting a lattice start runs
    # a Simulation, and below observe, which no random start needs
    "edmd.init": 4.5,
    "edmd.observe": 5,
    "edmd.analysis": 6,
    # rundir: one run directory (run/resume, analyze, report, movie) and its live view
    "edmd.rundir": 7,
    "edmd.view": 7,
    "edmd.sweep": 8,
    "edmd.demo": 9,
    "edmd.cli": 10,
}

#: (importer, imported) pairs that go up a layer today, each with why; to be removed, not added
KNOWN_UPWARD = {
    # State.random, the familiar spelling, forwards to edmd.init.random_state, imported on call:
    # the random start melts lattices with a Simulation, which is built on State
    ("edmd.state", "edmd.init"),
}


def _module_name(path: pathlib.Path) -> str:
    parts = list(path.relative_to(SRC.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _is_module(name: str) -> bool:
    rel = pathlib.Path(*name.split(".")[1:])
    return (SRC / rel).with_suffix(".py").is_file() or (SRC / rel / "__init__.py").is_file()


def _imports(path: pathlib.Path, name: str):
    """Every edmd module ``path`` imports (``from .x import y`` names ``.x.y`` if that is a
    module), at any depth of the file."""
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            yield from (a.name for a in node.names if a.name.split(".")[0] == "edmd")
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.split(".")[0] != "edmd":
                continue
            subs = [f"{target}.{a.name}" for a in node.names if _is_module(f"{target}.{a.name}")]
            yield from subs or [target]


def _layer(name: str) -> int | None:
    match = max((p for p in LAYERS if name == p or name.startswith(p + ".")), key=len, default=None)
    return None if match is None else LAYERS[match]


def _modules():
    return {_module_name(p): p for p in sorted(SRC.rglob("*.py"))}


def _upward_imports():
    found = set()
    for name, path in _modules().items():
        if name == "edmd":
            continue  # the package's front door re-exports every layer
        for target in _imports(path, name):
            if target == "edmd":
                continue  # `import edmd` for edmd.__version__ (the package is imported anyway)
            if _layer(target) > _layer(name):
                found.add((name, target))
    return found


def test_every_module_has_a_layer():
    assert [m for m in _modules() if m != "edmd" and _layer(m) is None] == []


def test_the_import_reader_sees_function_level_and_relative_imports():
    imports = set(_imports(SRC / "cli.py", "edmd.cli"))
    assert "edmd.rundir.run" in imports  # inside a command function
    assert "edmd.errors" in imports  # module level, relative
    assert "edmd.engine.loop" in imports  # `from .engine import loop` names the module


def test_no_module_imports_from_a_layer_above_it():
    upward = _upward_imports()
    new = sorted(upward - KNOWN_UPWARD)
    assert not new, (
        f"these imports go up a layer (see DESIGN.md; move the code, or the import, down): {new}"
    )


def test_the_known_exceptions_are_still_needed():
    gone = sorted(KNOWN_UPWARD - _upward_imports())
    assert not gone, f"these upward imports are gone: remove them from KNOWN_UPWARD: {gone}"


#: modules that import edmd modules inside functions, each with why; the list may only shrink
LAZY_FIRST_PARTY = {
    # the package's front door: Simulation, random_state and view load the compiled engine /
    # the live view on first use, so that `import edmd` stays light
    "edmd": "lazy public attributes",
    "edmd.io": "the trajectory module (and gsd) loads on first use",
    # each subcommand imports its module on use: `edmd --help` starts in ~0.4 s instead of ~2 s
    # (the analyses, the demo and the view import matplotlib, scipy and the report)
    "edmd.cli": "subcommands load on use",
    "edmd.state": "State.random forwards to edmd.init (see KNOWN_UPWARD)",
    "edmd.view": "the widget (anywidget) and the session load on use",
}


def _function_level_first_party(path: pathlib.Path, name: str) -> list[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    found = []
    for fn in ast.walk(tree):
        if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
            for node in ast.walk(fn):
                if isinstance(node, ast.ImportFrom) and node.level:
                    found.append(f"{fn.name}: from {'.' * node.level}{node.module or ''}")
                elif isinstance(node, (ast.Import, ast.ImportFrom)):
                    mods = (
                        [a.name for a in node.names]
                        if isinstance(node, ast.Import)
                        else [node.module or ""]
                    )
                    found += [f"{fn.name}: import {m}" for m in mods if m.split(".")[0] == "edmd"]
    return found


def test_edmd_modules_are_imported_at_module_level():
    """The import graph is read at the top of each file: an edmd module imported inside a
    function hides an edge of it (third-party optional or heavy packages may load on use)."""
    hidden = {
        name: found
        for name, path in _modules().items()
        if name not in LAZY_FIRST_PARTY and (found := _function_level_first_party(path, name))
    }
    assert not hidden, f"move these imports to the top of their modules: {hidden}"
    stale = [m for m in LAZY_FIRST_PARTY if not _function_level_first_party(_modules()[m], m)]
    assert not stale, f"no longer lazy, cross them off LAZY_FIRST_PARTY: {stale}"
