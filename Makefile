# The README's two commands: `make demo` and `make test`. Each creates .venv when missing
# and installs the project (and the Debian packages offscreen rendering needs) into it.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
OUT ?= outputs/demo

.PHONY: demo test lint bench sysdeps clean

$(STAMP): pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[dev]'
	@touch $@

# Mesa's software EGL for headless rendering. Installed when missing and we are root;
# elsewhere rendering tests skip with a message.
sysdeps:
	@if ! ldconfig -p 2>/dev/null | grep -q libEGL_mesa; then \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	    (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq \
	      libegl-mesa0 libegl1 libgl1-mesa-dri libgles2 >/dev/null) || \
	      echo "warning: could not install Mesa EGL; offscreen rendering will be skipped"; \
	  else echo "note: Mesa EGL missing and not root; offscreen rendering will be skipped"; fi; \
	fi
	@# Xvfb for the `irss-mj play` test (the viewer needs an X display).
	@if ! command -v xvfb-run >/dev/null; then \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	    (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq \
	      xvfb xauth >/dev/null) || \
	      echo "warning: could not install Xvfb; the play test will be skipped"; \
	  else echo "note: Xvfb missing and not root; the play test will be skipped"; fi; \
	fi

demo: $(STAMP) sysdeps
	$(VENV)/bin/irss-mj match --seconds 120 --seed 0 --out $(OUT) --progress
	@echo "demo outputs are in $(OUT)/"

test: $(STAMP) sysdeps
	$(PY) -m pytest -q

lint: $(STAMP)
	$(VENV)/bin/ruff check .

bench: $(STAMP)
	$(PY) benchmarks/throughput.py

clean:
	rm -rf $(VENV) outputs .pytest_cache
