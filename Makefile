# The commands at the top of README.md. Each creates the environment when it is missing.
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test lint install bench clean-venv

$(STAMP): pyproject.toml constraints.txt
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -c constraints.txt -e '.[dev]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/pcfi reconstruct examples --out demo_out --format ply,glb
	$(BIN)/pcfi compare demo_out/chair.ply examples/gt/chair.ply
	@echo ""
	@echo "made: demo_out/<photo>.ply and .glb (coloured clouds), .partial.ply (the visible surface), .depth.png and"
	@echo "      .depth_full.png (depth of the crop / aligned with the photo), .preview.png and .json, for each photo in examples/"
	@echo "open first: demo_out/chair.preview.png (the input crop and the cloud from three sides), then demo_out/chair.glb"
	@echo "      in any glTF viewer; for the pcfi command: source $(VENV)/bin/activate (or make install)"

test: $(STAMP)
	$(BIN)/python -m pytest

# ruff: pyflakes, pycodestyle and import order, configured in pyproject.toml ([tool.ruff]); .ci/run lints before it tests
lint: $(STAMP)
	$(BIN)/ruff check pc_from_image tests bench experiments

install: $(STAMP)
	mkdir -p $(HOME)/.local/bin
	ln -sf $(abspath $(BIN))/pcfi $(HOME)/.local/bin/pcfi
	@echo "install: $(HOME)/.local/bin/pcfi -> $(abspath $(BIN))/pcfi (if pcfi is still not found: add $(HOME)/.local/bin to PATH)"

bench: $(STAMP)
	$(BIN)/python -m pip install -q -c constraints.txt -e '.[bench]'
	$(BIN)/python -m bench

clean-venv:
	rm -rf $(VENV)
