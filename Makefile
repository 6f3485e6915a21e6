# cyclic_motion: the two set-up commands are `make demo` and `make test`.
# Each creates the virtual environment it needs if it is missing.
#   make test                 Blender 4.5 LTS (Python 3.11), .venv
#   make test BLENDER=5.2     Blender 5.2 LTS (Python 3.13), .venv-5.2
BLENDER ?= 4.5

ifeq ($(BLENDER),5.2)
VENV ?= .venv-5.2
PYTHON_BOOT ?= env PYENV_VERSION=3.13.0 $(shell command -v python3.13 || echo python3.13)
else ifeq ($(BLENDER),4.5)
VENV ?= .venv
PYTHON_BOOT ?= $(shell command -v python3.11 || echo python3)
else
$(error BLENDER must be 4.5 or 5.2)
endif

PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
REQ := requirements/blender-$(BLENDER).txt
DEMO_OUT ?= demo_output
PYTEST_ARGS ?=

.PHONY: env demo test test-core test-blender bench clean extension test-extension

$(STAMP): $(REQ)
	test -x $(PY) || $(PYTHON_BOOT) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check --upgrade pip
	$(PY) -m pip install --quiet --disable-pip-version-check -r $(REQ)
	cp $(REQ) $(STAMP)

env: $(STAMP)

demo: env
	$(PY) -m cyclic_motion demo --out $(DEMO_OUT) --overwrite

test: env
	$(PY) -m pytest tests -q $(PYTEST_ARGS)

test-core: env
	$(PY) -m pytest tests/core -q $(PYTEST_ARGS)

test-blender: env
	$(PY) -m pytest tests/blender -q $(PYTEST_ARGS)

# Every benchmark that runs on the shipped data (bench_track.py needs footage and a model:
# see its --help and docs/TRACKING.md).
bench: env
	$(PY) benchmarks/bench_import.py
	$(PY) benchmarks/bench_learn.py
	$(PY) benchmarks/bench_render.py

clean:
	rm -rf $(DEMO_OUT) .pytest_cache

# The extension zip(s): every platform the manifest claims (dist/cyclic_motion-*.zip).
extension: env
	$(PY) tools/build_extension.py

# Install the linux-x64 zip as Blender does, into bpy-only environments of both
# Blender versions (no scipy/cv2 of their own), and use the installed add-on.
EXT45 := .venv-ext-4.5/bin/python
EXT52 := .venv-ext-5.2/bin/python

$(EXT45): requirements/extension-4.5.txt
	test -x $@ || $(shell command -v python3.11 || echo python3) -m venv .venv-ext-4.5
	$@ -m pip install --quiet --disable-pip-version-check -r $<
	touch $@

$(EXT52): requirements/extension-5.2.txt
	test -x $@ || env PYENV_VERSION=3.13.0 $(shell command -v python3.13 || echo python3.13) -m venv .venv-ext-5.2
	$@ -m pip install --quiet --disable-pip-version-check -r $<
	touch $@

test-extension: env $(EXT45) $(EXT52)
	$(PY) tools/build_extension.py --platforms linux-x64
	CM_EXT_ZIP="$$(ls $(abspath dist)/cyclic_motion-*-linux_x64.zip)" \
	CM_EXT_PYTHONS="$(abspath $(EXT45)) $(abspath $(EXT52))" \
	$(PY) -m pytest tests/extension/check_installed_extension.py -q
