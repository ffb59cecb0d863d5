# ConsistNav-BT: `make demo` and `make test` each set up .venv on first use.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-stamp

.PHONY: demo test bench screenshots clean

$(STAMP): pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	@touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/consistnav-bt demo

test: $(STAMP)
	$(PY) -m pytest

bench: $(STAMP)
	$(PY) -m benchmarks.run_all

# The viewer's screenshots in docs/img/ (docs/viewer.md): needs Debian's chromium.
screenshots: $(STAMP)
	$(PY) -m benchmarks.screenshots_viewer

clean:
	rm -rf $(VENV) build dist *.egg-info .pytest_cache .hypothesis
