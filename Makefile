# irf_gait_ros: one-command setup, test and demo. Everything installs into .venv/ at the repo root.
SHELL := /bin/bash
VENV := .venv
PY := $(VENV)/bin/python
PYTHON3 ?= python3
STAMP_DEPS := $(VENV)/.stamp-deps
STAMP_MSGS := $(VENV)/.stamp-msgs
STAMP_PKG := $(VENV)/.stamp-pkg
MSG_SOURCES := $(shell find msg_defs -type f) scripts/build_msgs.sh
# Keep test runs private: their own DDS domain, discovery on this machine only.
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST

.PHONY: setup test lint demo clean

setup: $(STAMP_PKG)

$(PY):
	@command -v cmake >/dev/null && command -v g++ >/dev/null && command -v make >/dev/null || \
	  { apt-get update -qq && apt-get install -y -qq cmake g++ make >/dev/null; }
	$(PYTHON3) -m venv $(VENV)

$(STAMP_DEPS): requirements.txt | $(PY)
	$(PY) -m pip install -q --disable-pip-version-check -r requirements.txt 2> >(grep -v "is ignored: it is neither" >&2)
	@touch $@

$(STAMP_MSGS): $(STAMP_DEPS) $(MSG_SOURCES)
	bash scripts/build_msgs.sh $(VENV)
	@touch $@

$(STAMP_PKG): $(STAMP_MSGS) setup.py setup.cfg package.xml
	$(PY) -m pip install -q --disable-pip-version-check --no-deps --no-build-isolation -e .
	@# Compile the control cycle's kernels once (irf_gait_ros/compiled.py, ~20 s), so that no node
	@# started later pays it at its start.
	$(PY) -c "import irf_gait_ros.control.leg_ik, irf_gait_ros.planning.mpc, irf_gait_ros.robot.dynamics, sim_bridge.sensors"
	@touch $@

lint: setup
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

test: lint
	ROS_DOMAIN_ID=$${ROS_DOMAIN_ID:-$$(( RANDOM % 100 + 1 ))} $(VENV)/bin/pytest -q --durations=15 test

demo: setup
	rm -rf out/demo/bag
	ROS_DOMAIN_ID=$${ROS_DOMAIN_ID:-$$(( RANDOM % 100 + 1 ))} $(VENV)/bin/irf-gait demo --mode realtime --out out/demo --bag out/demo/bag

clean:
	rm -rf $(VENV) out build *.egg-info
