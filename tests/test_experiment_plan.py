"""The plan printed before a run counts the render cache (issue 25): after a finished run, after a
stopped one, and on a first run; ``--plan-only`` prints it and renders nothing."""

from __future__ import annotations

from pathlib import Path

import numpy as np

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


def _cache_with(directory: Path, keys: list[str], stored: int) -> RenderCache:
    """A cache that asked for ``keys`` and holds the first ``stored`` of them."""
    cache = RenderCache(directory)
    for key in keys[:stored]:
        cache.store(key, np.zeros((2, 2, 3), dtype=np.float32))
    cache.keys_used.extend(keys)
    cache.stats.misses = stored
    return cache


def test_a_finished_run_is_counted_exactly_and_a_stopped_one_counts_what_it_rendered(tmp_path):
    config = parse_experiment(EXPERIMENT, tmp_path, default_name="plan")
    first = make_plan(config, RenderCache(tmp_path / "empty"))
    assert not first.from_journal and first.cached == 0 and first.renders > 0

    keys = [f"{i:064x}" for i in range(10)]
    stopped_cache = _cache_with(tmp_path / "c1", keys, stored=6)
    record_run(config, stopped_cache, wall_s=12.0, finished=False)
    stopped = make_plan(config, RenderCache(tmp_path / "c1"))
    # the stopped run rendered 6 of the 10 it asked for: the plan says so, not "0 in the cache"
    assert stopped.stopped and stopped.cached == 6 and stopped.renders == max(first.renders, 10)
    assert stopped.estimate_s == (stopped.renders - 6) * 2.0  # 12 s over its 6 renders
    assert "counted from a stopped run" in stopped.describe()

    done_cache = _cache_with(tmp_path / "c2", keys, stored=10)
    record_run(config, done_cache, wall_s=20.0)
    done = make_plan(config, RenderCache(tmp_path / "c2"))
    assert done.from_journal and (done.renders, done.cached, done.to_render) == (10, 10, 0)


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
