# One entry point for set-up, tests, benchmarks and fuzzing. Every target
# installs what it needs itself (idempotent, quick when already there).
SHELL := /bin/bash
.DEFAULT_GOAL := help
CARGO ?= cargo
FUZZ_SECONDS ?= 60
NO_STD_TARGET := thumbv7em-none-eabi

# libtorch for the trainer: tch 0.27 wants exactly torch 2.15.0, from PyPI
# into a project-local virtualenv. Without a CUDA GPU only the torch wheel
# and the two CUDA runtime libraries libtorch_cpu links against are
# installed (1.3 GB; the wheel's CUDA dependencies add 4.6 GB that only a
# GPU uses); `nvidia-smi` answering, or `make torch-full`, installs them all.
# torch-sys finds the libraries through LIBTORCH (a folder of links into the
# wheel, with the build-version file its version check reads) and the
# trainer's build.rs bakes that folder into the rpath.
TORCH_VERSION := 2.15.0
CUDA_RUNTIME_VERSION := 13.2.86
VENV := $(CURDIR)/.venv
export VIRTUAL_ENV := $(VENV)
export PATH := $(VENV)/bin:$(PATH)
export LIBTORCH := $(VENV)/libtorch
unexport LIBTORCH_USE_PYTORCH
PIP := $(VENV)/bin/pip install -q --disable-pip-version-check --no-cache-dir
TORCH_STAMP := $(LIBTORCH)/build-version
TORCH_FULL_STAMP := $(VENV)/.torch-$(TORCH_VERSION)
# Ray Tune for `trainer sweep`, into the same virtualenv.
RAY_VERSION := 2.61.0
RAY_STAMP := $(VENV)/.ray-$(RAY_VERSION)

.PHONY: help setup venv torch torch-full ray fonts torcs test check-no-std lint fuzz bench demo

help:
	@echo "make demo    train OPGD, export, drive 2 laps with the bot against sim serve"
	@echo "make test    every test: cargo test, no_std proof, clippy, 15 s fuzz per target"
	@echo "make bench   criterion benchmarks of the per-tick path"
	@echo "make torcs   build the SCR robot for real TORCS (then: torcs/race --track g-track-1)"
	@echo "make fuzz    each fuzz target for $(FUZZ_SECONDS) s"

torch: $(TORCH_STAMP)
torch-full: $(TORCH_FULL_STAMP)

venv:
	@command -v python3 >/dev/null || { apt-get update -qq && apt-get install -y -qq python3 python3-venv; }
	@test -x $(VENV)/bin/python || python3 -m venv $(VENV) || \
	  { apt-get update -qq && apt-get install -y -qq python3-venv && python3 -m venv $(VENV); }

$(TORCH_STAMP): | venv
	@if nvidia-smi -L >/dev/null 2>&1; then $(MAKE) --no-print-directory torch-full; else \
	  echo "pip: torch $(TORCH_VERSION), CPU libraries only (no CUDA GPU here)"; \
	  $(PIP) --no-deps torch==$(TORCH_VERSION) nvidia-cuda-runtime==$(CUDA_RUNTIME_VERSION) \
	    nvidia-cuda-cupti==$(CUDA_RUNTIME_VERSION); fi
	@wheel=$$($(VENV)/bin/python -c 'import importlib.util as u; print(u.find_spec("torch").submodule_search_locations[0])') && \
	  mkdir -p $(LIBTORCH) && ln -sfn $$wheel/include $(LIBTORCH)/include && ln -sfn $$wheel/lib $(LIBTORCH)/lib
	echo $(TORCH_VERSION) > $@

# The whole wheel, importable from Python: a GPU, and `make bench`'s PyTorch
# reference.
$(TORCH_FULL_STAMP): | venv
	$(PIP) torch==$(TORCH_VERSION)
	touch $@

ray: $(RAY_STAMP)

$(RAY_STAMP): | venv
	$(PIP) "ray[tune]==$(RAY_VERSION)"
	touch $@

# Toolchain pieces: the bare-metal target (the no_std proof), clippy, a C++
# compiler for libFuzzer, cargo-fuzz, and torch for the trainer (after Ray:
# pip's check of Ray's install would list the CUDA packages a CPU-only torch
# leaves out).
setup: ray torch
	@command -v cargo >/dev/null || { echo "cargo not found: install Rust with rustup first" >&2; exit 1; }
	@rustup target list --installed | grep -qx $(NO_STD_TARGET) || rustup target add $(NO_STD_TARGET)
	@$(CARGO) clippy --version >/dev/null 2>&1 || rustup component add clippy
	@command -v c++ >/dev/null || { apt-get update -qq && apt-get install -y -qq g++; }
	@command -v zcat >/dev/null || { apt-get update -qq && apt-get install -y -qq gzip; }
	@# QEMU's Cortex-M4 board for the firmware test.
	@command -v qemu-system-arm >/dev/null || \
	  { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends qemu-system-arm; }
	@# Real TORCS tracks for the simulator's fidelity tests (Debian's torcs-data).
	@test -f /usr/share/games/torcs/tracks/road/g-track-1/g-track-1.xml || [ -n "$${TORCS_DATA:-}" ] || \
	  { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends torcs-data; }
	@command -v cargo-fuzz >/dev/null || $(CARGO) install cargo-fuzz --locked
	@$(MAKE) --no-print-directory fonts

# A TrueType font for the trainer's plot labels (read at run time).
fonts:
	@test -f /usr/share/fonts/truetype/dejavu/DejaVuSans.ttf || [ -n "$${OPGD_PLOT_FONT:-}" ] || \
	  { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends fonts-dejavu-core; }

# Real TORCS 1.3.7 (Debian) with the project's SCR robot in a private
# library folder under .cache/torcs (torcs/build.sh; nothing under /usr changes).
torcs:
	torcs/build.sh

# OPGD_REQUIRE_*: the real-TORCS, QEMU and Ray tests fail instead of skipping.
test: setup torcs
	$(CARGO) build -q -p bot
	OPGD_REQUIRE_TORCS=1 OPGD_REQUIRE_QEMU=1 OPGD_REQUIRE_RAY=1 $(CARGO) test --workspace
	$(MAKE) --no-print-directory check-no-std lint
	scripts/fuzz.sh 15

# The runtime really is no_std: it builds for a bare-metal target with each
# backend, and no crate in its dependency tree has its `std` feature on.
check-no-std:
	$(CARGO) build -q -p runtime --target $(NO_STD_TARGET)
	$(CARGO) build -q -p runtime --target $(NO_STD_TARGET) --no-default-features --features nalgebra
	@if $(CARGO) tree -p runtime --features nalgebra -e features | grep -F '"std"'; then \
	  echo "runtime's tree has a std feature on" >&2; exit 1; fi
	@# A firmware binary with the default features and no global allocator.
	cd firmware && $(CARGO) build -q --release
	@if command -v size >/dev/null; then cd firmware && size target/$(NO_STD_TARGET)/release/firmware; fi
	@echo "runtime: no_std on $(NO_STD_TARGET), no std feature in its tree, links into firmware without an allocator"

lint:
	$(CARGO) clippy --workspace --all-targets -q -- -D warnings
	cd fuzz && $(CARGO) clippy -q -- -D warnings
	cd firmware && $(CARGO) clippy -q -- -D warnings

fuzz: setup
	scripts/fuzz.sh $(FUZZ_SECONDS)

bench: setup torch-full
	$(CARGO) bench -p tests --bench tick
	$(CARGO) bench -p sim --bench step
	$(CARGO) bench -p tests --bench udp
	$(CARGO) bench -p trainer --bench updates

# Train a small OPGD policy, export it, drive 2 laps with it over SCR UDP.
demo: torch fonts
	@command -v cargo >/dev/null || { echo "cargo not found: install Rust with rustup first" >&2; exit 1; }
	scripts/demo.sh
