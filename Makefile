# nac_robot: every target that needs Python depends on $(STAMP), which creates
# .venv and installs the project (editable, with its dev extra) on a fresh clone.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-stamp
# The scripts below simulate headlessly: dm_control picks no OpenGL backend (nac-robot itself
# does the same), unless the user chose one.
export MUJOCO_GL ?= disable

.PHONY: help test test-all check format bench profile imitate learn-swing replay reproduce compare browser-check clean

help:
	@echo "make learn-swing  # main job: imitation (if needed), then episodic NAC on the T-ball swing"
	@echo "make test         # the test suite CI runs (headless, < 10 min)"
	@echo "make imitate | replay | reproduce | compare | bench | profile | check | format | clean"
	@echo "make browser-check  # the recordings in rerun's web viewer, in headless Chromium"

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[dev]"
	@touch $(STAMP)

test: $(STAMP)
	$(PY) -m pytest -q -m "not slow"

test-all: $(STAMP)
	$(PY) -m pytest -q

check: $(STAMP)
	$(PY) -m ruff check nac_robot experiments tests benchmarks
	$(PY) -m ruff format --check nac_robot experiments tests benchmarks
	$(PY) -m mypy nac_robot

format: $(STAMP)
	$(PY) -m ruff check --fix nac_robot experiments tests benchmarks
	$(PY) -m ruff format nac_robot experiments tests benchmarks

bench: $(STAMP)
	$(PY) benchmarks/bench_tball.py

# Where a learn-swing update's time goes: the default job, whole, timed by phase.
profile: $(STAMP)
	$(PY) benchmarks/profile_learn_swing.py

# The imitation: demonstration -> mink IK -> DMP fit -> simulated swing (runs/imitation/).
imitate: $(STAMP)
	$(VENV)/bin/nac-robot imitate

# The main job: learns from runs/imitation/ (imitating first if it is missing); resumes if killed.
learn-swing: $(STAMP)
	$(VENV)/bin/nac-robot learn-swing

# The paper's other results at full budget (Figs. 1, 3, 4) plus the slow tests (~30 min on 2 cores).
reproduce: $(STAMP)
	$(PY) experiments/lqr_landscape.py --full --out runs/reproduce/lqr_landscape
	$(PY) experiments/cartpole.py --full --out runs/reproduce/cartpole
	$(PY) experiments/motor_primitive_toy.py --full --out runs/reproduce/motor_primitive_toy
	$(PY) -m pytest -q -m slow

# Learners side by side on the swing (eNAC, REINFORCE, GPOMDP, CMA-ES, PoWER; 5 seeds, ~15 min).
compare: $(STAMP)
	$(VENV)/bin/nac-robot compare

# Opens runs/learn-swing/episodes.rrd in the rerun viewer (headless: says how to serve it).
replay: $(STAMP)
	$(VENV)/bin/nac-robot replay

# The recordings as a person sees them: rerun's web viewer in headless Chromium (Debian:
# apt-get install chromium; the [browser] extra, playwright, is installed here). Runs the
# real-browser tests, then a fresh imitation and default learn-swing run in runs/browser-check/,
# and screenshots both recordings (viewer.png beside each), checking that the 3D view shows the
# arm, the bat, the ball, its trail and its landing marker (~5 min on 2 cores).
BROWSER_STAMP := $(VENV)/.browser-stamp
$(BROWSER_STAMP): $(STAMP)
	$(PY) -m pip install --quiet -e ".[dev,browser]"
	@touch $(BROWSER_STAMP)

BROWSER_RUN := runs/browser-check
browser-check: $(BROWSER_STAMP)
	$(PY) -m pytest -q -m slow tests/test_browser.py
	rm -rf $(BROWSER_RUN)
	$(VENV)/bin/nac-robot imitate --out-dir $(BROWSER_RUN)/imitation --no-progress
	$(VENV)/bin/nac-robot learn-swing --out-dir $(BROWSER_RUN)/learn-swing \
		--imitation-dir $(BROWSER_RUN)/imitation --no-progress
	$(PY) tests/browser_check.py $(BROWSER_RUN)/imitation/imitation.rrd \
		--out $(BROWSER_RUN)/imitation/viewer.png --flight
	$(PY) tests/browser_check.py $(BROWSER_RUN)/learn-swing/episodes.rrd \
		--out $(BROWSER_RUN)/learn-swing/viewer.png --flight

clean:
	rm -rf $(VENV) runs .pytest_cache .ruff_cache .mypy_cache
