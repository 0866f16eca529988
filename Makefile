# anatomirror: the two commands that do everything on a fresh Debian machine.
#   make demo   installs missing packages, builds, tracks the built-in sequence
#   make test   installs missing packages, builds, runs every test
BUILD      ?= build
ASAN_BUILD ?= build-asan
TSAN_BUILD ?= build-tsan
JOBS       ?= $(shell nproc 2>/dev/null || echo 2)
DEMO_OUT   ?= out/demo

FUZZ_BUILD ?= build-fuzz
FUZZ_SECONDS ?= 60

.PHONY: all deps build demo test test-asan test-tsan bench fuzz clean

all: build

deps:
	@scripts/install-deps.sh

$(BUILD)/CMakeCache.txt:
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release

build: deps $(BUILD)/CMakeCache.txt
	cmake --build $(BUILD) -j $(JOBS)

demo: build
	@scripts/demo.sh $(BUILD)/anatomirror $(DEMO_OUT)

# Under a virtual X display (Xvfb) when there is none, so the window tests run too.
XVFB := $(if $(DISPLAY),,$(shell command -v xvfb-run >/dev/null 2>&1 && echo "xvfb-run -a -s '-screen 0 1280x800x24'"))

test: build
	cd $(BUILD) && $(XVFB) ctest --output-on-failure -j $(JOBS)

# The same tests under AddressSanitizer + UndefinedBehaviorSanitizer.
test-asan: deps
	cmake -S . -B $(ASAN_BUILD) -DCMAKE_BUILD_TYPE=RelWithDebInfo -DANATOMIRROR_SANITIZE=ON -DANATOMIRROR_BUILD_BENCH=OFF
	cmake --build $(ASAN_BUILD) -j $(JOBS)
	cd $(ASAN_BUILD) && ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 $(XVFB) ctest --output-on-failure -j $(JOBS)

# ThreadSanitizer on the tests that run threads: the correction's worker (OverlayPipeline:
# correct, and `run`/`view` through apps) and the virtual Kinect's writer thread (kinect).
# Mesa's own threads are not instrumented; scripts/tsan.supp names what is suppressed and why.
TSAN_LABELS ?= ^(correct|kinect)$$
TSAN_APPS   ?= RunCli|InterruptCli|ViewCli
test-tsan: deps
	cmake -S . -B $(TSAN_BUILD) -DCMAKE_BUILD_TYPE=RelWithDebInfo -DANATOMIRROR_TSAN=ON -DANATOMIRROR_BUILD_BENCH=OFF
	cmake --build $(TSAN_BUILD) -j $(JOBS) --target anatomirror correct_tests kinect_tests apps_tests
	cd $(TSAN_BUILD) && export TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1 suppressions=$(CURDIR)/scripts/tsan.supp" && \
	  $(XVFB) ctest --output-on-failure -j $(JOBS) -L '$(TSAN_LABELS)' && \
	  $(XVFB) ctest --output-on-failure -j $(JOBS) -L '^apps$$' -R '$(TSAN_APPS)'

bench: build
	$(BUILD)/bench/anatomirror_bench --benchmark_min_time=0.5

# libFuzzer on every reader: each target for FUZZ_SECONDS with its own corpus (needs clang; not
# part of `make test`, but .ci/run runs it for 60 s a target). Seeds from fuzz_seeds; undefined
# behaviour stops a run like a crash; crashing inputs land in $(FUZZ_BUILD)/artifacts/.
FUZZ_TARGETS ?= reader_fuzz recording_fuzz anatomy_fuzz ground_truth_fuzz mkv_fuzz k4abt_fuzz osc_fuzz
fuzz:
	@scripts/install-deps.sh fuzz
	CXX=clang++ cmake -S . -B $(FUZZ_BUILD) -DCMAKE_BUILD_TYPE=RelWithDebInfo -DANATOMIRROR_FUZZ=ON -DANATOMIRROR_BUILD_TESTS=OFF -DANATOMIRROR_BUILD_BENCH=OFF
	cmake --build $(FUZZ_BUILD) -j $(JOBS) --target fuzz_seeds $(FUZZ_TARGETS)
	$(FUZZ_BUILD)/fuzz/fuzz_seeds $(FUZZ_BUILD)/seeds
	@mkdir -p $(FUZZ_BUILD)/artifacts; failed=""; \
	for t in $(FUZZ_TARGETS); do \
	  mkdir -p $(FUZZ_BUILD)/corpus/$$t; \
	  echo "== $$t: $(FUZZ_SECONDS) s"; \
	  UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 $(FUZZ_BUILD)/fuzz/$$t -max_total_time=$(FUZZ_SECONDS) -max_len=65536 -timeout=10 \
	    -print_final_stats=1 -dict=fuzz/fuzz.dict -artifact_prefix=$(FUZZ_BUILD)/artifacts/$$t- \
	    $(FUZZ_BUILD)/corpus/$$t $(FUZZ_BUILD)/seeds/$$t $$(test -d fuzz/corpus/$$t && echo fuzz/corpus/$$t) \
	    || failed="$$failed $$t"; \
	done; \
	if [ -n "$$failed" ]; then echo "fuzz: failed:$$failed (inputs in $(FUZZ_BUILD)/artifacts)"; exit 1; fi

clean:
	rm -rf $(BUILD) $(ASAN_BUILD) $(FUZZ_BUILD)
