# tacl: the two commands of the README, and the pieces they are made of.
#
#   make demo   main job on its embedded default (writes out/demo/report.md)
#   make test   formatting, lints and every test
#   make build  release program at target/release/tacl

CARGO ?= cargo
BIN   := target/release/tacl

.PHONY: setup build demo test lint clean

# Everything the build needs that cargo does not fetch by itself, from PyPI
# into a virtual environment in .venv/ and links in .deps/: MuJoCo's C library
# and libtorch (slim CPU install; TACL_TORCH_FULL=1 make setup for CUDA).
setup:
	@command -v $(CARGO) >/dev/null || { echo "error: cargo not found (install Rust 1.95)"; exit 1; }
	@scripts/setup-mujoco.sh
	@scripts/setup-libtorch.sh
	@scripts/setup-render.sh

build: setup
	$(CARGO) build --release --locked -p tacl-cli

demo: build
	$(BIN) demo --out out/demo

lint: setup
	$(CARGO) fmt --all -- --check
	$(CARGO) clippy --workspace --all-targets --locked -- -D warnings
	python3 scripts/module-cycles.py .

test: lint
	$(CARGO) test --workspace --locked

clean:
	$(CARGO) clean
	rm -rf out
