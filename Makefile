# social_active_perception: every target sets itself up (apt packages, .venv, catkin workspace .ws)
# through tools/setup.sh, which is idempotent. Run `make help` for the list.
SHELL := /bin/bash
.SHELLFLAGS := -eu -o pipefail -c
ROOT := $(abspath $(dir $(lastword $(MAKEFILE_LIST))))
VENV := $(ROOT)/.venv
ENV := source $(ROOT)/tools/env.sh
PYTEST_ARGS ?=

.PHONY: help setup demo test lint unit integration bench clean

help:
	@echo "make demo         set up everything, run the demo under a real roscore, print where its outputs are"
	@echo "make test         set up everything, run lint + unit tests (pytest) + rostest integration tests"
	@echo "make setup        only the set-up (apt packages, .venv, catkin workspace .ws)"
	@echo "make lint | unit | integration | bench | clean"

setup:
	@bash $(ROOT)/tools/setup.sh

demo: setup
	@$(ENV) && python $(ROOT)/scripts/run_demo $(DEMO_ARGS)

test: setup
	@$(MAKE) --no-print-directory lint unit integration

lint:
	@echo "[lint] ruff (target py38) + vermin (Python 3.8 APIs)"
	@$(VENV)/bin/ruff check --quiet $(ROOT)
	@$(VENV)/bin/vermin -q -t=3.8- --no-tips --violations --eval-annotations --no-parse-comments \
	    $(ROOT)/src $(ROOT)/scripts $(ROOT)/test $(ROOT)/benchmarks $(ROOT)/tools
	@echo "[lint] ok"

unit:
	@echo "[unit] pytest test/unit (ROS-free core)"
	@cd $(ROOT) && $(VENV)/bin/python -m pytest test/unit -q $(PYTEST_ARGS)

integration:
	@$(ENV) && bash $(ROOT)/tools/run_integration.sh

bench: setup
	@$(ENV) && for b in $(ROOT)/benchmarks/bench_*.py; do echo "== $$b"; python $$b; done

clean:
	rm -rf $(ROOT)/.ws $(ROOT)/.stamps $(ROOT)/.pytest_cache
	@echo "kept .venv (rm -rf .venv to rebuild it)"
