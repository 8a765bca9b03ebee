# The two commands at the top of README.md. Both create the environment when it is missing.
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test bench clean-venv

$(STAMP): pyproject.toml constraints.txt
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -c constraints.txt -e '.[dev]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/pcfi reconstruct examples --out demo_out
	$(BIN)/pcfi compare demo_out/chair.ply examples/gt/chair.ply
	@echo "demo: clouds (.ply), depth maps (.depth.png, .depth_preview.png), previews (.preview.png) and sidecars (.json) are in demo_out/"

test: $(STAMP)
	$(BIN)/python -m pytest

bench: $(STAMP)
	$(BIN)/python -m pip install -q -c constraints.txt -e '.[bench]'
	$(BIN)/python -m bench

clean-venv:
	rm -rf $(VENV)
