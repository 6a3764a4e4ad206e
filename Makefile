# Two commands on a fresh machine with Python 3.11, pip and make:
#   make demo   runs the main job on the default scenario: fetch an orange and bring it back
#   make test   runs lint, types and the whole test suite
# Both first run `make venv`, which is idempotent.

PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
# Debian packages the tests need, installed with apt-get when missing (speech test audio;
# the web view's browser test).
SYSTEM_PACKAGES ?= espeak-ng chromium
DEMO_OUT ?= runs/demo

.PHONY: venv demo test lint typecheck pytest bench clean system-packages

venv: $(STAMP)

$(STAMP): pyproject.toml
	@$(MAKE) --no-print-directory system-packages
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	# torch first, pinned: its CPU build lies on this machine's disk; a bare `torch`
	# requirement would pull a multi-GB CUDA build.
	$(BIN)/pip install --disable-pip-version-check -q "torch==2.13.0"
	$(BIN)/pip install --disable-pip-version-check -q -e ".[dev]"
	touch $(STAMP)

system-packages:
	@missing=""; for p in $(SYSTEM_PACKAGES); do \
		dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	if [ -n "$$missing" ]; then \
		echo "installing system packages:$$missing"; \
		SUDO=$$( [ "$$(id -u)" = 0 ] || echo sudo ); \
		$$SUDO apt-get update -q && $$SUDO apt-get install -y -q $$missing; fi

demo: venv
	$(BIN)/imagine fetch "get me a fresh ripe orange from the kitchen" --deliver --snapshots final --out $(DEMO_OUT) --force
	@echo "run folder: $(DEMO_OUT)/"

lint: venv
	$(BIN)/ruff check executive behaviours perception navigation sim_world tests benchmarks

typecheck: venv
	$(BIN)/mypy

pytest: venv
	$(BIN)/python -m pytest -q

test: lint typecheck pytest

bench: venv
	$(BIN)/python benchmarks/sim_world.py

clean:
	rm -rf $(VENV) runs .pytest_cache .mypy_cache .ruff_cache
