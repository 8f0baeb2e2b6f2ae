# segflow: two commands do everything (see README "Quick start").
#   make campaign   set up, then run the default Snakemake campaign (reduced size, 2 cores)
#   make test       set up, then run the test suite
#   make validation set up, then run the validation campaign (config/validation.yaml, ~2.7 CPU-hours of DEM)
#   make docs       the reference site (docs/ + the API from the docstrings) into site/
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.stamp-install
CORES  ?= 2

.PHONY: setup setup-test liggghts test campaign validation bench lint schema docs clean

$(STAMP): pyproject.toml setup.py
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e ".[test]"
	$(BIN)/python -c "from segflow.engines.lammps import install_preload_pth as f; print('preload:', f())"
	touch $@

# what a campaign needs (the Python package, LAMMPS from its wheel); the tests need LIGGGHTS too
setup: $(STAMP)

setup-test: setup liggghts

# LIGGGHTS 3.8, the second DEM engine (Debian package 'liggghts', Open MPI), for the tests only
# (no campaign uses it): installed when missing and apt-get can run as root; otherwise a note
# (its tests then skip, or fail under CI=true)
liggghts:
	@command -v liggghts >/dev/null 2>&1 || { \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	    { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq \
	      --no-install-recommends liggghts >/dev/null; } || \
	      echo "note: apt-get could not install liggghts; its tests skip (fail under CI=true)"; \
	  else \
	    echo "note: LIGGGHTS is not installed (sudo apt-get install liggghts); its tests skip (fail under CI=true)"; \
	  fi; }

test: setup-test
	$(BIN)/python -m pytest

campaign: setup
	$(BIN)/snakemake --cores $(CORES) --workflow-profile profiles/default

validation: setup
	mkdir -p validation
	$(BIN)/snakemake -s $(CURDIR)/Snakefile --cores $(CORES) --workflow-profile $(CURDIR)/profiles/default \
		--configfile $(CURDIR)/config/validation.yaml --directory validation

bench: setup
	$(BIN)/python benchmarks/bench_dem.py

lint: setup
	$(BIN)/ruff check segflow postprocess continuum tests benchmarks segflow_mpi_preload.py setup.py
	$(BIN)/snakemake --lint
	$(BIN)/snakefmt --check Snakefile workflow

# the JSON schemas of the case-folder contract (docs/schema/) and the case reference
# (docs/case.md); tests/test_contract.py checks both
schema: setup
	for s in case-folder case fields-spec; do \
	  $(BIN)/segflow schema $$s -o docs/schema/$$s.schema.json || exit 1; done
	$(BIN)/segflow schema case --markdown -o docs/case.md

# the reference site (docs/, API from the docstrings) into site/; --strict: a broken link fails
$(VENV)/.stamp-docs: pyproject.toml $(STAMP)
	$(BIN)/python -m pip install -q -e ".[docs]"
	touch $@

docs: $(VENV)/.stamp-docs
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict

clean:
	rm -rf $(VENV) .pytest_cache .snakemake site
