# Two commands do all the set-up on a fresh machine: `make study` and `make test`.
# Both create .venv and install into it when needed.
PY      ?= python3
VENV    ?= .venv
VPY     := $(VENV)/bin/python
VPIP    := $(VENV)/bin/pip
STAMP   := $(VENV)/.installed-stamp
JOBS    ?= 2

.PHONY: install test test-fast study regen regen-check docs bench clean

$(STAMP): pyproject.toml
	test -x $(VPY) || $(PY) -m venv $(VENV)
	$(VPIP) install -q --upgrade pip setuptools wheel
	# torch first, pinned: it takes the local CPU build; a looser requirement pulls CUDA wheels.
	$(VPIP) install -q torch==2.13.0
	$(VPIP) install -q -e ".[dev]"
	# the compiled plant libraries, MPC kernels and speed-quantile kernel, once per machine (the cache in ~/.cache/mcttool);
	# without a C compiler mcttool runs on CasADi and numpy, so the install goes on
	$(VENV)/bin/mcttool build || echo "note: mcttool build failed (above); the plant falls back to CasADi"
	touch $(STAMP)

install: $(STAMP)

test: $(STAMP)
	$(VENV)/bin/mcttool regen --check
	$(VPY) -m pytest -n $(JOBS) --dist loadfile -q

# The fast subset for the edit-test loop: everything not marked slow (integration runs,
# regeneration, trainings), under 2 min on this 2-core machine.
test-fast: $(STAMP)
	$(VPY) -m pytest -n $(JOBS) --dist loadfile -q -m "not slow"

# The design-point trim and linear model, then the paper's study: 24 h on both embedded
# profiles for the DQN, fixed 50 m and the oracle, written to study-out/ (a few minutes).
study: $(STAMP)
	$(VENV)/bin/mcttool study design-point
	$(VENV)/bin/mcttool study paper --out study-out

regen: $(STAMP)
	$(VENV)/bin/mcttool regen

regen-check: $(STAMP)
	$(VENV)/bin/mcttool regen --check

docs: $(STAMP)
	$(VENV)/bin/sphinx-build -W --keep-going -b html docs docs/_build/html

bench: $(STAMP)
	$(VPY) benchmarks/bench_plant.py

clean:
	rm -rf build dist *.egg-info docs/_build .pytest_cache
