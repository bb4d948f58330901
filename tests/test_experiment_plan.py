"""The plan printed before a run counts the render cache (issue 25): after a finished run, after a
stopped one, and on a first run; ``--plan-only`` prints it and renders nothing."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from grasspixel.cli import main
from grasspixel.experiment import parse_experiment
from grasspixel.experiment.plan import make_plan, record_run
from grasspixel.render.cache import RenderCache

EXPERIMENT = {
    "environments": [{"preset": "iso3664"}],
    "viewpoints": {"distances_m": [3.0], "angles_deg": [0.0]},
    "lengths": {"start_mm": 0.0, "stop_mm": 15.0, "step_mm": 7.5},
    "materials": {"model": "thin"},
    "quality": {"preset": "draft", "spp": 4},
    "mapping": {"levels": 3},
}


def _state(tmp_path, directory: Path):
    from grasspixel.experiment.progress import SilentProgress
    from grasspixel.experiment.runner import ExperimentChain

    config = parse_experiment(EXPERIMENT, tmp_path, default_name="plan")
    return ExperimentChain(config).prepare(tmp_path / "out", directory, SilentProgress())


def _ran(state, keys: list[str], stored: int, seconds_each: float = 2.0) -> None:
    """``state``'s cache asked for ``keys`` (each 1000 samples of the thin model) and rendered the
    first ``stored`` of them, ``seconds_each`` apiece."""
    from grasspixel.render.cache import RenderCost

    cache = state.cache
    for key in keys[:stored]:
        cache.store(key, np.zeros((2, 2, 3), dtype=np.float32))
    cache.keys_used.extend(keys)
    cache.work.update({key: ("mitsuba:thin", 1000) for key in keys})
    cache.costs["mitsuba:thin"] = RenderCost(stored, 1000 * stored, seconds_each * stored)
    cache.stats.misses = stored


def test_a_finished_run_is_counted_exactly_and_a_stopped_one_counts_what_it_rendered(tmp_path):
    first = make_plan(_state(tmp_path, tmp_path / "empty"), calibrate=False)
    assert not first.from_journal and first.cached == 0 and first.renders > 0

    keys = [f"{i:064x}" for i in range(10)]
    stopped_state = _state(tmp_path, tmp_path / "c1")
    _ran(stopped_state, keys, stored=6)
    record_run(stopped_state, wall_s=12.0, finished=False)
    stopped = make_plan(_state(tmp_path, tmp_path / "c1"), calibrate=False)
    # the stopped run rendered 6 of the 10 it asked for: the plan says so, not "0 in the cache"
    assert stopped.stopped and stopped.cached == 6 and stopped.renders == max(first.renders, 10)
    assert "counted from a stopped run" in stopped.describe()

    done_state = _state(tmp_path, tmp_path / "c2")
    _ran(done_state, keys, stored=10)
    record_run(done_state, wall_s=25.0)  # 20 s of renders, 5 s of overhead
    done = make_plan(_state(tmp_path, tmp_path / "c2"), calibrate=False)
    assert done.from_journal and (done.renders, done.cached, done.to_render) == (10, 10, 0)
    assert done.estimate_s == pytest.approx(5.0) and done.rates == "measured"
    for key in keys[:3]:  # three entries gone: checked, not guessed, at the measured 2 ms per sample
        done_state.cache.path_for(key).unlink()
    again = make_plan(_state(tmp_path, tmp_path / "c2"), calibrate=False)
    assert (again.cached, again.to_render) == (7, 3) and again.estimate_s == pytest.approx(5.0 + 3 * 2.0)


def test_plan_only_prints_the_plan_and_renders_nothing(tmp_path, capsys):
    experiment = tmp_path / "quick.toml"
    experiment.write_text(
        '[[environments]]\npreset = "iso3664"\n[viewpoints]\ndistances_m = [3.0]\nangles_deg = [0.0]\n'
        '[lengths]\nstart_mm = 0.0\nstop_mm = 15.0\nstep_mm = 7.5\n[quality]\npreset = "draft"\nspp = 4\n'
        '[mapping]\nlevels = 3\n[experiment]\noutput = "out"\n')
    assert main(["run", str(experiment), "--plan-only", "--cache", str(tmp_path / "cache")]) == 0
    out = capsys.readouterr().out
    assert out.startswith("plan: 1 viewpoint(s) x 3 lengths") and "0 of them in the render cache" in out
    assert not (tmp_path / "out").exists() and not (tmp_path / "cache").exists()
    assert main(["demo", "--quick", "--plan-only", "--cache", str(tmp_path / "cache")]) == 0
    assert capsys.readouterr().out.startswith("plan: 2 viewpoint(s) x 11 lengths")


def test_the_bar_counts_renders_and_ends_at_what_was_done(tmp_path):
    """Each key asked of the render cache is one unit, found there or made, repeats not again; the
    total is the plan's estimate while the run goes and what was done when it ends (it stopped at
    115/116 when it counted steps)."""
    import io

    from rich.console import Console

    from grasspixel.experiment.progress import RunProgress

    for estimate in (3, 50):  # an estimate below and above what the run does
        cache = RenderCache(tmp_path / f"c{estimate}")
        output = io.StringIO()
        bar = RunProgress(estimate, Console(file=output, width=120), enabled=True)
        cache.on_new_key = lambda: bar.advance(1)
        with bar:
            for key in [f"{i:064x}" for i in (1, 2, 3, 2, 4, 5, 1, 6, 7)]:  # 7 keys, 2 repeats
                cache.get_or_render(key, lambda: np.zeros((2, 2, 3), np.float32), kind="mitsuba:thin", samples=16)
        assert (bar.completed, bar.total) == (7, 7)
        assert output.getvalue().rstrip().splitlines()[-1].count("7/7") == 1, output.getvalue()
        assert cache.costs["mitsuba:thin"].renders == 7 and cache.costs["mitsuba:thin"].samples == 7 * 16


def test_a_stopped_bar_keeps_its_estimate(tmp_path):
    from grasspixel.experiment.progress import RunProgress

    bar = RunProgress(10, None, enabled=False)
    with pytest.raises(KeyboardInterrupt):
        with bar:
            bar.advance(4)
            raise KeyboardInterrupt
    assert (bar.completed, bar.total) == (4, 10)  # not "done" after Ctrl-C


def test_the_rate_record_follows_the_last_runs_and_survives_a_bad_file(tmp_path):
    from grasspixel.render.cache import RenderCost
    from grasspixel.render.rates import RATE_DECAY, RenderRates

    rates = RenderRates.load(tmp_path)
    rates.update({"mitsuba:thin": RenderCost(4, 10_000, 3.0), "mitsuba:chart": RenderCost(0, 0, 0.0)})
    rates.overhead_s = 12.5
    rates.save()
    again = RenderRates.load(tmp_path)
    assert again.seconds_per_sample("mitsuba:thin") == pytest.approx(3.0e-4) and again.overhead_s == 12.5
    assert again.seconds_per_sample("mitsuba:chart") is None  # nothing rendered: no rate
    again.update({"mitsuba:thin": RenderCost(4, 10_000, 1.0)})
    assert again.seconds_per_sample("mitsuba:thin") == pytest.approx((RATE_DECAY * 3.0 + 1.0) / ((RATE_DECAY + 1) * 1e4))
    (tmp_path / "plans" / "rates.json").write_text('{"kinds": {"x": {"samples": "a lot"}}, "overhead_s": -3}')
    broken = RenderRates.load(tmp_path)
    assert broken.kinds == {} and broken.overhead_s is None
