# horde: the two front-door commands.
#   make run   - the crowd benchmark of the built-in default scene: out/bench.json,
#                out/frame.png (the last frame) and out/sweep.png (cost against instances)
#   make test  - every test, on lavapipe, with validation layers on
#   make fuzz  - the importer and scene-parser fuzzer for FUZZ_SECONDS (default 60) each
CARGO ?= cargo

.PHONY: run test setup build fmt clippy fuzz

setup:
	@bash tools/setup-vulkan.sh

build: setup
	$(CARGO) build --release

run: build
	mkdir -p out
	./target/release/horde bench --json out/bench.json --png out/frame.png \
		--sweep 1000,2000,5000,10000,20000 --plot out/sweep.png

test: setup
	$(CARGO) test --release -- --test-threads=2

fmt:
	$(CARGO) fmt --all

clippy:
	$(CARGO) clippy --all-targets

FUZZ_SECONDS ?= 60
fuzz:
	HORDE_FUZZ_SECONDS=$(FUZZ_SECONDS) HORDE_FUZZ_SAVE=$(CURDIR)/out/fuzz $(CARGO) test --release --test fuzz -- --nocapture --test-threads=1
