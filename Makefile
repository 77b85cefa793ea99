# tmo's one gate and its helpers. Every target uses .venv/bin/... explicitly, so nothing needs activating.
#
#   make install   create .venv (if missing), install the Python tools, build the extension (release)
#   make lint      cargo fmt --check, clippy -D warnings, ruff check, ruff format --check, mypy, stubtest
#   make test      cargo test --workspace, pytest -q
#   make check     lint + test + maps-check: the gate (.ci/run calls it)
#   make bench     criterion benches of tmo-core and the Python evaluate_batch benchmark
#   make demo      evaluate a random valid mapping on the bundled small floor and print its throughput
#   make maps      regenerate maps/ from the generator
#   make fmt       apply cargo fmt and ruff format

PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python

# Python packages the build, lint and tests need, pinned so that lint results do not drift with new releases.
PY_PACKAGES := maturin==1.16.0 numpy==2.4.6 click==8.5.1 pytest==9.2.0 hypothesis==6.173.2 ruff==0.17.7 \
	mypy==2.4.1

# Build pyo3 against the venv's interpreter for cargo and maturin alike (otherwise they invalidate each other's
# build cache), and let maturin find the venv without activation.
export PYO3_PYTHON := $(CURDIR)/$(PY)
export VIRTUAL_ENV := $(CURDIR)/$(VENV)

.PHONY: install lint test check maps-check bench demo maps fmt clean

$(PY):
	$(PYTHON) -m venv $(VENV)

# Re-run pip only when the package list (this Makefile) changes.
$(VENV)/.packages: Makefile | $(PY)
	$(PY) -m pip install $(PY_PACKAGES)
	touch $@

install: $(VENV)/.packages
	$(VENV)/bin/maturin develop --release

lint: install
	cargo fmt --all --check
	cargo clippy --workspace --all-targets -- -D warnings
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(PY) -m mypy
	$(PY) -m mypy.stubtest tmo._core

test: install
	cargo test --workspace
	$(PY) -m pytest -q

# maps/ must be exactly what the generator writes.
maps-check: install
	rm -rf target/maps-check
	$(VENV)/bin/tmo floors --write target/maps-check > /dev/null
	diff -r maps/ target/maps-check/ --exclude=README.md
	@echo "maps/ matches the generator"

check: lint test maps-check

bench: install
	cargo bench -p tmo-core
	$(PY) benches/bench_evaluate.py

demo: install
	$(VENV)/bin/tmo evaluate --horizon 1000

maps: install
	$(VENV)/bin/tmo floors --write maps

fmt: $(VENV)/.packages
	cargo fmt --all
	$(VENV)/bin/ruff format .

clean:
	cargo clean
	rm -rf $(VENV) .pytest_cache .ruff_cache .mypy_cache .hypothesis
