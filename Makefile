# Everything a fresh machine needs: `make demo` and `make test`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
PYTEST_ARGS ?= -m "not slow"
# What `make demo` and `make test` use: every extra (the Cycles one only on Python 3.11).
EXTRAS ?= test,cluster,photos,cycles,sensitivity

.PHONY: all setup llvm bpy-libs apt-install demo test test-all bench clean

all: test

# Debian libraries, installed where apt and root are available; elsewhere skipped with a note.
# Mitsuba's LLVM variants need LLVM >= 16 (19 is the tested one); without it the renderer falls
# back to scalar_rgb with a warning. bpy (the `cycles` extra, Blender as a module) links X11 and
# OpenGL libraries at import even without a display (`ldd` on bpy/__init__.so); without them only
# the Cycles engine is missing.
LLVM_PACKAGES := libllvm19
BPY_PACKAGES := libx11-6 libxext6 libxfixes3 libxi6 libxrender1 libxkbcommon0 libsm6 libgl1

llvm:
	@$(MAKE) --no-print-directory apt-install PACKAGES="$(LLVM_PACKAGES)" WHAT="rendering will use scalar_rgb"

bpy-libs:
	@$(MAKE) --no-print-directory apt-install PACKAGES="$(BPY_PACKAGES)" WHAT="the Cycles engine will not import"

apt-install:
	@if command -v dpkg >/dev/null 2>&1 && dpkg -s $(PACKAGES) >/dev/null 2>&1; then :; \
	elif command -v apt-get >/dev/null 2>&1 && [ "$$(id -u)" = 0 ]; then \
	  (apt-get install -y -q $(PACKAGES) >/dev/null 2>&1 || \
	   (apt-get update -q >/dev/null 2>&1 && apt-get install -y -q $(PACKAGES) >/dev/null 2>&1)) || \
	  echo "note: $(PACKAGES) could not be installed; $(WHAT)"; \
	fi

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[$(EXTRAS)]'
	@touch $(STAMP)

setup: llvm bpy-libs $(STAMP)

demo: setup
	$(BIN)/grasspixel demo

test: setup
	$(BIN)/python -m pytest $(PYTEST_ARGS)

test-all: setup
	$(BIN)/python -m pytest

bench: setup
	@for b in bench/*.py; do echo "== $$b"; $(BIN)/python $$b || exit 1; done

clean:
	rm -rf $(VENV) build *.egg-info src/*.egg-info .pytest_cache
