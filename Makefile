# Makefile: the only build file.  Plain GNU make.
#
#   make            build bin/master, bin/slave, bin/vprender, bin/refrender
#   make check      unit tests (no PVM) then integration tests (private pvmd)
#   make check-unit the unit tests without the slow ones (seconds)
#   make demo       render the default scene with the master and its slaves
#   make bench      benchmarks: orbits P = 1 vs 2, VolPack, VTK (QUICK=1: short)
#   make bench-png  PNG encoders: speed against size on orbit frames
#   make bench-web  latency of the browser viewer (master --serve)
#   make bench-shm  process CPU a frame with and without shared memory
#   make accuracy   accuracy-versus-time report in build/accuracy/
#   make install PREFIX=/usr/local DESTDIR=   (and make uninstall, same args)
#   make deb        a Debian package in build/ (dpkg-deb)
#   V=1 shows commands; DEBUG=1 builds -O0 -g with ASan+UBSan.

# ---- user settings ----
CC       ?= gcc
PREFIX   ?= /usr/local
DESTDIR  ?=
PVM_ROOT ?= /usr/lib/pvm3
PVM_ARCH ?= LINUX64
DEBUG    ?= 0
V        ?= 0
QUICK    ?= 0

ifeq ($(CC),cc)
CC := gcc
endif

WARN     := -Wall -Wextra -Werror -Wshadow -Wstrict-prototypes
ifeq ($(DEBUG),1)
OPT      := -O0 -g -fsanitize=address,undefined -fno-omit-frame-pointer \
            -fno-sanitize-recover=undefined
BUILD    ?= build/debug
else
OPT      := -O2 -g -DNDEBUG
BUILD    ?= build/release
endif

# libpng reads PNGs; libdeflate compresses the ones we write
# (common/png_out.c); zlib packs collect pieces
PKG_CFLAGS := $(shell pkg-config --cflags libpng zlib libdeflate 2>/dev/null)
PKG_LIBS   := $(shell pkg-config --libs libpng zlib libdeflate 2>/dev/null)
ifeq ($(PKG_LIBS),)
PKG_LIBS   := -lpng16 -lz -ldeflate
endif

CPPFLAGS += -Ivolpack -Icommon -Itests/ref -D_GNU_SOURCE
CFLAGS   += -std=c11 $(OPT) $(WARN) -MMD -MP $(PKG_CFLAGS)
LDFLAGS  += $(OPT)
PVM_LIBS := -lpvm3
# bin/master --serve: libmicrohttpd (the HTTP server), pthreads
MHD_CFLAGS := $(shell pkg-config --cflags libmicrohttpd 2>/dev/null)
MHD_LIBS   := $(shell pkg-config --libs libmicrohttpd 2>/dev/null)
ifeq ($(MHD_LIBS),)
MHD_LIBS   := -lmicrohttpd
endif
# niftilib (Debian libnifti2-dev): NIfTI header layouts and qform math
NIFTI_CFLAGS := -I/usr/include/nifti
NIFTI_LIBS   := -lnifti2
CPPFLAGS += $(NIFTI_CFLAGS)
LIBS     := $(NIFTI_LIBS) $(PKG_LIBS) -lm

# VolPack (the reference peer) is linked only by tests and benchmarks.
HAVE_VOLPACK := $(shell test -f /usr/include/volpack.h && echo 1 || echo 0)
ifeq ($(HAVE_VOLPACK),1)
TEST_VP_CFLAGS := -DHAVE_VOLPACK=1
TEST_VP_LIBS   := -lvolpack
endif

ifeq ($(V),1)
Q :=
else
Q := @
endif

# ---- sources ----
VP_SRC      := $(wildcard volpack/*.c)
COMMON_SRC  := $(filter-out %_pvm.c,$(wildcard common/*.c))
COMMPVM_SRC := $(wildcard common/*_pvm.c)
MASTER_SRC  := $(filter-out master/vprender.c,$(wildcard master/*.c))
SLAVE_SRC   := $(wildcard slave/*.c)
VPRENDER_SRC:= master/vprender.c
REF_SRC     := $(wildcard tests/ref/*_main.c)
REFLIB_SRC  := $(filter-out %_main.c,$(wildcard tests/ref/*.c))
UNIT_SRC    := $(wildcard tests/unit/test_*.c)
BENCH_SRC   := $(wildcard tests/bench/*.c)
WWW_FILES   := $(sort $(wildcard master/www/*))
WWW_C       := $(BUILD)/gen/www.c

obj = $(patsubst %.c,$(BUILD)/%.o,$(1))

LIBVP      := $(BUILD)/libvp.a
LIBCOMMON  := $(BUILD)/libcommon.a
LIBCOMMPVM := $(BUILD)/libcommpvm.a
LIBREF     := $(BUILD)/libref.a

# Executables link into $(BUILD)/bin; bin/NAME is a symlink to the build
# made last, so a DEBUG=1 build and a release build never get mixed up
# (the master spawns the slave from its own resolved directory).
BINDIR := $(BUILD)/bin
PROGS := vprender
ifneq ($(MASTER_SRC),)
PROGS += master
endif
ifneq ($(SLAVE_SRC),)
PROGS += slave
endif
ifneq ($(REF_SRC),)
PROGS += refrender
endif
BINS := $(addprefix $(BINDIR)/,$(PROGS))
UNIT_BINS  := $(patsubst tests/unit/%.c,$(BUILD)/tests/%,$(UNIT_SRC))
BENCH_BINS := $(patsubst tests/bench/%.c,$(BUILD)/bench/%,$(BENCH_SRC))
# Fuzz harnesses (tests/fuzz/fuzz_NAME.c): a gcc build with a file driver
# runs the corpus in 'make check'; 'make fuzz' builds them with clang's
# libFuzzer and runs each for FUZZ_TIME seconds.
FUZZ_NAMES := $(patsubst tests/fuzz/fuzz_%.c,%,$(wildcard tests/fuzz/fuzz_*.c))
FUZZ_RUNS  := $(patsubst %,$(BUILD)/fuzz/fuzz_%_run,$(FUZZ_NAMES))
FUZZ_TIME  ?= 60
FUZZ_EXECS ?= 0
FUZZ_CC    ?= clang
FUZZ_DIR   := build/fuzz

.SECONDARY:
.PHONY: all deps check check-unit check-integration demo bench bench-png bench-web bench-shm accuracy \
        install uninstall deb clean distclean tests
all: $(BINS)
	@mkdir -p bin
	@for p in $(PROGS); do [ "$$(readlink bin/$$p)" = ../$(BINDIR)/$$p ] \
	  || ln -sfn ../$(BINDIR)/$$p bin/$$p; done

# Install missing Debian packages (idempotent; prints the apt line if not
# root) before anything compiles: every object has the stamp as an
# order-only prerequisite, so 'make -jN' on a fresh machine waits for
# it.  The script runs only when a needed header is missing, and again
# when scripts/deps.sh changes.
DEPS_STAMP := $(BUILD)/.deps-ok
$(DEPS_STAMP): scripts/deps.sh
	@mkdir -p $(dir $@)
	@test -f /usr/include/pvm3.h -a -f /usr/include/png.h -a -f /usr/include/zlib.h \
	  -a -f /usr/include/libdeflate.h \
	  -a -f /usr/include/volpack.h -a -f /usr/include/microhttpd.h \
	  -a -f /usr/include/nifti/nifti2_io.h || sh scripts/deps.sh
	@touch $@

deps:
	sh scripts/deps.sh

$(BUILD)/%.o: %.c | $(DEPS_STAMP)
	@mkdir -p $(dir $@)
	@$(if $(Q),echo "  CC      $<")
	$(Q)$(CC) $(CPPFLAGS) $(CFLAGS) -c -o $@ $<

$(LIBVP): $(call obj,$(VP_SRC))
	$(Q)rm -f $@ && ar rcs $@ $^
$(LIBCOMMON): $(call obj,$(COMMON_SRC))
	$(Q)rm -f $@ && ar rcs $@ $^
$(LIBCOMMPVM): $(call obj,$(COMMPVM_SRC))
	$(Q)rm -f $@ && ar rcs $@ $^
$(LIBREF): $(call obj,$(REFLIB_SRC))
	$(Q)rm -f $@ && ar rcs $@ $^

# The viewer page (master/www/) is compiled into bin/master.
$(WWW_C): $(WWW_FILES) scripts/embed.sh
	@mkdir -p $(dir $@)
	@$(if $(Q),echo "  GEN     $@")
	$(Q)sh scripts/embed.sh $@ $(WWW_FILES)
$(BUILD)/gen/www.o: $(WWW_C)
	@$(if $(Q),echo "  CC      $<")
	$(Q)$(CC) $(CPPFLAGS) -Imaster $(CFLAGS) -c -o $@ $<
$(BUILD)/master/web.o: CFLAGS += $(MHD_CFLAGS)

$(BINDIR)/master: $(call obj,$(MASTER_SRC)) $(BUILD)/gen/www.o $(LIBCOMMPVM) $(LIBCOMMON) $(LIBVP)
	@mkdir -p $(BINDIR)
	@$(if $(Q),echo "  LD      $@")
	$(Q)$(CC) $(LDFLAGS) -pthread -o $@ $^ $(PVM_LIBS) $(MHD_LIBS) $(LIBS)

$(BINDIR)/slave: $(call obj,$(SLAVE_SRC)) $(LIBCOMMPVM) $(LIBCOMMON) $(LIBVP)
	@mkdir -p $(BINDIR)
	@$(if $(Q),echo "  LD      $@")
	$(Q)$(CC) $(LDFLAGS) -o $@ $^ $(PVM_LIBS) $(LIBS)

$(BINDIR)/vprender: $(call obj,$(VPRENDER_SRC)) $(LIBCOMMON) $(LIBVP)
	@mkdir -p $(BINDIR)
	@$(if $(Q),echo "  LD      $@")
	$(Q)$(CC) $(LDFLAGS) -o $@ $^ $(LIBS)

$(BINDIR)/refrender: $(call obj,$(REF_SRC)) $(LIBREF) $(LIBCOMMON) $(LIBVP)
	@mkdir -p $(BINDIR)
	@$(if $(Q),echo "  LD      $@")
	$(Q)$(CC) $(LDFLAGS) -o $@ $^ $(LIBS)

# Unit tests: one binary per module, no PVM.  They may link VolPack.
$(BUILD)/tests/%.o: tests/unit/%.c | $(DEPS_STAMP)
	@mkdir -p $(dir $@)
	@$(if $(Q),echo "  CC      $<")
	$(Q)$(CC) $(CPPFLAGS) -Itests $(TEST_VP_CFLAGS) $(CFLAGS) -c -o $@ $<
$(BUILD)/tests/%: $(BUILD)/tests/%.o $(LIBREF) $(LIBCOMMON) $(LIBVP)
	@$(if $(Q),echo "  LD      $@")
	$(Q)$(CC) $(LDFLAGS) -o $@ $^ $(TEST_VP_LIBS) $(LIBS)

$(BUILD)/bench/%.o: tests/bench/%.c | $(DEPS_STAMP)
	@mkdir -p $(dir $@)
	@$(if $(Q),echo "  CC      $<")
	$(Q)$(CC) $(CPPFLAGS) -Itests $(TEST_VP_CFLAGS) $(CFLAGS) -c -o $@ $<
$(BUILD)/bench/%: $(BUILD)/bench/%.o $(LIBREF) $(LIBCOMMON) $(LIBVP)
	@$(if $(Q),echo "  LD      $@")
	$(Q)$(CC) $(LDFLAGS) -o $@ $^ $(TEST_VP_LIBS) $(LIBS)

$(BUILD)/fuzz/%.o: tests/fuzz/%.c | $(DEPS_STAMP)
	@mkdir -p $(dir $@)
	@$(if $(Q),echo "  CC      $<")
	$(Q)$(CC) $(CPPFLAGS) -Itests/fuzz $(CFLAGS) -c -o $@ $<
$(BUILD)/fuzz/fuzz_%_run: $(BUILD)/fuzz/fuzz_%.o $(BUILD)/fuzz/driver.o \
                          $(LIBCOMMON) $(LIBVP)
	@$(if $(Q),echo "  LD      $@")
	$(Q)$(CC) $(LDFLAGS) -o $@ $^ $(LIBS)
$(BUILD)/fuzz/mkseeds: $(BUILD)/fuzz/mkseeds.o $(LIBCOMMON) $(LIBVP)
	$(Q)$(CC) $(LDFLAGS) -o $@ $^ $(LIBS)

tests: $(UNIT_BINS) $(BENCH_BINS) $(FUZZ_RUNS)

# The message seeds come from the pack functions (committed output).
fuzz-seeds: $(BUILD)/fuzz/mkseeds
	mkdir -p tests/fuzz/corpus/msg
	$(BUILD)/fuzz/mkseeds tests/fuzz/corpus/msg

# libFuzzer builds (clang, ASan+UBSan): the libraries once, then one
# binary per harness.
FUZZ_LIBSRC := $(COMMON_SRC) $(VP_SRC)
FUZZ_CFLAGS := -O1 -g -fsanitize=fuzzer-no-link,address,undefined \
               -fno-sanitize-recover=undefined -std=c11 -Wall -Wextra
fobj = $(patsubst %.c,$(FUZZ_DIR)/obj/%.o,$(1))
$(FUZZ_DIR)/obj/%.o: %.c | $(DEPS_STAMP) $(FUZZ_DIR)/.deps-ok
	@mkdir -p $(dir $@)
	@$(if $(Q),echo "  FUZZCC  $<")
	$(Q)$(FUZZ_CC) $(FUZZ_CFLAGS) $(CPPFLAGS) -Itests/fuzz $(PKG_CFLAGS) -c -o $@ $<
$(FUZZ_DIR)/fuzz_%: $(FUZZ_DIR)/obj/tests/fuzz/fuzz_%.o $(call fobj,$(FUZZ_LIBSRC))
	@$(if $(Q),echo "  FUZZLD  $@")
	$(Q)$(FUZZ_CC) -fsanitize=fuzzer,address,undefined -o $@ $^ $(LIBS)
fuzz-build: $(FUZZ_DIR)/.deps-ok $(addprefix $(FUZZ_DIR)/fuzz_,$(FUZZ_NAMES))
$(FUZZ_DIR)/.deps-ok: scripts/deps.sh
	@mkdir -p $(dir $@)
	@command -v $(FUZZ_CC) >/dev/null 2>&1 || sh scripts/deps.sh --fuzz
	@touch $@

# Each harness for FUZZ_TIME seconds (or FUZZ_EXECS inputs, if sooner)
# from the committed corpus (new
# inputs go to build/fuzz/corpus-NAME; crashes to tests/fuzz/crashes/NAME,
# which 'make check' replays).
fuzz: fuzz-build
	@for n in $(FUZZ_NAMES); do \
	  mkdir -p $(FUZZ_DIR)/corpus-$$n tests/fuzz/crashes/$$n; \
	  echo "fuzz: $$n for $(FUZZ_TIME) s"; \
	  $(FUZZ_DIR)/fuzz_$$n -max_total_time=$(FUZZ_TIME) \
	    $(if $(filter-out 0,$(FUZZ_EXECS)),-runs=$(FUZZ_EXECS)) \
	    -print_final_stats=1 -max_len=65536 \
	    -artifact_prefix=tests/fuzz/crashes/$$n/ \
	    $(FUZZ_DIR)/corpus-$$n tests/fuzz/corpus/$$n \
	    2>$(FUZZ_DIR)/fuzz-$$n.log; rc=$$?; \
	  grep -E '^(stat::number_of_executed_units|stat::peak_rss_mb)|cov:' \
	    $(FUZZ_DIR)/fuzz-$$n.log | tail -3; \
	  [ $$rc -eq 0 ] || { echo "fuzz: $$n found a crash (see $(FUZZ_DIR)/fuzz-$$n.log)"; exit 1; }; \
	done

# The runner prints one line per test and ends with 'N passed, N failed'.
check: all tests
	@BUILD=$(BUILD) sh tests/run.sh

# The fast loop while editing: the unit tests without the slow ones
# (UNIT_SLOW, a minute and more); 'make check' runs them all.
UNIT_SLOW := test_big test_geom
check-unit: $(UNIT_BINS)
	@BUILD=$(BUILD) UNIT_SKIP="$(UNIT_SLOW)" sh tests/run.sh unit

check-integration: all tests
	@BUILD=$(BUILD) sh tests/run.sh integration

demo: all
	@sh scripts/demo.sh

bench: all tests
	@BUILD=$(BUILD) BENCH_QUICK=$(QUICK) sh scripts/bench.sh

# Speed against size of the PNG encoders on orbit frames (bench_png).
bench-png: all tests
	@BUILD=$(BUILD) sh scripts/bench_png.sh

# Latency of the browser viewer (master --serve) in headless Chromium.
bench-web: all
	@sh scripts/bench_web.sh

# Process CPU a frame, big payloads through shared memory or inside PVM
# messages (--no-shm), in turns, on the 4x volume.
bench-shm: all
	@sh scripts/bench_shm.sh

accuracy: all tests
	@BUILD=$(BUILD) sh scripts/accuracy.sh

# ---- install (everything under $(DESTDIR)$(PREFIX), nothing else) ----
# Installed names do not clash with other packages: pvr-master,
# pvr-render (bin/vprender), and the slave in a private directory,
# $(PREFIX)/libexec/pvr/pvr-slave, where pvr-master looks for it
# relative to its own executable (master/pvmrun.c), so a DESTDIR or
# relocated install works as well.  bin/refrender is a test program and
# is not installed.  The renderer library is not installed (see README,
# "Installing"), hence no pkg-config file.
VERSION    := $(shell sed -n 's/^\#define PVR_VERSION "\(.*\)"/\1/p' common/version.h)
I_BIN      := $(DESTDIR)$(PREFIX)/bin
I_LIBEXEC  := $(DESTDIR)$(PREFIX)/libexec/pvr
I_MAN      := $(DESTDIR)$(PREFIX)/share/man
I_SHARE    := $(DESTDIR)$(PREFIX)/share/pvr
I_DOC      := $(DESTDIR)$(PREFIX)/share/doc/pvr
MAN_PAGES  := master/pvr-master.1 master/pvr-render.1 common/pvr-scene.5
INSTALLED  := $(I_BIN)/pvr-master $(I_BIN)/pvr-render $(I_LIBEXEC)/pvr-slave \
              $(I_SHARE)/demo.scene $(I_DOC)/README.md $(I_DOC)/LICENSE \
              $(foreach m,$(MAN_PAGES),$(I_MAN)/man$(subst .,,$(suffix $(m)))/$(notdir $(m)))

# (from $(BINDIR), whatever bin/ points to; bin/ is not touched)
install: $(BINDIR)/master $(BINDIR)/vprender $(BINDIR)/slave
	install -d $(I_BIN) $(I_LIBEXEC) $(I_SHARE) $(I_DOC) $(I_MAN)/man1 $(I_MAN)/man5
	install -m 755 $(BINDIR)/master $(I_BIN)/pvr-master
	install -m 755 $(BINDIR)/vprender $(I_BIN)/pvr-render
	install -m 755 $(BINDIR)/slave $(I_LIBEXEC)/pvr-slave
	install -m 644 scripts/demo.scene $(I_SHARE)/demo.scene
	install -m 644 README.md LICENSE $(I_DOC)/
	@for m in $(MAN_PAGES); do \
	  s=$${m##*.}; echo "install -m 644 $$m $(I_MAN)/man$$s/"; \
	  install -m 644 $$m $(I_MAN)/man$$s/ || exit 1; done

# Removes exactly the files 'make install' writes (same PREFIX and
# DESTDIR), then the private directories if they are empty.
uninstall:
	rm -f $(INSTALLED)
	-rmdir $(I_LIBEXEC) $(I_SHARE) $(I_DOC) 2>/dev/null

# A Debian package (dpkg-deb, no debhelper): the files of
# 'make install PREFIX=/usr' plus a link in PVM's executable search
# path, /usr/lib/pvm3/bin/LINUX64/pvr-master (that path belongs to the
# package manager, so only the package adds it; the console's
# 'spawn -> pvr-master' finds it there).  Depends: the packages of the
# shared libraries the programs link (found with dpkg -S) and pvm (the
# pvmd).  Writes build/pvr_$(VERSION)_ARCH.deb.
DEB_ROOT := build/deb/debian/pvr
deb: all
	@rm -rf build/deb && mkdir -p $(DEB_ROOT)
	$(Q)$(MAKE) -s install DESTDIR=$(CURDIR)/$(DEB_ROOT) PREFIX=/usr >/dev/null
	$(Q)BUILD=$(BUILD) VERSION=$(VERSION) PVM_ARCH=$(PVM_ARCH) \
	  sh scripts/mkdeb.sh $(DEB_ROOT) build

clean:
	rm -rf build bin

distclean: clean

-include $(shell find build -name '*.d' 2>/dev/null)
