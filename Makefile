# One task runner. `make run`: set up + main job; `make test`: set up + tests.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: run test setup lint bench clean

# pip is silent while it upgrades itself and while it unpacks and installs (~20 s): .ci/heartbeat.py
# passes its output through and adds a line after every 5 s of silence
BEAT   := $(PY) .ci/heartbeat.py --every 5 --label "pip still working" --

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(BEAT) $(PY) -m pip install --quiet --upgrade pip

$(STAMP): $(PY) pyproject.toml
	@echo "installing the toolkit and its dependencies into $(VENV) (about 45 s the first time; pip names each package)"
	$(BEAT) $(PY) -m pip install --progress-bar off -e ".[test]"
	touch $(STAMP)

setup: $(STAMP)

run: $(STAMP)
	SCORBOT_COMPILE_NOTICE=1 $(PY) analyses/main.py

test: $(STAMP)
	bash .ci/ensure_browser.sh
	$(PY) -m pytest -rs -n 2 --dist loadfile

lint: $(STAMP)
	$(VENV)/bin/ruff check toolkit analyses tests
	$(VENV)/bin/ruff format --check toolkit analyses tests

bench: $(STAMP)
	$(PY) analyses/bench_model.py
	$(PY) analyses/bench_simulate.py
	$(PY) analyses/bench_coupling.py
	$(PY) analyses/bench_replay.py
	$(PY) analyses/bench_study.py
	$(PY) analyses/bench_study.py --study
	$(PY) analyses/bench_study.py --first-dask
	$(PY) analyses/bench_dask.py
	$(PY) analyses/bench_chain_engine.py

clean:
	rm -rf results
