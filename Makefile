# bounce front door. `make run` and `make test` work as root on a fresh Debian 12 machine.
#   make deps    install missing Debian packages (as root; does nothing when all are there)
#   make build   configure + build (Release) into build/
#   make run     deps + build + render the default scene to out/default.exr and out/default.png
#   make test    deps + build + the whole test suite (ctest)
#   make bench   deps + build + the benchmark harness (results in out/bench/)
#   make install deps + build + cmake --install into PREFIX (default /usr/local): bin/bounce, bin/bounce_bench,
#                share/doc/bounce (docs, licences), share/bounce/scenes
#   make fuzz    clang + libFuzzer build in build-fuzz/, each fuzz target run FUZZ_SECONDS (tests/fuzz/README.md)
# CI=1 (set by .ci/run): warnings are errors, AddressSanitizer + UBSan, separate build folder; make test then also
#   runs every fuzz target for CI_FUZZ_SECONDS (default 45) after the suite.

PACKAGES := cmake ninja-build pkg-config gcc g++ libvulkan-dev mesa-vulkan-drivers vulkan-validationlayers \
            glslang-tools libglfw3-dev libtinygltf-dev libopenexr-dev libstb-dev zlib1g-dev xvfb xauth git python3 parallel

ifeq ($(CI),1)
BUILD ?= build-ci
CMAKE_FLAGS := -DCMAKE_BUILD_TYPE=RelWithDebInfo -DBOUNCE_WERROR=ON -DBOUNCE_SANITIZE=address,undefined
else
BUILD ?= build
CMAKE_FLAGS := -DCMAKE_BUILD_TYPE=Release
endif
JOBS ?= $(shell nproc)
FUZZ_PACKAGES := clang libclang-rt-14-dev
FUZZ_BUILD ?= build-fuzz
FUZZ_SECONDS ?= 30
CI_FUZZ_SECONDS ?= 45
BOUNCE := $(BUILD)/bounce

PREFIX ?= /usr/local

.PHONY: deps fuzz-deps build run test bench install fuzz clean

deps: PKGS = $(PACKAGES)
fuzz-deps: PKGS = $(PACKAGES) $(FUZZ_PACKAGES)
deps fuzz-deps:
	@missing=""; for p in $(PKGS); do \
	  dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q "install ok installed" || missing="$$missing $$p"; \
	done; \
	if [ -n "$$missing" ]; then \
	  if [ "$$(id -u)" != 0 ]; then echo "make deps: missing packages:$$missing (run as root)"; exit 1; fi; \
	  echo "make deps: installing$$missing"; \
	  export DEBIAN_FRONTEND=noninteractive; \
	  apt-get install -y --no-install-recommends $$missing || \
	    { apt-get update && apt-get install -y --no-install-recommends $$missing; }; \
	fi

$(BUILD)/build.ninja:
	cmake -S . -B $(BUILD) -G Ninja $(CMAKE_FLAGS)

build: deps $(BUILD)/build.ninja
	cmake --build $(BUILD) -j $(JOBS)

run: build
	@mkdir -p out
	$(BOUNCE) render --force --out out/default.exr
	@echo "wrote out/default.exr and out/default.png"

test: build
	cd $(BUILD) && ctest --output-on-failure -j $(JOBS) $(CTEST_ARGS)
ifeq ($(CI),1)
	$(MAKE) fuzz FUZZ_SECONDS=$(CI_FUZZ_SECONDS)
endif

bench: build
	@mkdir -p out/bench
	$(BUILD)/bounce_bench --out out/bench $(BENCH_ARGS)

install: build
	cmake --install $(BUILD) --prefix $(PREFIX)

fuzz: fuzz-deps
	@[ -f $(FUZZ_BUILD)/build.ninja ] || CC=clang CXX=clang++ cmake -S . -B $(FUZZ_BUILD) -G Ninja \
	  -DCMAKE_BUILD_TYPE=RelWithDebInfo -DBOUNCE_FUZZ=ON -DBOUNCE_VIEWER=OFF
	cmake --build $(FUZZ_BUILD) -j $(JOBS) --target fuzz_targets
	bash tests/fuzz/run.sh $(FUZZ_BUILD) $(FUZZ_SECONDS) $(FUZZ_TARGETS)

clean:
	rm -rf build build-ci $(FUZZ_BUILD)
