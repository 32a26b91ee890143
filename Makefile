# rotorstab — the whole set-up is `make demo` and `make test` on a machine with Python >= 3.11.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-$(shell cat pyproject.toml | cksum | cut -d' ' -f1)

.DEFAULT_GOAL := help
.PHONY: help demo test test-all lint fmt bench bench-update examples clean

help:  ## list the targets
	@grep -E '^[a-z-]+:.*##' $(MAKEFILE_LIST) | awk -F':.*## ' '{printf "  make %-10s %s\n", $$1, $$2}'

$(STAMP): pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	@# An editable install leaves the package uncompiled; where PYTHONDONTWRITEBYTECODE is
	@# set, every command would compile its ~100 modules again (0.3 s of a small sweep).
	$(BIN)/python -m compileall -q rotorstab
	@rm -f $(VENV)/.installed-* && touch $@

demo: $(STAMP)  ## create .venv, install, run a real sweep on configs/smoke.yaml
	$(BIN)/rotorstab --version
	$(BIN)/rotorstab sweep configs/smoke.yaml --out results/smoke
	@echo "demo outputs in results/smoke/ (points.csv, exponents.csv, boundary.csv, boundary.png, run.json)"

test: $(STAMP)  ## run the test suite (without the tests marked slow)
	$(BIN)/python -m pytest -m "not slow" -q

test-all: $(STAMP)  ## run every test, the slow ones too
	$(BIN)/python -m pytest -q

lint: $(STAMP)  ## ruff format --check and ruff check
	$(BIN)/ruff format --check rotorstab tests benchmarks
	$(BIN)/ruff check rotorstab tests benchmarks

fmt: $(STAMP)  ## format the code and apply safe fixes
	$(BIN)/ruff format rotorstab tests benchmarks
	$(BIN)/ruff check --fix rotorstab tests benchmarks

bench: $(STAMP)  ## Floquet method and sweep benchmarks (several minutes), tables in benchmarks/out/ (ignored)
	$(BIN)/python benchmarks/bench_floquet.py
	$(BIN)/python benchmarks/bench_sweep.py
	$(BIN)/python benchmarks/bench_cli.py
	$(BIN)/python benchmarks/bench_large.py

bench-update:  ## copy benchmarks/out/*.md over the committed benchmarks/results.md, sweep_results.md
	@test -f benchmarks/out/results.md && test -f benchmarks/out/sweep_results.md \
	  || { echo "run 'make bench' first"; exit 1; }
	cp benchmarks/out/results.md benchmarks/out/sweep_results.md benchmarks/

examples: $(STAMP)  ## regenerate the case PNGs in examples/ (about 10 minutes: Fig. 1 trims periodic orbits)
	@mkdir -p examples
	@for c in wu-sinha-fig1 kaza-kvaternik-fig4 kaza-kvaternik-fig5 kaza-kvaternik-fig6 elastic-coupling pitch-lag dynamic-inflow; do \
	  $(BIN)/rotorstab sweep configs/$$c.yaml --out results/$$c --quiet || exit 1; \
	  for f in boundary exponents; do \
	    if [ -f results/$$c/$$f.png ]; then cp results/$$c/$$f.png examples/$$c.png; fi; \
	  done; \
	done
	$(BIN)/rotorstab onset configs/critical-mu.yaml --vary mu --out results/critical-mu > /dev/null
	cp results/critical-mu/onset.png examples/critical-mu.png

clean:  ## remove the virtual environment and results
	rm -rf $(VENV) results .pytest_cache .ruff_cache

.PHONY: examples-blade
examples-blade: $(STAMP)  ## regenerate the blade pictures in examples/ (about half a minute)
	@mkdir -p examples
	$(BIN)/rotorstab frequencies configs/s5-blade.yaml --rpm 0,4000,41 --out results/s5-blade > /dev/null
	cp results/s5-blade/fan.png examples/s5-blade-fan.png
	$(BIN)/rotorstab frequencies configs/hingeless-blade.yaml --rpm 0,480,49 --out results/hingeless-blade > /dev/null
	cp results/hingeless-blade/fan.png examples/hingeless-blade-fan.png
	$(BIN)/rotorstab sweep configs/hingeless-rotor-rpm.yaml --out results/hingeless-rotor-rpm > /dev/null
	cp results/hingeless-rotor-rpm/path.png examples/hingeless-rotor-rpm-path.png
	cp results/hingeless-rotor-rpm/exponents.png examples/hingeless-rotor-rpm.png
