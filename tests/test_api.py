"""The public API at the package root (docs/api.md): cheap to import, every name resolves, and the
worked examples of docs/api.md give the outputs printed there."""

from __future__ import annotations

import doctest
import re
import subprocess
import sys
from pathlib import Path

import pytest

import grasspixel

API_DOC = Path(__file__).resolve().parents[1] / "docs" / "api.md"


def _examples() -> list[tuple[str, str, bool]]:
    """(section title, doctest text, renders) of each ``pycon`` block of docs/api.md."""
    text = API_DOC.read_text(encoding="utf-8")
    examples = []
    for section in re.split(r"^## ", text, flags=re.M)[1:]:
        title = section.splitlines()[0].strip()
        for block in re.findall(r"```pycon\n(.*?)```", section, flags=re.S):
            examples.append((title, block, "(renders)" in title))
    return examples


EXAMPLES = _examples()


def test_import_is_cheap_and_lazy():
    code = ("import sys, grasspixel; heavy = [m for m in ('numpy', 'mitsuba', 'grasspixel.calibrate') "
            "if m in sys.modules]; print(heavy)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_every_public_name_resolves_and_is_listed():
    for name in grasspixel.__all__:
        assert getattr(grasspixel, name) is not None, name
    assert {"sweep", "calibrate", "run_experiment", "color_scale_mapping", "delta_e"} <= set(grasspixel.__all__)
    assert set(grasspixel.__all__) <= set(dir(grasspixel))
    with pytest.raises(AttributeError, match="no attribute 'nonsense'"):
        grasspixel.nonsense  # noqa: B018


def test_calibrate_is_the_package_and_calls_its_dispatcher():
    from grasspixel.calibrate import AnalyticSimulator, Evaluator
    from grasspixel.calibrate.twin import make_twin_target

    assert grasspixel.calibrate.calibrate_fast.__name__ == "calibrate_fast"
    target = make_twin_target(AnalyticSimulator(), (1.2, 0.8, 0.3), (0.3, 1.3, 0.2), [0.0, 7.5, 15.0])
    direct = grasspixel.calibrate.calibrate(Evaluator(AnalyticSimulator(), target))
    called = grasspixel.calibrate(Evaluator(AnalyticSimulator(), target))
    assert called.yellow == direct.yellow and called.green == direct.green


def test_docs_have_one_example_per_stage():
    titles = [title.split(":")[0] for title, _, _ in EXAMPLES]
    assert titles == ["Colour", "Tables", "Mapping", "Calibration", "Measurement", "Experiment"]


def _run(title: str, text: str) -> None:
    parser = doctest.DocTestParser()
    test = parser.get_doctest(text, {}, title, str(API_DOC), 0)
    runner = doctest.DocTestRunner(optionflags=doctest.NORMALIZE_WHITESPACE)
    out: list[str] = []
    runner.run(test, out=out.append)
    assert runner.failures == 0, "".join(out)


@pytest.mark.parametrize("title, text", [(t, x) for t, x, renders in EXAMPLES if not renders],
                         ids=[t for t, _, renders in EXAMPLES if not renders])
def test_api_examples(title, text):
    _run(title, text)


@pytest.mark.slow
@pytest.mark.parametrize("title, text", [(t, x) for t, x, renders in EXAMPLES if renders],
                         ids=[t for t, _, renders in EXAMPLES if renders])
def test_api_examples_that_render(title, text):
    _run(title, text)
