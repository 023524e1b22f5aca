# tacl: the two commands of the README, and the pieces they are made of.
#
#   make demo   main job on its embedded default (writes out/demo/report.md)
#   make test   formatting, lints and every test
#   make build  release program at target/release/tacl
#   make build-mpi  the same with MPI ranks (`mpirun -np R tacl train`)

CARGO ?= cargo
BIN   := target/release/tacl

.PHONY: setup setup-mpi build build-mpi demo test lint clean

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

lint: setup-mpi
	$(CARGO) fmt --all -- --check
	$(CARGO) clippy --workspace --all-targets --locked -- -D warnings
	$(CARGO) clippy -p tacl-cli --all-targets --features mpi --locked -- -D warnings
	python3 scripts/module-cycles.py .

# The MPI tests (two ranks on this machine) need the `mpi` build.
test: lint
	$(CARGO) test --workspace --locked
	$(CARGO) test -p tacl-cli --features mpi --locked --test mpi

clean:
	$(CARGO) clean
	rm -rf out
