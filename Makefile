# Two commands on a fresh machine (Python 3.10-3.13, no ROS needed):
#   make demo   -> builds .venv with pinned versions, runs the Fig. 6 scenario through the ROS nodes
#   make test   -> the whole test suite
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-$(shell cat requirements.txt setup.py | cksum | cut -d' ' -f1)
# Localhost-only discovery: a run never talks to, or is driven by, other ROS graphs on the network.
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST

.PHONY: setup demo test figures bench clean

setup: $(STAMP)

$(STAMP):
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -r requirements.txt
	$(PY) -m pip install --quiet --disable-pip-version-check --no-deps -e .
	rm -f $(VENV)/.installed-*
	touch $@

demo: setup
	$(VENV)/bin/run_scenario --force config/fig6_lines.yaml

# All three paper scenarios; figures and metrics are copied into docs/ for the README.
figures: setup
	for s in fig6_lines fig7_potential fig8_mismatch; do \
	  $(VENV)/bin/run_scenario --force config/$$s.yaml || exit 1; \
	  mkdir -p docs/$$s && cp runs/$$s/*.png runs/$$s/metrics.json docs/$$s/; \
	done

bench: setup
	$(PY) -m passive_compensation_ros.bench

test: setup
	$(PY) -m pytest -q test

clean:
	rm -rf $(VENV) runs build install log *.egg-info
