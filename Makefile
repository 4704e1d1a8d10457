# The README's two commands: `make demo` and `make test`. Each creates .venv when missing
# and installs the project (and the Debian packages offscreen rendering needs) into it.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
OUT ?= outputs/demo

.PHONY: demo test lint bench study sysdeps clean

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
	@# Xvfb for the `irss-mj play` test (the viewer needs an X display), xdotool to type in it.
	@if ! command -v xvfb-run >/dev/null || ! command -v xdotool >/dev/null; then \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	    (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq \
	      xvfb xauth xdotool >/dev/null) || \
	      echo "warning: could not install Xvfb; the play test will be skipped"; \
	  else echo "note: Xvfb missing and not root; the play test will be skipped"; fi; \
	fi

# The main job on its defaults: a 2-minute 3 vs 3 match of the learning team (simulated
# operator + Q-learning teammates) against the pre-programmed opponent, on magnetic sensing;
# then a 10-second video of a match (skipped with a message where no GL backend works).
demo: $(STAMP) sysdeps
	$(VENV)/bin/irss-mj match --seconds 120 --seed 0 --ally learning \
	  --opponent opponent_balanced --qtable $(OUT)/qtable.npz --out $(OUT) --progress
	-$(VENV)/bin/irss-mj render --seconds 10 --seed 0 --ally learning \
	  --opponent opponent_balanced --out $(OUT)/match.mp4
	@echo "demo outputs are in $(OUT)/: match.json (score and statistics), qtable.npz (the"
	@echo "learned Q-tables; run make demo again to keep learning), match.mp4 (a video)"

# The whole suite, then the kernel tests again as plain Python (NUMBA_DISABLE_JIT=1): the
# compiled functions are the only implementation, so their uncompiled run is the check
# that the code numba compiles means what it says.
test: $(STAMP) sysdeps
	$(PY) -m pytest -q -n auto --dist worksteal --durations=15
	NUMBA_DISABLE_JIT=1 $(PY) -m pytest -q -n auto --dist worksteal -m 'kernel and not slow'

# The full study at its pre-registered sizes (docs/experiments.md, "Pre-registration of the
# full study"): about 6,200 two-minute games and 1,800 short trials, about 4 hours on 2
# quiet cores (4.5-5 s a game per core, measured 2026-12-18), 8 on a loaded machine.
# Every run is checkpointed per game: `make study` again resumes where it stopped.
# Section 4.2's fixed arm is the headroom control's best fixed policy, read from its
# summary (HEADROOM=DIR: a headroom run of record elsewhere). Last, the claims table.
STUDY ?= outputs/study
WORKERS ?= 2
HEADROOM ?= $(STUDY)/headroom
EXP = $(PY) -m experiments
study: $(STAMP)
	$(EXP) premise --out $(STUDY)/premise --workers $(WORKERS) --resume
	$(EXP) case1 --out $(STUDY)/case1 --workers $(WORKERS) --resume
	$(EXP) case2 --out $(STUDY)/case2 --workers $(WORKERS) --resume
	$(EXP) skills --out $(STUDY)/skills --resume
	$(EXP) headroom --out $(HEADROOM) --workers $(WORKERS) --resume
	@test -f $(HEADROOM)/summary.json || { echo "error: no $(HEADROOM)/summary.json"; exit 2; }
	$(EXP) sim-human --out $(STUDY)/sim_human --arms learning,linear,baseline,fixed \
	  --fixed-policy $$($(PY) -c "import json; print(json.load(open('$(HEADROOM)/summary.json'))['best_fixed'])") \
	  --evaluate-games 50 --workers $(WORKERS) --resume
	$(EXP) two-operators --out $(STUDY)/two_operators --workers $(WORKERS) --resume
	$(EXP) backup --out $(STUDY)/backup --workers $(WORKERS) --resume
	$(EXP) state-reduction --out $(STUDY)/state_reduction --workers $(WORKERS) --resume
	$(EXP) adaptation --out $(STUDY)/adaptation --workers $(WORKERS) --resume
	$(EXP) sensing --out $(STUDY)/sensing --workers $(WORKERS) --resume
	$(EXP) claims $(STUDY)

lint: $(STAMP)
	$(VENV)/bin/ruff check .

bench: $(STAMP)
	$(PY) benchmarks/throughput.py

clean:
	rm -rf $(VENV) outputs .pytest_cache
