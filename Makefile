# Two commands on a fresh machine (Python 3.10-3.13, no ROS needed):
#   make demo   -> builds .venv with pinned versions, runs the Fig. 6 scenario through the ROS nodes
#   make test   -> the whole test suite
# For developers: make test-fast (the ROS-free core, under a minute), make lint (as ament does).
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-$(shell cat requirements.txt setup.py | cksum | cut -d' ' -f1)
# Localhost-only discovery: a run never talks to, or is driven by, other ROS graphs on the network.
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST

.PHONY: setup demo test test-fast lint docs figures compare interaction sensors studies bench clean

setup: $(STAMP)

$(STAMP):
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -r requirements.txt
	$(PY) -m pip install --quiet --disable-pip-version-check --no-deps -e .
	rm -f $(VENV)/.installed-*
	touch $@

demo: setup
	$(VENV)/bin/run_scenario --force config/fig6_lines.yaml

# Every scenario; figures and metrics are copied into docs/ for the README.
figures: setup
	for s in fig6_lines fig7_potential fig8_mismatch two_link_circle two_link_circle_friction two_link_wall panda_circle panda_wall panda_path two_link_path_live ur5_target ur5_settle panda_joint_limit two_link_circle_beta_auto; do \
	  $(VENV)/bin/run_scenario --force config/$$s.yaml || exit 1; \
	  mkdir -p docs/$$s && cp runs/$$s/*.png runs/$$s/metrics.json docs/$$s/; \
	done

# The parameter reference, from the nodes' schema files.
docs: setup
	$(PY) -m passive_compensation_ros.params.schema > docs/parameters.md
	$(PY) -m passive_compensation_ros.control.energy_record > docs/energy_fields.md

# Each paper scenario under ours (plain hold, energy mode) and PVFC at 100 Hz and 1 kHz; the tables
# and figures are copied into docs/compare/ for docs/compare.md.
compare: setup
	for s in fig6_lines fig7_potential fig8_mismatch two_link_circle; do \
	  rm -rf runs/compare/$$s && $(VENV)/bin/compare config/$$s.yaml --out runs/compare/$$s || exit 1; \
	  mkdir -p docs/compare && cp runs/compare/$$s/compare.png docs/compare/$$s.png && \
	  cp runs/compare/$$s/compare.md docs/compare/$$s.md; \
	done

# Each wall scenario under ours (plain hold, energy mode), an impedance and a velocity-tracking
# controller at 100 Hz and 1 kHz (docs/plants.md).
interaction: setup
	for s in two_link_wall panda_wall; do \
	  $(PY) -m passive_compensation_ros.studies.wall config/$$s.yaml --out runs/interaction/$$s || exit 1; \
	  mkdir -p docs/interaction && cp runs/interaction/$$s/interaction.md docs/interaction/$$s.md && \
	  cp runs/interaction/$$s/interaction.png docs/interaction/$$s.png; \
	done

# Fig. 6 under each sensor and velocity source at 100 Hz and 1 kHz (docs/sensors.md).
# The three maps of docs/studies.md (timing, gain, model error) on a local Dask cluster, ~15 min.
studies: setup
	for s in gain_circle model_error_fig8 timing_fig6; do \
	  $(VENV)/bin/study config/studies/$$s.yaml --out runs/study/$$s || exit 1; \
	  mkdir -p docs/studies/$$s && cp runs/study/$$s/study.md runs/study/$$s/*.png \
	    runs/study/$$s/results.parquet docs/studies/$$s/ || exit 1; \
	done

sensors: setup
	rm -rf runs/sensor_study && $(PY) -m passive_compensation_ros.studies.sensor_study --out runs/sensor_study
	mkdir -p docs/sensors && cp runs/sensor_study/sensor_study.png runs/sensor_study/sensor_study.md docs/sensors/

bench: setup
	$(PY) -m passive_compensation_ros.studies.bench

# The TypeScript MCAP reader the recordings are cross-checked with (its test skips without it).
JS_READER := test/js/node_modules/.package-lock.json
$(JS_READER): test/js/package-lock.json
	-command -v npm >/dev/null && npm ci --prefix test/js --no-audit --no-fund --loglevel=error \
	  --fetch-timeout=60000 --fetch-retries=1

test: setup $(JS_READER)
	$(PY) -m pytest -q test

# The ROS-free core: no DDS, no wall clock, nothing slow.
test-fast: setup
	$(PY) -m pytest -q -m "not ros and not slow" test

LINT_STAMP := $(VENV)/.lint-$(shell cksum < requirements-lint.txt | cut -d' ' -f1)
# ament_pep257's selection: every pydocstyle check but these; properties are checked like methods.
PEP257_IGNORE := D100,D101,D102,D103,D104,D105,D106,D107,D203,D212,D404
LINTED := passive_compensation_ros test launch setup.py

$(LINT_STAMP): $(STAMP)
	$(PY) -m pip install --quiet --disable-pip-version-check -r requirements-lint.txt
	rm -f $(VENV)/.lint-*
	touch $@

# flake8 with ament_flake8's plugins and configuration (setup.cfg), pydocstyle as ament_pep257 runs it.
lint: $(LINT_STAMP)
	$(PY) -m flake8 $(LINTED)
	$(PY) -m pydocstyle --ignore=$(PEP257_IGNORE) --property-decorators=_none_ $(LINTED)

clean:
	rm -rf $(VENV) runs build install log *.egg-info
