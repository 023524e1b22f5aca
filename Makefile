# tacl: the two commands of the README, and the pieces they are made of.
#
#   make demo   main job on its embedded default (writes out/demo/report.md)
#   make test   formatting, lints and every test (Rust, then Python)
#   make build  release program at target/release/tacl
#   make build-mpi  the same with MPI ranks (`mpirun -np R tacl train`)

CARGO ?= cargo
BIN   := target/release/tacl

.PHONY: setup setup-mpi build build-mpi demo test python-test lint clean

# Everything the build needs that cargo does not fetch by itself, from PyPI
# into a virtual environment in .venv/ and links in .deps/: MuJoCo's C library
# and libtorch (slim CPU install; TACL_TORCH_FULL=1 make setup for CUDA).
setup:
	@command -v $(CARGO) >/dev/null || { echo "error: cargo not found (install Rust 1.95)"; exit 1; }
	@scripts/setup-mujoco.sh
	@scripts/setup-libtorch.sh
	@scripts/setup-render.sh

# OpenMPI and libclang from Debian's packages, for the `mpi` feature only.
setup-mpi: setup
	@scripts/setup-mpi.sh

build: setup
	$(CARGO) build --release --locked -p tacl-cli

build-mpi: setup-mpi
	$(CARGO) build --release --locked -p tacl-cli --features mpi

demo: build
	$(BIN) demo --out out/demo

# Lints and tests build once, with the `mpi` feature (its tests run two
# ranks on this machine), when OpenMPI can be installed; without root they
# run without it and say so.
MPI_FEATURE = $$(scripts/setup-mpi.sh >&2 && echo --features tacl-cli/mpi || echo "warning: without OpenMPI: the MPI tests do not run" >&2)

lint: setup
	$(CARGO) fmt --all -- --check
	$(CARGO) clippy --workspace --all-targets --locked $(MPI_FEATURE) -- -D warnings
	python3 scripts/module-cycles.py .
	python3 scripts/long-functions.py

test: lint
	$(CARGO) test --workspace --locked $(MPI_FEATURE)
	scripts/python-test.sh

# The Python package's tests alone (docs/python.md).
python-test: setup
	scripts/python-test.sh

clean:
	$(CARGO) clean
	rm -rf out
