# The README's commands: `make demo`, `make test` (and `make bench`, `make lint`).
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
VPY := $(VENV)/bin/python
STAMP := $(VENV)/.deps-stamp
export VIRTUAL_ENV := $(abspath $(VENV))
export PATH := $(abspath $(VENV))/bin:$(PATH)

.PHONY: demo test test-rust test-python build wheel pgo bench lint clean

$(VPY):
	$(PYTHON) -m venv $(VENV)
	$(VPY) -m pip install -q --upgrade pip

$(STAMP): pyproject.toml requirements-dev.txt | $(VPY)
	$(VPY) -m pip install -q -r requirements-dev.txt
	touch $(STAMP)

build: $(STAMP)
	$(VENV)/bin/maturin develop --release -q

# A wheel for the stable ABI of CPython >= 3.9 (abi3) in dist/, which installs with pip on any
# x86_64 Linux of glibc 2.17 or later, no Rust toolchain needed: zig (the ziglang package of
# requirements-dev.txt) links it against glibc 2.17, hence the manylinux2014 tag.
wheel: $(STAMP)
	rm -f dist/qcsmooth-*.whl
	$(VENV)/bin/maturin build --release --strip --zig --compatibility manylinux2014 -o dist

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
	rm -rf target $(VENV) out dist
