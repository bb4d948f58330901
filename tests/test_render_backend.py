"""Variant selection and LLVM discovery (grasspixel.render.backend)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from grasspixel.errors import RenderError
from grasspixel.render import backend
from grasspixel.render.backend import find_llvm_library, llvm_version_of, select_variant


def _touch(root: Path, relative: str, link_to: str | None = None) -> Path:
    path = root / relative
    path.parent.mkdir(parents=True, exist_ok=True)
    if link_to is None:
        path.write_bytes(b"\x7fELF fake")
    else:
        path.symlink_to(link_to)
    return path


def test_prefers_19_over_newer_and_never_14_or_15(tmp_path):
    _touch(tmp_path, "usr/lib/x86_64-linux-gnu/libLLVM-14.so.1")
    _touch(tmp_path, "usr/lib/x86_64-linux-gnu/libLLVM-15.so.1")
    real19 = _touch(tmp_path, "usr/lib/x86_64-linux-gnu/libLLVM.so.19.1")
    _touch(tmp_path, "usr/lib/x86_64-linux-gnu/libLLVM-19.so", link_to="libLLVM.so.19.1")
    _touch(tmp_path, "usr/lib/llvm-20/lib/libLLVM.so")
    found = find_llvm_library(tmp_path, environ={})
    assert found is not None and llvm_version_of(found) == 19
    assert found.resolve() == real19.resolve()


def test_only_old_versions_gives_none(tmp_path):
    _touch(tmp_path, "usr/lib/x86_64-linux-gnu/libLLVM-14.so")
    _touch(tmp_path, "usr/lib/x86_64-linux-gnu/libLLVM-15.so")
    _touch(tmp_path, "usr/lib/llvm-14/lib/libLLVM.so")
    _touch(tmp_path, "usr/lib/x86_64-linux-gnu/libLLVM.so")  # unversioned: not trusted
    assert find_llvm_library(tmp_path, environ={}) is None


def test_newest_usable_without_19_and_versions_from_folders(tmp_path):
    _touch(tmp_path, "usr/lib/aarch64-linux-gnu/libLLVM-16.so.1")
    newest = _touch(tmp_path, "usr/lib/llvm-18/lib/libLLVM.so")
    _touch(tmp_path, "usr/lib/x86_64-linux-gnu/libLLVM-17.so", link_to="missing-target.so")  # dangling
    assert find_llvm_library(tmp_path, environ={}) == newest


def test_preset_environment_variable(tmp_path):
    preset = _touch(tmp_path, "opt/llvm/libLLVM-17.so")
    system19 = _touch(tmp_path, "usr/lib/x86_64-linux-gnu/libLLVM-19.so")
    assert find_llvm_library(tmp_path, environ={"DRJIT_LIBLLVM_PATH": str(preset)}) == preset
    old = _touch(tmp_path, "opt/llvm/libLLVM-15.so")
    assert find_llvm_library(tmp_path, environ={"DRJIT_LIBLLVM_PATH": str(old)}) == system19
    gone = str(tmp_path / "nowhere/libLLVM-19.so")
    assert find_llvm_library(tmp_path, environ={"DRJIT_LIBLLVM_PATH": gone}) == system19


def test_environment_override_is_validated(monkeypatch, mitsuba):
    monkeypatch.setenv("GRASSPIXEL_VARIANT", "no_such_variant")
    with pytest.raises(RenderError, match="GRASSPIXEL_VARIANT"):
        select_variant()
    monkeypatch.setenv("GRASSPIXEL_VARIANT", "scalar_spectral")  # installed, but not RGB
    with pytest.raises(RenderError, match="RGB"):
        select_variant()
    monkeypatch.setenv("GRASSPIXEL_VARIANT", "scalar_rgb")
    assert select_variant() == "scalar_rgb"


def test_variant_is_set_once(mitsuba):
    current = backend.active_variant()
    assert current in mitsuba.variants() and mitsuba.variant() == current
    other = "scalar_rgb" if current != "scalar_rgb" else "llvm_ad_rgb"
    with pytest.raises(RenderError, match="once per process"):
        backend.ensure_mitsuba(other)


def test_automatic_choice_matches_the_machine(mitsuba):
    if backend.cuda_available():
        expected = "cuda_ad_rgb"
    elif os.environ.get("DRJIT_LIBLLVM_PATH") or find_llvm_library() is not None:
        expected = "llvm_ad_rgb"
    else:
        expected = "scalar_rgb"
    if not os.environ.get("GRASSPIXEL_VARIANT"):
        assert backend.active_variant() == expected


_CHILD = """
import json, os, sys, warnings
os.environ.pop("DRJIT_LIBLLVM_PATH", None)
os.environ.pop("GRASSPIXEL_VARIANT", None)
from grasspixel.render.backend import select_variant
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    variant = select_variant(root=sys.argv[1])
print(json.dumps({"variant": variant, "path": os.environ.get("DRJIT_LIBLLVM_PATH"),
                  "drjit_was_imported_after": "drjit" in sys.modules,
                  "warnings": [str(w.message) for w in caught]}))
"""


def _child(root: Path) -> dict:
    out = subprocess.run([sys.executable, "-c", _CHILD, str(root)], capture_output=True, text=True,
                         check=True, timeout=120)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_fresh_process_sets_llvm_path_before_import():
    system = find_llvm_library(environ={})
    if system is None:
        pytest.skip("no LLVM >= 16 installed on this machine")
    result = _child(Path("/"))
    assert result["path"] == str(system)
    assert result["variant"] in ("llvm_ad_rgb", "cuda_ad_rgb")


def test_fresh_process_without_llvm_falls_back_with_one_warning(tmp_path):
    _touch(tmp_path, "usr/lib/x86_64-linux-gnu/libLLVM-15.so")
    result = _child(tmp_path)
    if result["variant"] == "cuda_ad_rgb":
        pytest.skip("a GPU is usable here")
    assert result["variant"] == "scalar_rgb" and result["path"] is None
    assert len(result["warnings"]) == 1 and "apt-get install libllvm19" in result["warnings"][0]
    assert "\n" not in result["warnings"][0]


def test_variant_in_use_renders_a_furnace(mitsuba, furnace_scene):
    from grasspixel.render.engine import Renderer

    rho = (0.3, 0.6, 0.9)
    image = Renderer().render_window(furnace_scene(rho=rho), (1200, 800, 1232, 832), spp=8, seed=3)
    assert image.dtype == np.float32 and image.shape == (32, 32, 3)
    sigma = image.reshape(-1, 3).std(axis=0) / np.sqrt(32 * 32)
    assert np.all(np.abs(image.reshape(-1, 3).mean(axis=0) - rho) <= 5 * sigma + 1e-6)
