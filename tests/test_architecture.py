"""The stages import only the stages upstream of them (docs/architecture.md, "Stages and their folders").

Every ``import`` and ``from ... import`` of every module is read from its source (lazy imports inside
functions included), so a stage cannot reach downstream even where it imports late on purpose.
"""

from __future__ import annotations

import ast
from pathlib import Path

import grasspixel

PACKAGE = Path(grasspixel.__file__).parent

BASE = {"errors", "fileio", "validation"}
#: Helpers every stage may import: ``_lazy`` (a package's exports imported on first use).
EVERYWHERE = {"_lazy"}
#: What each stage may import, as the table of docs/architecture.md says.
ALLOWED = {
    "errors": set(),
    "fileio": {"errors"},
    "validation": {"errors"},
    "color": {"errors"},
    "tables": {"color"} | BASE,
    "pixel": {"errors", "fileio"},
    "scene": {"color", "pixel"} | BASE,
    "render": {"color", "pixel", "scene"} | BASE,
    "measure": {"color", "pixel", "scene", "render", "tables"} | BASE,
    "photos": {"color", "scene", "tables", "measure"} | BASE,
    "mapping": {"color"} | BASE,
    "calibrate": {"color", "pixel", "scene", "render", "measure", "tables", "mapping"} | BASE,
    "report": {"color", "tables", "mapping"} | BASE,
    "reference": {"color", "scene", "render", "measure", "photos", "tables"} | BASE,
    "uncertainty": {"color", "pixel", "scene", "render", "measure", "tables", "mapping", "calibrate",
                    "reference"} | BASE,
    "experiment": {"color", "pixel", "scene", "render", "measure", "photos", "tables", "mapping", "calibrate",
                   "reference", "report", "uncertainty"} | BASE,
    "display": {"color", "pixel", "scene", "render", "measure", "tables"} | BASE,
}


def _stage(path: Path) -> str:
    parts = path.relative_to(PACKAGE).parts
    return parts[0] if len(parts) > 1 else path.stem


def _imported_stages(path: Path) -> set[str]:
    stages = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        names = []
        if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            if node.module == "grasspixel":
                names = [f"grasspixel.{alias.name}" for alias in node.names]
            else:
                names = [node.module]
        elif isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        for name in names:
            parts = name.split(".")
            if parts[0] == "grasspixel" and len(parts) > 1 and parts[1] != "__version__":
                stages.add(parts[1])
    return stages


def test_every_stage_imports_only_upstream_stages():
    seen = set()
    wrong = []
    for path in sorted(PACKAGE.rglob("*.py")):
        stage = _stage(path)
        if stage not in ALLOWED:
            continue  # commands/, cli, __init__, __main__: the top, which may import everything
        seen.add(stage)
        for imported in _imported_stages(path) - {stage}:
            if imported not in ALLOWED[stage] | EVERYWHERE:
                wrong.append(f"{path.relative_to(PACKAGE)} imports grasspixel.{imported}")
    assert seen == set(ALLOWED), set(ALLOWED) - seen
    assert not wrong, "\n".join(wrong)


def test_the_checker_sees_a_lazy_downstream_import(tmp_path):
    module = tmp_path / "m.py"
    module.write_text("def f():\n    from grasspixel.report import build_report\n    import grasspixel.mapping.scale\n")
    assert _imported_stages(module) == {"report", "mapping"}


#: The house limits (issue 14): no function over this many lines, its docstring included ...
MAX_FUNCTION_LINES = 80
#: ... and none taking more than this many parameters (``self``/``cls``, ``*args`` and ``**kwargs``
#: not counted): settings travel as dataclasses.
MAX_PARAMETERS = 10


def _oversized_functions(source: str, name: str = "<source>") -> list[str]:
    """``name:line function (N lines, M parameters)`` for each function of ``source`` over a limit."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            continue
        arguments = node.args
        positional = arguments.posonlyargs + arguments.args
        count = len(positional) + len(arguments.kwonlyargs)
        if positional and positional[0].arg in ("self", "cls"):
            count -= 1
        lines = node.end_lineno - node.lineno + 1
        if lines > MAX_FUNCTION_LINES or count > MAX_PARAMETERS:
            found.append(f"{name}:{node.lineno} {node.name} ({lines} lines, {count} parameters)")
    return found


def test_no_function_is_too_long_or_takes_too_many_parameters():
    found = [problem for path in sorted(PACKAGE.rglob("*.py"))
             for problem in _oversized_functions(path.read_text(encoding="utf-8"), str(path.relative_to(PACKAGE)))]
    assert not found, (f"over {MAX_FUNCTION_LINES} lines or {MAX_PARAMETERS} parameters (split it into the steps it "
                       "already is; settings as a dataclass): " + "; ".join(found))


def test_the_size_checker_sees_a_long_function_and_a_long_parameter_list():
    body = "\n".join(f"    x{i} = {i}" for i in range(MAX_FUNCTION_LINES - 1))
    long_function = f"def long():\n{body}\n"  # exactly the limit: accepted
    assert _oversized_functions(long_function) == []
    assert _oversized_functions(long_function + "    return x0\n") == [f"<source>:1 long ({MAX_FUNCTION_LINES + 1} "
                                                                         "lines, 0 parameters)"]
    names = ", ".join(f"a{i}" for i in range(MAX_PARAMETERS))
    assert _oversized_functions(f"class C:\n    def method(self, {names}):\n        pass\n") == []
    many = f"def f({names}, *, extra, **options):\n    pass\n"
    assert _oversized_functions(many) == [f"<source>:1 f (2 lines, {MAX_PARAMETERS + 1} parameters)"]
    nested = f"def outer():\n    def inner({names}, one_more):\n        pass\n"
    assert _oversized_functions(nested) == [f"<source>:2 inner (2 lines, {MAX_PARAMETERS + 1} parameters)"]


#: What reaches a render engine directly: only the render service (src/grasspixel/render/) may use these.
ENGINE_ENTRY_POINTS = {"Renderer", "CyclesRenderer", "default_renderer", "render_window", "render_frame",
                       "render_pixels", "engine_class"}


def _engine_reaches(path: Path) -> list[str]:
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("grasspixel.render"):
            found += [alias.name for alias in node.names if alias.name in ENGINE_ENTRY_POINTS]
        if isinstance(node, ast.Attribute) and node.attr == "render":
            owner = node.value
            if isinstance(owner, ast.Name) and owner.id in ("mi", "mitsuba"):
                found.append(f"{owner.id}.render")
            if isinstance(owner, ast.Attribute) and owner.attr == "render":  # bpy.ops.render.render
                found.append("ops.render.render")
    return found


def test_only_the_render_service_calls_the_engines():
    """One render path (issue 23): every caller outside render/ renders through RenderService."""
    wrong = []
    for path in sorted(PACKAGE.rglob("*.py")):
        inside = path.relative_to(PACKAGE).parts
        if inside[0] == "render" or inside == ("__init__.py",):
            continue  # the service and its engines; the lazy public API re-exports them for users
        wrong += [f"{path.relative_to(PACKAGE)}: {name}" for name in _engine_reaches(path)]
    assert not wrong, "\n".join(wrong)


def test_the_engine_check_sees_a_direct_render(tmp_path):
    module = tmp_path / "m.py"
    module.write_text("from grasspixel.render.engine import Renderer\nimport mitsuba as mi\nmi.render(s)\n"
                      "bpy.ops.render.render()\n")
    assert sorted(_engine_reaches(module)) == ["Renderer", "mi.render", "ops.render.render"]


def _module_graph() -> dict[str, set[str]]:
    """Every module of the package and the package modules it imports (lazy imports included)."""
    modules = {}
    for path in PACKAGE.rglob("*.py"):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        modules[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path

    def module_of(name: str) -> str:
        while name and name not in modules:
            name = name.rpartition(".")[0]
        return name

    graph: dict[str, set[str]] = {name: set() for name in modules}
    for name, path in modules.items():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            targets: list[str] = []
            if isinstance(node, ast.ImportFrom) and node.level == 0 and (node.module or "").startswith("grasspixel"):
                targets = [f"{node.module}.{alias.name}" for alias in node.names] + [node.module]
            elif isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names if alias.name.startswith("grasspixel")]
            graph[name] |= {module_of(t) for t in targets} - {"", name}
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found: list[list[str]] = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        for other in sorted(graph[node]):
            if other not in index:
                visit(other)
                low[node] = min(low[node], low[other])
            elif other in stack:
                low[node] = min(low[node], index[other])
        if low[node] == index[node]:
            component = []
            while True:
                top = stack.pop()
                component.append(top)
                if top == node:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return found


def test_no_module_imports_itself_through_others():
    """No import cycle anywhere, lazy imports included (issue 23: measurement and sweep used to)."""
    assert _cycles(_module_graph()) == []


def test_the_cycle_check_finds_a_cycle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_lengths_are_read_in_one_place():
    """One lengths parser (issue 23): the CLI, experiment files and photo sessions read lengths with
    grasspixel.validation.read_lengths_mm, and only it expands a range."""
    wrong = []
    for path in sorted(PACKAGE.rglob("*.py")):
        if path.name == "validation.py":
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Call) and getattr(node.func, "id", getattr(node.func, "attr", "")) == "lengths_from_range":
                wrong.append(f"{path.relative_to(PACKAGE)} calls lengths_from_range")
            if isinstance(node, ast.FunctionDef) and "parse_lengths" in node.name:
                wrong.append(f"{path.relative_to(PACKAGE)} defines {node.name}")
    assert not wrong, "\n".join(wrong)
    for use in ("commands/sweep.py", "commands/calibrate.py", "experiment/config.py", "photos/session.py"):
        assert "read_lengths_mm(" in (PACKAGE / use).read_text(encoding="utf-8"), use


def test_no_module_imports_another_modules_private_names():
    """No step touches another module's private names (issue 23): what is shared is public."""
    wrong = []
    for path in sorted(PACKAGE.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("grasspixel"):
                wrong += [f"{path.relative_to(PACKAGE)}: {node.module}.{alias.name}" for alias in node.names
                          if alias.name.startswith("_") and not alias.name.startswith("__")]
    assert not wrong, "\n".join(wrong)


DOC = PACKAGE.parents[1] / "docs" / "architecture.md"


def test_the_architecture_page_names_what_exists():
    """docs/architecture.md stays true: every module its "Where to change what" table names exists,
    and it lists every engine and estimator of the registries."""
    import re

    from grasspixel.measure.estimators import ESTIMATORS
    from grasspixel.render.service import ENGINES

    text = DOC.read_text(encoding="utf-8")
    section = text.split("## Where to change what", 1)[1].split("\n## ", 1)[0]
    named = set(re.findall(r"`([a-z_/]+\.py)`", section))
    assert named, "the table names no module"
    missing = [name for name in named if not (PACKAGE / name).is_file() and not any(PACKAGE.rglob(name))]
    assert not missing, missing
    for name in list(ENGINES) + list(ESTIMATORS):
        assert f"`{name}`" in text, name
    assert (DOC.parent / "figures" / "flow.png").is_file() and (DOC.parent / "figures" / "flow.py").is_file()


def test_no_two_classes_share_a_name():
    """One name, one thing (issue 23: two classes were called ViewpointMeasurement)."""
    seen: dict[str, str] = {}
    twice = []
    for path in sorted(PACKAGE.rglob("*.py")):
        for node in ast.parse(path.read_text(encoding="utf-8")).body:
            if isinstance(node, ast.ClassDef) and not node.name.startswith("_"):
                where = str(path.relative_to(PACKAGE))
                if node.name in seen:
                    twice.append(f"{node.name}: {seen[node.name]} and {where}")
                seen.setdefault(node.name, where)
    assert not twice, "\n".join(twice)


def test_no_merge_conflict_markers_are_left_in_the_repository():
    """A merge left its markers in docs/architecture.md once (issue 23's doc was wrong for a round)."""
    import subprocess

    root = PACKAGE.parent.parent
    listed = subprocess.run(["git", "ls-files"], cwd=root, capture_output=True, text=True)
    if listed.returncode == 0:
        names = listed.stdout.splitlines()
    else:  # not a git checkout (a source archive): the project's own folders
        names = [str(p.relative_to(root)) for folder in ("src", "tests", "docs", "bench", "examples")
                 for p in (root / folder).rglob("*") if p.is_file()]
    assert names, root
    markers = ("<<<<<<< ", ">>>>>>> ")
    found = []
    for name in names:
        path = root / name
        if path.suffix not in {".py", ".md", ".toml", ".cfg", ".txt", ".yml", ".yaml", ""} or not path.is_file():
            continue
        for number, line in enumerate(path.read_text(encoding="utf-8", errors="replace").splitlines(), 1):
            if line.startswith(markers) or line == "=======":
                found.append(f"{name}:{number}")
    assert not found, found


#: Classes with both a ``distance_m`` and an ``angle_deg`` field that are not camera positions: the
#: rows and series of the results tables (one field per CSV column, written flat on purpose; their
#: ``key`` is :attr:`grasspixel.scene.camera.Viewpoint.key`), the calibration's simulators (the
#: viewpoint they render, as the calibration stage's protocol states it) and ``lut``'s filter of
#: optional options. A new class that holds a position holds a ``Viewpoint`` instead.
NOT_POSITIONS = {
    "tables.py": {"LabSeries", "ChartMeasurement", "ViewpointMapping", "ViewpointComparison", "ChartCheck",
                  "MappingRow", "ComparisonRow", "LengthNoise", "LutTable", "AudienceRow", "SensitivityRow",
                  "BandRow", "NextMeasurement"},
    "calibrate/objective.py": {"Simulator", "AnalyticSimulator"},
    "commands/lut.py": {"LutRequest"},
}


def _position_classes(source: str) -> list[str]:
    """Classes of ``source`` with both a ``distance_m`` and an ``angle_deg`` field (annotated)."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.ClassDef):
            fields = {s.target.id for s in node.body if isinstance(s, ast.AnnAssign) and isinstance(s.target, ast.Name)}
            if {"distance_m", "angle_deg"} <= fields:
                found.append(node.name)
    return found


def test_one_type_is_a_camera_position():
    """One ``Viewpoint`` type (issue 23): a run's view, a seat, a photographed viewpoint and a photo
    session's viewpoint are all grasspixel.scene.camera.Viewpoint (with its room), not classes of their
    own with a distance and an angle."""
    wrong = []
    for path in sorted(PACKAGE.rglob("*.py")):
        where = str(path.relative_to(PACKAGE))
        allowed = NOT_POSITIONS.get(where, set()) | ({"Viewpoint"} if where == "scene/camera.py" else set())
        wrong += [f"{where}: {name}" for name in _position_classes(path.read_text(encoding="utf-8"))
                  if name not in allowed]
    assert not wrong, "\n".join(wrong)
    # the list of exceptions only shrinks: each still exists
    for where, names in NOT_POSITIONS.items():
        assert names <= set(_position_classes((PACKAGE / where).read_text(encoding="utf-8"))), where


def test_the_position_check_sees_a_second_position_type():
    source = ("from dataclasses import dataclass\n@dataclass\nclass View:\n    environment: str\n"
              "    distance_m: float\n    angle_deg: float\n")
    assert _position_classes(source) == ["View"]
