"""The content-hash render cache: keys, hits and misses, corrupt entries, atomic writes."""

from __future__ import annotations

import numpy as np
import pytest

from grasspixel.render.cache import RenderCache, default_cache_dir, render_key

VERSIONS = {"grasspixel": "test", "mitsuba": "3.x"}


def _key(**changes):
    args = dict(description={"pixel": {"length_mm": 0.0}, "materials": {"yellow": [1, 1, 0]}},
                window_px=(10, 20, 42, 52), spp=16, seed=0, max_depth=64, variant="llvm_ad_rgb",
                versions=VERSIONS)
    args.update(changes)
    return render_key(**args)


def test_key_changes_with_everything_that_determines_a_render():
    base = _key()
    changed = [
        _key(description={"pixel": {"length_mm": 0.75}, "materials": {"yellow": [1, 1, 0]}}),
        _key(description={"pixel": {"length_mm": 0.0}, "materials": {"yellow": [1, 1, 0.01]}}),
        _key(window_px=(10, 20, 42, 53)),
        _key(spp=17),
        _key(seed=1),
        _key(max_depth=32),
        _key(variant="scalar_rgb"),
        _key(versions={"grasspixel": "other", "mitsuba": "3.x"}),
    ]
    assert len(set(changed + [base])) == len(changed) + 1
    # Key order inside the description does not matter (canonical JSON).
    assert _key(description={"materials": {"yellow": [1, 1, 0]}, "pixel": {"length_mm": 0.0}}) == base


def test_hits_misses_and_persistence(tmp_path):
    calls = []

    def render():
        calls.append(1)
        return np.random.default_rng(len(calls)).random((4, 5, 3)).astype(np.float32)

    cache = RenderCache(tmp_path)
    key = _key()
    first = cache.get_or_render(key, render, shape=(4, 5, 3))
    second = cache.get_or_render(key, render, shape=(4, 5, 3))
    assert np.array_equal(first, second) and len(calls) == 1
    assert (cache.stats.hits, cache.stats.misses, cache.stats.writes) == (1, 1, 1)
    # A fresh cache on the same folder reads the entry from disk, bit for bit.
    again = RenderCache(tmp_path).get_or_render(key, render, shape=(4, 5, 3))
    assert np.array_equal(again, first) and len(calls) == 1
    # No temporary files are left beside the entry.
    files = [p.name for p in tmp_path.rglob("*") if p.is_file()]
    assert files == [f"{key}.npz"]


@pytest.mark.parametrize("damage", ["truncate", "flip", "garbage", "wrong_shape"])
def test_corrupt_entry_is_ignored_and_rendered_again(tmp_path, damage):
    image = np.full((4, 5, 3), 0.25, dtype=np.float32)
    cache = RenderCache(tmp_path, memory_entries=0)
    key = _key()
    cache.store(key, image)
    path = cache.path_for(key)
    data = bytearray(path.read_bytes())
    if damage == "truncate":
        path.write_bytes(bytes(data[: len(data) // 2]))
    elif damage == "flip":
        # Flip a byte inside the stored image (npz without compression keeps it verbatim).
        raw = np.float32(0.25).tobytes()
        at = bytes(data).find(raw * 4)
        assert at > 0
        data[at] ^= 0xFF
        path.write_bytes(bytes(data))
    elif damage == "garbage":
        path.write_bytes(b"not an npz file")
    shape = (4, 6, 3) if damage == "wrong_shape" else (4, 5, 3)
    # the same inputs render the same image (a flipped byte leaves the stored checksum, which
    # the re-render is checked against); a wrong-shape entry cannot be this request's render
    fresh = np.full(shape, 0.25 if damage == "flip" else 0.5, dtype=np.float32)
    got = RenderCache(tmp_path, memory_entries=0)
    result = got.get_or_render(key, lambda: fresh, shape=shape)
    assert np.array_equal(result, fresh)
    assert got.stats.corrupt == 1 and got.stats.misses == 1
    # The re-rendered entry replaced the corrupt one.
    assert np.array_equal(RenderCache(tmp_path, memory_entries=0).load(key, shape), fresh)
    assert got.stats.verified == (1 if damage == "flip" else 0)


def test_one_key_never_names_two_images(tmp_path):
    """A re-render that differs from the stored digest, or a verified hit that differs, is an error."""
    from grasspixel.render.cache import CacheConflictError

    key = _key()
    image = np.full((4, 5, 3), 0.25, dtype=np.float32)
    RenderCache(tmp_path).store(key, image)
    path = RenderCache(tmp_path).path_for(key)
    data = bytearray(path.read_bytes())
    at = bytes(data).find(np.float32(0.25).tobytes() * 4)
    data[at] ^= 0xFF  # damage the image, keep its stored checksum
    path.write_bytes(bytes(data))
    other = np.full((4, 5, 3), 0.5, dtype=np.float32)
    cache = RenderCache(tmp_path, memory_entries=0)
    with pytest.raises(CacheConflictError, match="names two images"):
        cache.get_or_render(key, lambda: other, shape=(4, 5, 3))
    assert cache.stats.conflicts == 1 and cache.stats.corrupt == 1
    # the last bits of a pixel may change with the order of Dr.Jit's parallel sums: not a conflict
    nearly = RenderCache(tmp_path / "n")
    nearly.store(key, image)
    nearly.store(key, (image * np.float32(1 + 1e-7)).astype(np.float32))
    assert nearly.stats.conflicts == 0 and nearly.stats.verified == 1
    # verify mode renders every hit again and compares
    RenderCache(tmp_path / "v").store(key, image)
    checked = RenderCache(tmp_path / "v", memory_entries=0, verify=True)
    assert np.array_equal(checked.get_or_render(key, lambda: image.copy(), shape=(4, 5, 3)), image)
    assert checked.stats.verified == 1 and checked.stats.hits == 1
    with pytest.raises(CacheConflictError):
        checked.get_or_render(key, lambda: other, shape=(4, 5, 3))


def test_default_folder_follows_the_platform():
    assert str(default_cache_dir({"HOME": "/home/u"}, "linux")) == "/home/u/.cache/grasspixel/renders"
    assert str(default_cache_dir({"HOME": "/home/u", "XDG_CACHE_HOME": "/x"}, "linux")) == "/x/grasspixel/renders"
    assert str(default_cache_dir({"HOME": "/Users/u"}, "darwin")) == "/Users/u/Library/Caches/grasspixel/renders"
    assert default_cache_dir({"GRASSPIXEL_CACHE_DIR": "/c", "HOME": "/h"}, "linux").as_posix() == "/c"


def test_disabled_cache_never_writes(tmp_path):
    cache = RenderCache(tmp_path / "off", enabled=False, memory_entries=0)
    cache.get_or_render(_key(), lambda: np.zeros((2, 2, 3), np.float32))
    cache.get_or_render(_key(), lambda: np.zeros((2, 2, 3), np.float32))
    assert cache.stats.misses == 2 and not (tmp_path / "off").exists()
