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
    "tables": {"color", "errors", "fileio"},
    "pixel": {"errors", "fileio"},
    "scene": {"color", "pixel"} | BASE,
    "render": {"color"} | BASE,
    "measure": {"color", "pixel", "scene", "render", "tables"} | BASE,
    "mapping": {"color"} | BASE,
    "calibrate": {"color", "pixel", "scene", "render", "measure", "tables", "mapping"} | BASE,
    "report": {"color", "tables", "mapping"} | BASE,
    "experiment": {"color", "pixel", "scene", "render", "measure", "tables", "mapping", "calibrate",
                   "report"} | BASE,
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
