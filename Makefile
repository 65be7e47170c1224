# Two commands matter: `make bench` (the main job) and `make test`.
# The virtual environment is created and the project installed on first use;
# re-running is a no-op when pyproject.toml and requirements.lock are unchanged.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: test bench record report venv clean

venv: $(STAMP)

$(STAMP): pyproject.toml requirements.lock
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -c requirements.lock -e '.[test,ray]'
	touch $(STAMP)

test: $(STAMP)
	$(PY) -m pytest -q

bench: $(STAMP)
	$(VENV)/bin/fuzzy-foaic bench

# One Rerun recording per scenario: recordings/<scenario>.rrd (open with: rerun FILE.rrd)
record: $(STAMP)
	$(VENV)/bin/fuzzy-foaic bench --rerun recordings --out recordings/results

# The paper reproduction report: report/REPORT.md with its PNG figures
report: $(STAMP)
	$(VENV)/bin/fuzzy-foaic report --out report

clean:
	rm -rf $(VENV) results recordings report build *.egg-info
