# Two entry points: `make demo` and `make test`. Both bootstrap .venv on a fresh machine.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
TSTAMP := $(VENV)/.installed-test

.PHONY: demo test test-fast lint bench docs clean

# The first run's install time (venv + pip) is recorded in .venv/.install-seconds by
# whichever install target runs first (make demo or make test); the demo prints it in
# its breakdown. A start older than an hour is an install that was interrupted and
# resumed later (the pause is no install time): it is dropped, not recorded.
define record_install_seconds
	if [ -f $(VENV)/.install-started ]; then \
	  echo "$$(date +%s.%N) $$(cat $(VENV)/.install-started)" | \
	    awk '$$1 - $$2 <= 3600 {printf "%.1f\n", $$1 - $$2}' > $(VENV)/.install-seconds; \
	  [ -s $(VENV)/.install-seconds ] || rm -f $(VENV)/.install-seconds; \
	  rm -f $(VENV)/.install-started; fi
endef

$(PY):
	start=$$(date +%s.%N); $(PYTHON) -m venv $(VENV) && echo $$start > $(VENV)/.install-started
	$(PY) -m pip install --quiet --upgrade pip

$(STAMP): $(PY) pyproject.toml
	$(PY) -m pip install --quiet -e .
	$(record_install_seconds)
	touch $@

# The optional extras are installed too: the suite tests python-control, xarray/zarr, Dask.
$(TSTAMP): $(PY) pyproject.toml
	$(PY) -m pip install --quiet -e ".[test,docs,control,dask]"
	$(record_install_seconds)
	touch $@ $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/symrotor demo --out out

# Full suite (CI). pytest exit code 5 ("no tests collected") is a failure here.
test: $(TSTAMP)
	$(PY) -m pytest -q

test-fast: $(TSTAMP)
	$(PY) -m pytest -q -m "not slow"

lint: $(TSTAMP)
	$(VENV)/bin/ruff check .

# API reference and pages -> build/docs-html (notebooks with the outputs the test suite
# saved in build/notebooks; run `make test` first to have them).
docs: $(TSTAMP)
	$(PY) -m sphinx -b html -W --keep-going -q docs build/docs-html

bench: $(STAMP)
	for b in benchmarks/*.py; do $(PY) $$b || exit 1; done

clean:
	rm -rf $(VENV) out .pytest_cache build *.egg-info
