# Two commands matter: `make bench` (the main job) and `make test`.
# The virtual environment is created and the project installed on first use;
# re-running is a no-op when pyproject.toml and requirements.lock are unchanged.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: test test-all bench record report report-quick view speed venv wheelhouse clean docs

# WHEELHOUSE=DIR: install from that folder of wheels (made by make wheelhouse) with no network (venv, docs)
PIP_SOURCE := $(if $(WHEELHOUSE),--no-index --find-links $(abspath $(WHEELHOUSE)))

venv: $(STAMP)

$(STAMP): pyproject.toml requirements.lock
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check $(PIP_SOURCE) -c requirements.lock -e '.[test,ray,warp]'
	$(PY) -m fuzzy_foaic.bench.warmup
	touch $(STAMP)

# The API reference from the docstrings (Sphinx, the docs extra; warnings are errors): build/docs/index.html
DOCS_STAMP := $(VENV)/.installed-docs

$(DOCS_STAMP): $(STAMP)
	$(PY) -m pip install --quiet --disable-pip-version-check $(PIP_SOURCE) -c requirements.lock -e '.[docs]'
	touch $(DOCS_STAMP)

docs: $(DOCS_STAMP)
	$(PY) -m sphinx -W --keep-going -q -b html docs/reference build/docs

# An offline install (a cluster's compute node reaches no package index): the wheels of the lock, every extra
# and the build's own requirements included, for CPython PYTHON_VERSION (default: that of $(PYTHON)) on Linux
# WHEEL_ARCH with glibc 2.17 to 2.WHEEL_GLIBC, into WHEELHOUSE (default wheelhouse/py<version>). Carry the
# folder over and run there: make venv WHEELHOUSE=DIR (README: "Offline install").
PYTHON_VERSION ?= $(shell $(PYTHON) -c 'import sys; print("%d.%d" % sys.version_info[:2])')
WHEEL_ARCH     ?= x86_64
WHEEL_GLIBC    ?= 28
WHEEL_PLATFORMS = manylinux1 manylinux2010 manylinux2014 $(foreach v,$(shell seq 5 $(WHEEL_GLIBC)),manylinux_2_$(v))

wheelhouse: WHEELHOUSE ?= wheelhouse/py$(PYTHON_VERSION)
wheelhouse:
	$(PYTHON) -m pip download --quiet --disable-pip-version-check --only-binary=:all: --implementation cp \
	  --python-version $(PYTHON_VERSION) $(foreach p,$(WHEEL_PLATFORMS),--platform $(p)_$(WHEEL_ARCH)) \
	  --dest $(WHEELHOUSE) -r requirements.lock
	@du -sh $(WHEELHOUSE)

# Two pytest workers (pytest-xdist), each test file on one of them (its module fixtures run once)
TEST_WORKERS ?= 2
TEST_ARGS    := -q -n $(TEST_WORKERS) --dist loadfile

# Warp's kernel cache (the warp extra; compiled once for the CPU device) in the git-ignored build/
# folder, unless WARP_CACHE_PATH is set already
test test-all: export WARP_CACHE_PATH ?= $(CURDIR)/build/warp-cache

test: $(STAMP)
	$(PY) -m pytest $(TEST_ARGS)

# The default run and the full-size variants marked slow (see tests/conftest.py)
test-all: $(STAMP)
	$(PY) -m pytest $(TEST_ARGS) -m "slow or not slow"

bench: $(STAMP)
	$(VENV)/bin/fuzzy-foaic bench

# One Rerun recording per scenario: recordings/<scenario>.rrd (open one with: make view FILE=recordings/<scenario>.rrd)
record: $(STAMP)
	$(VENV)/bin/fuzzy-foaic bench --rerun recordings --out recordings/results

# Open a recording in the Rerun viewer installed in the venv: make view FILE=recordings/onedof-sine.rrd
view: $(STAMP)
	@test -n "$(FILE)" || { echo "error: FILE is not set: make view FILE=recordings/<scenario>.rrd" >&2; exit 2; }
	@test -f "$(FILE)" || { echo "error: FILE=$(FILE): no such file (make record writes recordings/<scenario>.rrd)" >&2; exit 2; }
	$(VENV)/bin/rerun "$(FILE)"

# The speed scripts of benchmarks/, one summary table (figure, target, met or not); SPEED_ARGS=--check exits 1 on a miss,
# SPEED_ARGS="--skip bench_study" leaves out the longest
speed: $(STAMP)
	$(PY) benchmarks/run_all.py $(SPEED_ARGS)

# The paper reproduction report: report/REPORT.md with its PNG figures (the full size: both paper-choices
# studies at base sample 256); report-quick: the same report with the studies at base samples 32 and 16
# (README: "The reproduction report"). Both reuse the finished studies and tuning of the folder.
report: $(STAMP)
	$(VENV)/bin/fuzzy-foaic report --out report

report-quick: $(STAMP)
	$(VENV)/bin/fuzzy-foaic report --quick --out report

clean:
	rm -rf $(VENV) results recordings report build wheelhouse *.egg-info
