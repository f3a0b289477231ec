# horde: the two front-door commands.
#   make run   - the crowd benchmark of the built-in default scene: out/bench.json,
#                out/frame.png (the last frame) and out/sweep.png (cost against instances)
#   make test  - every test, on lavapipe, with validation layers on
#   make fuzz  - the importer and scene-parser fuzzer for FUZZ_SECONDS (default 60) each
#   make fuzz-afl - coverage-guided (AFL++ via cargo-afl) on the importer for AFL_SECONDS
CARGO ?= cargo

.PHONY: run test setup build fmt clippy fuzz fuzz-afl

setup:
	@bash tools/setup-vulkan.sh

build: setup
	$(CARGO) build --release

run: build
	mkdir -p out
	./target/release/horde bench --json out/bench.json --png out/frame.png \
		--sweep 1000,2000,5000,10000,20000,50000,100000 --plot out/sweep.png

test: setup
	$(CARGO) test --release -- --test-threads=2

fmt:
	$(CARGO) fmt --all

clippy:
	$(CARGO) clippy --all-targets

FUZZ_SECONDS ?= 60
fuzz:
	HORDE_FUZZ_SECONDS=$(FUZZ_SECONDS) HORDE_FUZZ_SAVE=$(CURDIR)/out/fuzz $(CARGO) test --release --test fuzz -- --nocapture --test-threads=1

# Coverage-guided: AFL++ through cargo-afl (installed on first use from crates.io), seeded
# with the small shared GLBs and the shipped scenes. Crashes land in out/afl/*/default/crashes/.
AFL_SECONDS ?= 60
fuzz-afl:
	command -v cargo-afl >/dev/null || $(CARGO) install cargo-afl
	cd fuzz && $(CARGO) afl build --release
	mkdir -p out/afl/gltf-in
	cp ../shared/assets/gltf/RiggedSimple/RiggedSimple.glb ../shared/assets/gltf/AnimatedMorphCube/AnimatedMorphCube.glb ../shared/assets/gltf/SimpleSkin/SimpleSkin.gltf out/afl/gltf-in/
	AFL_SKIP_CPUFREQ=1 AFL_I_DONT_CARE_ABOUT_MISSING_CRASHES=1 AFL_NO_UI=1 \
		$(CARGO) afl fuzz -V $(AFL_SECONDS) -i out/afl/gltf-in -o out/afl/gltf fuzz/target/release/gltf
	mkdir -p out/afl/scene-in && cp scenes/*.toml out/afl/scene-in/
	AFL_SKIP_CPUFREQ=1 AFL_I_DONT_CARE_ABOUT_MISSING_CRASHES=1 AFL_NO_UI=1 \
		$(CARGO) afl fuzz -V $(AFL_SECONDS) -i out/afl/scene-in -o out/afl/scene fuzz/target/release/scene
	@for t in gltf scene; do echo "$$t:"; grep -E 'execs_done|saved_crashes|saved_hangs|corpus_count' out/afl/$$t/default/fuzzer_stats; done
