# hsmm-study: the commands a new user needs. Everything installs into .venv from this repo.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
# One BLAS thread per process: small matrix calls get 4-35x slower with shared threads.
export OMP_NUM_THREADS ?= 1
export OPENBLAS_NUM_THREADS ?= 1
export MKL_NUM_THREADS ?= 1
export MPLBACKEND ?= Agg

.PHONY: install run test lint bench report reproduce resume clean results-exist

# Where `make reproduce` collects its runs and `make report` reads them (relative to this
# folder), and where both write the report.
RESULTS ?= outputs/reproduce
OUT ?= reports

install: $(VENV)/.installed

$(VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --upgrade pip
	$(BIN)/pip install -e '.[test]'
	touch $@

run: install
	$(BIN)/hsmm-study

test: install
	$(BIN)/pytest -q

lint: install
	$(BIN)/ruff check .

bench: install
	$(BIN)/python benchmarks/bench_models.py
	$(BIN)/python benchmarks/bench_experiments.py
	$(BIN)/python benchmarks/bench_tidy.py

# Rebuild $(OUT) from the collected runs in $(RESULTS), without refitting.
report: results-exist install
	$(BIN)/hsmm-study report $(RESULTS) --out $(OUT)

# A fresh clone has no runs yet: say what makes them instead of failing in the report.
results-exist:
	@test -d "$(RESULTS)" || { \
	  echo "make report: $(RESULTS) holds no runs yet. Run the experiments first:"; \
	  echo "  make reproduce RESULTS=$(RESULTS)   (every experiment of the report, then the report)"; \
	  echo "  or quickly on synthetic data: make install && .venv/bin/hsmm-study reproduce \
	--profile quick --results $(RESULTS)"; \
	  echo "Runs kept elsewhere: make report RESULTS=that/folder"; \
	  exit 2; }

# Rerun every experiment that feeds the report from scratch (with progress), then rebuild it.
# Without --fresh an interrupted reproduction resumes where it stopped: `make resume`.
reproduce: install
	$(BIN)/hsmm-study reproduce --fresh --results $(RESULTS) --out $(OUT)

resume: install
	$(BIN)/hsmm-study reproduce --results $(RESULTS) --out $(OUT)

clean:
	rm -rf $(VENV) outputs multirun .pytest_cache
