# The README's commands: `make demo`, `make test` (and `make bench`, `make lint`).
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
VPY := $(VENV)/bin/python
STAMP := $(VENV)/.deps-stamp
export VIRTUAL_ENV := $(abspath $(VENV))
export PATH := $(abspath $(VENV))/bin:$(PATH)

.PHONY: demo test test-rust test-python build pgo bench lint clean

$(VPY):
	$(PYTHON) -m venv $(VENV)
	$(VPY) -m pip install -q --upgrade pip

$(STAMP): pyproject.toml requirements-dev.txt | $(VPY)
	$(VPY) -m pip install -q -r requirements-dev.txt
	touch $(STAMP)

build: $(STAMP)
	$(VENV)/bin/maturin develop --release -q

# The package built with profile-guided optimisation (bench/pgo.py package: needs the
# llvm-profdata of rustc's LLVM version, e.g. `apt-get install llvm-22`), in target folders of
# its own, so that the plain build's cache stays valid.
pgo: $(STAMP)
	$(VPY) bench/pgo.py package

demo: build
	$(VENV)/bin/qcsmooth demo --out out/demo

test-rust:
	cargo test -p qcsmooth-core --profile test-release

test-python: build
	$(VPY) -m pytest -q

test: test-rust test-python

bench: build
	$(VPY) bench/run.py

lint:
	cargo clippy --workspace --all-targets -- -D warnings
	cargo fmt --all --check

clean:
	rm -rf target $(VENV) out
