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
#: What each stage may import, as the table of docs/architecture.md says.
ALLOWED = {
    "errors": set(),
    "fileio": {"errors"},
    "validation": {"errors"},
    "color": {"errors"},
    "tables": {"color"} | BASE,
    "pixel": {"errors", "fileio"},
    "scene": {"color", "pixel"} | BASE,
    "render": {"color", "scene"} | BASE,
    "measure": {"color", "pixel", "scene", "render", "tables"} | BASE,
    "mapping": {"color"} | BASE,
    "calibrate": {"color", "pixel", "scene", "render", "measure", "tables", "mapping"} | BASE,
    "report": {"color", "tables", "mapping"} | BASE,
    "reference": {"color", "scene", "render", "measure"} | BASE,
    "experiment": {"color", "pixel", "scene", "render", "measure", "tables", "mapping", "calibrate",
                   "reference", "report"} | BASE,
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
            if imported not in ALLOWED[stage]:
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
