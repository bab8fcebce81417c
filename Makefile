# snakelab: the two commands (`make reproduce`, `make test`) and friends.
# Every target uses the virtual environment .venv, built from environment.txt on
# first use and re-installed whenever environment.txt or pyproject.toml change.

PYTHON ?= $(shell command -v python3.11 2>/dev/null || command -v python3)
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

# Two cores on CI: keep BLAS/OpenMP from oversubscribing (K-means is badly hit).
export OMP_NUM_THREADS      ?= 1
export OPENBLAS_NUM_THREADS ?= 1
export MKL_NUM_THREADS      ?= 1
export PYDEVD_DISABLE_FILE_VALIDATION := 1
# Notebooks select their backend with %matplotlib inline; an inherited Agg would hide figures.
unexport MPLBACKEND

.PHONY: venv test lint unit nbval lab notebooks reproduce reproduce-quick wheel-check clean-venv browser-check

venv: $(STAMP)

$(STAMP): environment.txt pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -r environment.txt
	$(BIN)/python -m ipykernel install --sys-prefix --name python3 >/dev/null
	@touch $(STAMP)

## make reproduce: the paper-scale benchmark, every study, the table "paper vs snakelab", results/
## (JOBS=N local worker processes, default 2; SCHEDULER=tcp://host:8786 runs the units on a dask cluster)
REPRODUCE_ARGS = $(if $(JOBS),--jobs $(JOBS)) $(if $(SCHEDULER),--scheduler $(SCHEDULER))
reproduce: venv
	$(BIN)/python -m snakelab reproduce $(REPRODUCE_ARGS)

## make reproduce-quick: the same code on a small benchmark (a smoke run)
reproduce-quick: venv
	$(BIN)/python -m snakelab reproduce --quick $(REPRODUCE_ARGS)

## make test: lint, then pytest over tests/ (unit + property) and notebooks/ (nbval) in one run, on
## TEST_JOBS worker processes (default 2, the CI machine's cores; TEST_JOBS=0 runs in this process).
## --dist loadscope keeps a notebook's cells (and a test module's tests) on one worker, in order.
TEST_JOBS ?= 2
test: venv lint
	$(BIN)/python -m pytest -n $(TEST_JOBS) --dist loadscope

lint: venv
	$(BIN)/ruff check .

unit: venv
	$(BIN)/python -m pytest tests

nbval: venv
	$(BIN)/python -m pytest notebooks

## make wheel-check: build the wheel, install it into a fresh venv (which sees the pinned
## dependencies of .venv, so nothing is downloaded), import every module of the source tree from
## it and run the CLI's --help. setuptools' build/ and egg-info folders are removed first (a stale
## SOURCES.txt or build/lib would put modules into the wheel that discovery misses).
WHEEL_DIR := $(VENV)/wheel-check
wheel-check: venv
	rm -rf $(WHEEL_DIR) build snakelab.egg-info
	$(BIN)/python -m pip wheel --quiet --no-deps --no-build-isolation --wheel-dir $(WHEEL_DIR)/dist .
	rm -rf build
	$(BIN)/python -m venv --without-pip $(WHEEL_DIR)/venv
	$(BIN)/python -c "import sysconfig; print(sysconfig.get_paths()['purelib'])" > \
	    "$$($(WHEEL_DIR)/venv/bin/python -c "import sysconfig; print(sysconfig.get_paths()['purelib'])")/pinned-deps.pth"
	$(BIN)/python -m pip --python $(WHEEL_DIR)/venv/bin/python install --quiet --no-deps --no-index \
	    $(WHEEL_DIR)/dist/snakelab-*.whl
	$(BIN)/python -m pip --python $(WHEEL_DIR)/venv/bin/python check
	cd $(WHEEL_DIR) && venv/bin/python -I $(CURDIR)/.ci/check_wheel.py $(CURDIR)/snakelab

## make lab: JupyterLab on notebooks/ (also when run as root)
lab: venv
	$(BIN)/jupyter lab --notebook-dir=notebooks --allow-root --no-browser

## make notebooks: re-execute every notebook in place so the committed outputs are fresh, then strip
## the saved state of widgets no output shows (finished progress bars); chapters that show the
## full-scale studies (00, 06, 07) read results/ from `make reproduce` when it is there
notebooks: venv
	$(BIN)/jupyter nbconvert --to notebook --execute --inplace \
	    --ExecutePreprocessor.timeout=1200 notebooks/[0-9]*.ipynb
	cd notebooks && $(CURDIR)/$(BIN)/python -m workbook.notebook_hygiene [0-9]*.ipynb

## make browser-check: a chapter run in JupyterLab in Debian's Chromium (Playwright), one slider moved,
## screenshots before and after in results/browser-check/. Installs chromium (apt-get) and playwright
## (pip, into .venv) first; not part of CI. BROWSER_CHAPTER=01-kinematics for another chapter.
BROWSER_CHAPTER ?= 04-descriptors
PLAYWRIGHT := playwright==1.65.2
browser-check: venv
	@test -x /usr/bin/chromium || (apt-get update && apt-get install -y chromium)
	$(BIN)/python -m pip install --quiet $(PLAYWRIGHT)
	$(BIN)/python .ci/browser_check.py --chapter $(BROWSER_CHAPTER)

clean-venv:
	rm -rf $(VENV)
