# tristim — one non-recursive Makefile.
#
#   make            release build (-O2 -g): build/libtristim.{a,so}, bin/tristim
#   make render     install missing Debian packages, build, render scenes/cornell.yaml to out/
#   make test       -O1 -g with AddressSanitizer + UBSan and -Werror, then run every test
#   make bench      release build, then the benchmark (not a test)
#   make debug      -O0 -g with ASSERT on, in build/debug/
#   make headers    check that every header compiles on its own
#   make layers     check src/ includes against the layer order in docs/ARCHITECTURE.md
#   make usage      regenerate docs/usage.md from bin/tristim's --help (make test checks it)
#   make install    PREFIX=/usr/local DESTDIR= : binary, libraries, public headers, data, .pc file
#   make install-check  install under build/install-check and build a program against it
#   make deps       install missing Debian packages (apt-get; sudo when not root)
#   make deps-slurm the same for Slurm (slurm-wlm, munge): only for scripts/slurm/
#   make reference  SCENE=... [MODE=...] [SLURM=1]: a reference in checkpointed ranges
#                   (make_reference.py); in the scene's wavelength mode unless MODE= is given
#   make slurm-check  as root: a one-node Slurm, 4-task arrays, merges against local runs
#   make experiments  [SCALE=full|paper|quick] [RES=WxH] [TIME=SEC] [-j2]: the paper's figures
#                   5, 8, 9 and 11, the time-to-error table, stall levels, cost ratios and the
#                   idle guard into out/experiments/ (scripts/experiments/Makefile)
#   make fuzz       FUZZ_SECONDS=60 FUZZ_TARGETS="scene ...": clang's libFuzzer on every parser
#   make fuzz-merge minimize build/fuzz/found/ into the committed corpora (tests/fuzz/corpus/)
#   make clean      remove build/, bin/ and out/
#   make V=1 ...    print full command lines

CC ?= cc
PREFIX ?= /usr/local
DESTDIR ?=

Q := $(if $(V),,@)

DEBIAN_PACKAGES := gcc make pkg-config libembree-dev libopenexr-dev libflann-dev libyaml-dev \
                   libpng-dev libassimp-dev libcriterion-dev libcairo2-dev fonts-dejavu-core \
                   glmark2-data

BASE_CFLAGS := -std=c99 -D_POSIX_C_SOURCE=200809L -Wall -Wextra -Wpedantic -Wshadow \
               -Wstrict-prototypes -Wmissing-prototypes -Wdouble-promotion -Wswitch-enum \
               -fPIC -pthread -isystem /usr/include/OpenEXR -isystem /usr/include/cairo
RELEASE_FLAGS := -O2 -g
DEBUG_FLAGS := -O0 -g -DTRISTIM_ASSERTS
SANITIZE := -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined
TEST_FLAGS := -O1 -g -DTRISTIM_ASSERTS -Werror $(SANITIZE)
LIBS := -lembree3 -lOpenEXRCore -lflann -lyaml -lpng16 -lassimp -lcairo -lpthread -lm -ldl

LIB_SRCS := $(filter-out src/main.c,$(wildcard src/*.c))
HEADERS := $(wildcard src/*.h)
TEST_SRCS := $(wildcard tests/test_*.c)
TEST_NAMES := $(patsubst tests/%.c,%,$(TEST_SRCS))

REL := build/release
TST := build/test
DBG := build/debug

REL_OBJS := $(patsubst src/%.c,$(REL)/%.o,$(LIB_SRCS))
TST_OBJS := $(patsubst src/%.c,$(TST)/%.o,$(LIB_SRCS))
DBG_OBJS := $(patsubst src/%.c,$(DBG)/%.o,$(LIB_SRCS))
TEST_BINS := $(patsubst %,build/tests/%,$(TEST_NAMES))
# One replay binary per fuzz target (tests/fuzz/fuzz_NAME.c; see "fuzzing" below). Defined here:
# test-binaries names them as prerequisites, which make expands where the rule is read.
FUZZ_NAMES := $(patsubst tests/fuzz/fuzz_%.c,%,$(wildcard tests/fuzz/fuzz_*.c))
REPLAY_BINS := $(patsubst %,build/tests/replay_%,$(FUZZ_NAMES))

.PHONY: all render test bench debug headers layers usage install install-check deps deps-slurm \
        reference slurm-check experiments clean fuzz fuzz-deps fuzz-build fuzz-merge
.DEFAULT_GOAL := all

all: build/libtristim.a build/libtristim.so bin/tristim

# ---- dependencies -----------------------------------------------------------------------------
# Runs apt-get only when a package is missing; the check itself takes milliseconds.
# $(call install_missing,PACKAGES,WHAT)
define install_missing
	$(Q)missing=""; for p in $(1); do \
	    dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q "install ok installed" || \
	        missing="$$missing $$p"; \
	done; \
	if [ -n "$$missing" ]; then \
	    echo "$(2): installing$$missing"; \
	    if [ "$$(id -u)" -eq 0 ]; then sudo=""; else sudo="sudo"; fi; \
	    $$sudo apt-get update -qq && \
	    DEBIAN_FRONTEND=noninteractive $$sudo apt-get install -y -qq $$missing >/dev/null || exit 1; \
	fi
endef

deps:
	$(call install_missing,$(DEBIAN_PACKAGES),deps)

# Slurm is not needed to build or test: only scripts/slurm/ (and scripts/slurm/local_test.sh,
# which starts a one-node cluster) use it.
SLURM_PACKAGES := slurm-wlm munge

deps-slurm:
	$(call install_missing,$(SLURM_PACKAGES),deps-slurm)

# ---- release build ----------------------------------------------------------------------------
$(REL)/%.o: src/%.c | $(REL)
	@echo "  CC      $@"
	$(Q)$(CC) $(BASE_CFLAGS) $(RELEASE_FLAGS) -MMD -MP -c $< -o $@

build/libtristim.a: $(REL_OBJS)
	@echo "  AR      $@"
	$(Q)rm -f $@ && ar rcs $@ $^

build/libtristim.so: $(REL_OBJS)
	@echo "  LD      $@"
	$(Q)$(CC) -shared -pthread -o $@ $^ $(LIBS)

bin/tristim: $(REL)/main.o build/libtristim.a | bin
	@echo "  LD      $@"
	$(Q)$(CC) -pthread -o $@ $(REL)/main.o build/libtristim.a $(LIBS)

build/bench: $(REL)/bench.o build/libtristim.a
	@echo "  LD      $@"
	$(Q)$(CC) -pthread -o $@ $< build/libtristim.a $(LIBS)

$(REL)/bench.o: tests/bench.c | $(REL)
	@echo "  CC      $@"
	$(Q)$(CC) $(BASE_CFLAGS) $(RELEASE_FLAGS) -Isrc -MMD -MP -c $< -o $@

render: deps
	$(Q)$(MAKE) --no-print-directory all
	$(Q)mkdir -p out
	./bin/tristim render scenes/cornell.yaml -o out/cornell.exr --png out/cornell.png

bench: deps
	$(Q)$(MAKE) --no-print-directory build/bench
	./build/bench scenes/cornell.yaml

# A reference image in checkpointed ranges of one sequence, merged: locally, or as a Slurm array
# (SLURM=1; one range per task, requeue-safe) with a dependent merge job. The variables are
# make_reference.py's options; MODE is its --mode (default: the scene's wavelength mode, as
# tristim render), ARGS passes more (e.g. ARGS="--resolution 160x120").
SCENE ?= scenes/cornell.yaml
REF ?= out/$(basename $(notdir $(SCENE)))_ref.exr
INTEGRATOR ?= pt
TASKS ?= 4
reference: all
	$(Q)mkdir -p $(dir $(REF))
	python3 scripts/make_reference.py $(SCENE) $(REF) --integrator $(INTEGRATOR) \
	    --tasks $(TASKS) $(if $(SPP),--spp $(SPP)) $(if $(PASSES),--passes $(PASSES)) \
	    $(if $(MODE),--mode $(MODE)) $(if $(SLURM),--slurm) $(ARGS)

slurm-check:
	sh scripts/slurm/local_test.sh

# The paper's experiments (docs/experiments.md): references, every method for equal time, the
# figures and tables. SCALE=full (640x480, the default), paper (160x120 at the paper's
# per-pixel budget, hours) or quick (160x120, minutes); RES= and TIME= reach the sub-make on
# the command line; run with -j2 to render two at a time. Python 3's standard library draws
# the plots (SVG).
experiments: deps
	$(Q)$(MAKE) --no-print-directory all
	$(Q)$(MAKE) --no-print-directory -f scripts/experiments/Makefile $(if $(SCALE),SCALE=$(SCALE))

# ---- debug build ------------------------------------------------------------------------------
$(DBG)/%.o: src/%.c | $(DBG)
	@echo "  CC      $@"
	$(Q)$(CC) $(BASE_CFLAGS) $(DEBUG_FLAGS) -MMD -MP -c $< -o $@

debug: $(DBG)/tristim

$(DBG)/tristim: $(DBG_OBJS) $(DBG)/main.o
	@echo "  LD      $@"
	$(Q)$(CC) -pthread -o $@ $^ $(LIBS)

# ---- tests ------------------------------------------------------------------------------------
$(TST)/%.o: src/%.c | $(TST)
	@echo "  CC      $@"
	$(Q)$(CC) $(BASE_CFLAGS) $(TEST_FLAGS) -MMD -MP -c $< -o $@

$(TST)/tristim: $(TST_OBJS) $(TST)/main.o
	@echo "  LD      $@"
	$(Q)$(CC) $(SANITIZE) -pthread -o $@ $^ $(LIBS)

build/tests/%.o: tests/%.c | build/tests
	@echo "  CC      $@"
	$(Q)$(CC) $(BASE_CFLAGS) $(TEST_FLAGS) -Isrc -Wno-missing-prototypes -MMD -MP -c $< -o $@

TEST_SUPPORT := build/tests/testutil.o build/tests/render_util.o build/tests/exr_util.o

build/tests/test_%: build/tests/test_%.o $(TEST_SUPPORT) $(TST_OBJS)
	@echo "  LD      $@"
	$(Q)$(CC) $(SANITIZE) -pthread -o $@ $^ -lcriterion $(LIBS)

# Test binaries run from the repository root; they write only under build/.
test: deps
	$(Q)$(MAKE) --no-print-directory layers
	$(Q)$(MAKE) --no-print-directory -j$(BUILD_JOBS) headers test-binaries install-check
	$(Q)failed=""; for t in $(TEST_BINS) $(SAMPLER_RERUN); do \
	    case $$t in random:*) t=$${t#random:}; sampler=random;; *) sampler=;; esac; \
	    echo "== $$t$${sampler:+ (TRISTIM_TEST_SAMPLER=$$sampler)}"; \
	    TRISTIM_TEST_SAMPLER=$$sampler ASAN_OPTIONS=detect_leaks=1 \
	        LSAN_OPTIONS=suppressions=tests/lsan.supp:print_suppressions=0 \
	        $$t --jobs=2 || failed="$$failed $$t$${sampler:+($$sampler)}"; \
	done; \
	for f in $(FUZZ_NAMES); do \
	    echo "== fuzz corpus $$f"; \
	    ASAN_OPTIONS=detect_leaks=1:fast_unwind_on_malloc=0 \
	        LSAN_OPTIONS=suppressions=tests/lsan.supp:print_suppressions=0 \
	        build/tests/replay_$$f tests/fuzz/corpus/$$f \
	        $$(ls -d tests/fuzz/regress/$$f 2>/dev/null) || failed="$$failed replay_$$f"; \
	done; \
	echo "== resource limits"; sh tests/limits.sh bin/tristim || failed="$$failed limits.sh"; \
	echo "== documentation links"; sh tests/check_docs.sh || failed="$$failed check_docs.sh"; \
	if [ -n "$$failed" ]; then echo "FAILED:$$failed"; exit 1; fi; echo "all tests passed"

# make test builds with one job per CPU (the tests themselves run one binary at a time, two
# Criterion jobs each).
BUILD_JOBS := $(shell nproc 2>/dev/null || echo 2)

# The render tests run a second time with the random sampler (the first run uses the default,
# sobol): every unbiasedness, furnace and determinism test holds for both.
SAMPLER_RERUN := $(patsubst %,random:build/tests/%,test_render test_ppm test_modes test_materials \
                   test_scenes)

.PHONY: test-binaries
test-binaries: $(TST)/tristim bin/tristim $(TEST_BINS) $(REPLAY_BINS)

# ---- fuzzing ----------------------------------------------------------------------------------
# One target per parser: tests/fuzz/fuzz_<name>.c (see tests/fuzz/harness.h). Adding a target is
# that file plus its seed line in tests/fuzz/run.sh. `make fuzz` builds each with clang's
# libFuzzer and the sanitizers and runs them one after another, FUZZ_SECONDS each, on one core;
# new inputs go to build/fuzz/found/<name>, crashes to build/fuzz/crashes/<name>. Inputs that
# once crashed are kept, named, in tests/fuzz/regress/<name>/ (never minimized away). `make test`
# replays corpora and regressions with the test compiler (replay.c), so it needs no clang.
FUZZ_TARGETS ?= $(FUZZ_NAMES)
FUZZ_SECONDS ?= 60
FUZZ_CC := clang
FUZZ_PACKAGES := clang libclang-rt-14-dev
# clang warns, unlike gcc, on float arguments promoted to double by prototyped calls.
FUZZ_FLAGS := -O1 -g -DTRISTIM_ASSERTS $(SANITIZE) -Wno-double-promotion
FZ := build/fuzz
FZ_OBJS := $(patsubst src/%.c,$(FZ)/obj/%.o,$(LIB_SRCS))
FUZZ_SUPPORT := $(FZ)/obj/harness.o
REPLAY_SUPPORT := build/tests/fuzz/harness.o build/tests/fuzz/replay.o

.SECONDARY: $(FZ_OBJS) $(FUZZ_SUPPORT) $(patsubst %,$(FZ)/obj/fuzz_%.o,$(FUZZ_NAMES)) \
            $(REPLAY_SUPPORT) $(patsubst %,build/tests/fuzz/fuzz_%.o,$(FUZZ_NAMES))

fuzz-deps:
	$(call install_missing,$(FUZZ_PACKAGES),fuzz-deps)

fuzz-build: fuzz-deps
	$(Q)$(MAKE) --no-print-directory $(patsubst %,$(FZ)/fuzz_%,$(FUZZ_TARGETS))

fuzz: fuzz-build
	$(Q)sh tests/fuzz/run.sh $(FUZZ_SECONDS) $(FUZZ_TARGETS)

# The EXR seeds are rendered by bin/tristim.
fuzz-merge: fuzz-build all
	$(Q)sh tests/fuzz/run.sh merge $(FUZZ_TARGETS)

$(FZ)/obj/%.o: src/%.c | $(FZ)/obj
	@echo "  FUZZCC  $@"
	$(Q)$(FUZZ_CC) $(BASE_CFLAGS) $(FUZZ_FLAGS) -fsanitize=fuzzer-no-link -MMD -MP -c $< -o $@

$(FZ)/obj/%.o: tests/fuzz/%.c | $(FZ)/obj
	@echo "  FUZZCC  $@"
	$(Q)$(FUZZ_CC) $(BASE_CFLAGS) $(FUZZ_FLAGS) -fsanitize=fuzzer-no-link -Isrc -MMD -MP \
	    -c $< -o $@

$(FZ)/fuzz_%: $(FZ)/obj/fuzz_%.o $(FUZZ_SUPPORT) $(FZ_OBJS)
	@echo "  LD      $@"
	$(Q)$(FUZZ_CC) $(SANITIZE) -fsanitize=fuzzer -pthread -o $@ $^ $(LIBS)

build/tests/fuzz/%.o: tests/fuzz/%.c | build/tests/fuzz
	@echo "  CC      $@"
	$(Q)$(CC) $(BASE_CFLAGS) $(TEST_FLAGS) -Isrc -MMD -MP -c $< -o $@

build/tests/replay_%: build/tests/fuzz/fuzz_%.o $(REPLAY_SUPPORT) $(TST_OBJS)
	@echo "  LD      $@"
	$(Q)$(CC) $(SANITIZE) -pthread -o $@ $^ $(LIBS)

# ---- header self-containment ------------------------------------------------------------------
HEADER_CHECKS := $(patsubst src/%.h,build/headers/%.ok,$(HEADERS))

headers: $(HEADER_CHECKS)

build/headers/%.ok: src/%.h | build/headers
	$(Q)echo '#include "$*.h"' | $(CC) $(BASE_CFLAGS) -Werror -Isrc -x c -fsyntax-only - && touch $@

# ---- layering ---------------------------------------------------------------------------------
# The order is the ```layers block of docs/ARCHITECTURE.md; the script documents what fails.
layers:
	@echo "  LAYERS  src/ against docs/ARCHITECTURE.md"
	$(Q)sh tests/check_layers.sh src

# ---- docs/usage.md ----------------------------------------------------------------------------
# Every command's --help, as Markdown (docs/usage.sh). test_cli's usage_md_matches_help runs the
# same script on the test build and fails, with the diff, when the committed page differs.
usage: bin/tristim
	$(Q)sh docs/usage.sh bin/tristim > docs/usage.md.tmp && mv docs/usage.md.tmp docs/usage.md
	@echo "  USAGE   docs/usage.md"

# ---- install ----------------------------------------------------------------------------------
# The public headers are src/tristim.h and everything it includes, transitively (quoted includes,
# which name files in src/): include_closure(todo, seen) adds the headers that todo includes
# until nothing new turns up. Expanded only by the recipes that use it.
src_includes = $(addprefix src/,$(shell sed -n \
    's/^[[:space:]]*\#[[:space:]]*include[[:space:]]*"\([^"]*\)".*/\1/p' $(1)))
include_closure = $(if $(1),$(call include_closure,$(filter-out $(1) $(2),$(sort \
    $(call src_includes,$(1)))),$(1) $(2)),$(sort $(2)))
PUBLIC_HEADERS = $(call include_closure,src/tristim.h)

install: all
	install -d $(DESTDIR)$(PREFIX)/bin $(DESTDIR)$(PREFIX)/lib/pkgconfig \
	    $(DESTDIR)$(PREFIX)/include/tristim $(DESTDIR)$(PREFIX)/share/tristim/cmf
	install -m 755 bin/tristim $(DESTDIR)$(PREFIX)/bin/tristim
	install -m 644 build/libtristim.a $(DESTDIR)$(PREFIX)/lib/libtristim.a
	install -m 755 build/libtristim.so $(DESTDIR)$(PREFIX)/lib/libtristim.so
	install -m 644 $(PUBLIC_HEADERS) $(DESTDIR)$(PREFIX)/include/tristim/
	install -m 644 cmf/*.csv $(DESTDIR)$(PREFIX)/share/tristim/cmf/
	sed -e 's|@PREFIX@|$(PREFIX)|g' -e 's|@VERSION@|$(shell sed -n 's/^#define TRISTIM_VERSION "\(.*\)"/\1/p' src/common.h)|g' \
	    -e 's|@LIBS@|$(LIBS)|g' src/tristim.pc.in > $(DESTDIR)$(PREFIX)/lib/pkgconfig/tristim.pc

# A program outside the tree, built from the installed files alone: the include directory (no
# -Isrc) and libtristim.a. Fails when a public header includes one that is not installed.
ICHECK := build/install-check
ICHECK_PREFIX := $(CURDIR)/$(ICHECK)$(PREFIX)

install-check: all
	$(Q)rm -rf $(ICHECK)
	$(Q)$(MAKE) --no-print-directory install DESTDIR=$(CURDIR)/$(ICHECK) >/dev/null
	@echo "  CHECK   install: $(notdir $(PUBLIC_HEADERS))"
	$(Q)printf '%s\n' '#include "tristim.h"' '#include <stdio.h>' \
	    'int main(void)' '{' '    Diag diag;' '    diag_init(&diag);' \
	    '    scene_destroy(NULL);' '    render_context_destroy(NULL);' \
	    '    printf("tristim %s\n", TRISTIM_VERSION);' '    return diag.error[0] != 0;' '}' \
	    > $(ICHECK)/use.c
	$(Q)$(CC) -std=c99 -Wall -Wextra -Wpedantic -Wshadow -Wstrict-prototypes -Werror \
	    -I$(ICHECK_PREFIX)/include/tristim \
	    -o $(ICHECK)/use $(ICHECK)/use.c $(ICHECK_PREFIX)/lib/libtristim.a $(LIBS)
	$(Q)./$(ICHECK)/use >/dev/null

# ---- directories and cleaning -----------------------------------------------------------------
$(REL) $(TST) $(DBG) $(FZ)/obj build/tests build/tests/fuzz build/headers bin:
	$(Q)mkdir -p $@

clean:
	rm -rf build bin out

-include $(wildcard $(REL)/*.d $(TST)/*.d $(DBG)/*.d build/tests/*.d build/tests/fuzz/*.d \
    $(FZ)/obj/*.d)
