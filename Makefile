# parablend: build and test driver (GNU make). Every public target, where it
# is defined, and what it does:
#
#   make            = make host: only the host compiler is needed
#   make host       build/host/parablend-plan, parablend-fw, tick-loop and the
#                   host core library                               (mk/host.mk)
#   make cross      the firmware library (core, codec, app) for Cortex-M4F,
#                   Cortex-M0+ and rv32imac                        (mk/cross.mk)
#   make size       the .text/.data/.bss table of the cross builds (mk/cross.mk)
#   make build      host + cross + the QEMU test images + the STM32F4 image
#   make all        build, then the STM32F4 image's flash/RAM use and the size
#                   table (make test and make demo build this)
#   make test       tools/deps.sh, then in this order: all and the unit-test
#                   programs, check-unit, check-qemu, check-rt, check-stm32f4,
#                   fuzz-smoke, lint, check-port, check-vcan, the heap check
#                   of every firmware object, the codec against the DBC,
#                   pytest host/tests; stops at the first failing step
#   make check-unit CMocka tests of every host variant (double, float,
#                   6 joints, float + 6 joints, ASan/UBSan)        (mk/host.mk)
#   make check-qemu the Cortex-M4F / M0+ core under QEMU against the host
#                   double build (docs/qemu.md)                     (mk/qemu.mk)
#   make check-rt   the application on the Cortex-M4F under QEMU with the
#                   tick as a timer interrupt: no tick late, the host float
#                   build's setpoints (issue 13, docs/qemu.md)      (mk/qemu.mk)
#   make check-stm32f4  the board port's arithmetic on the host, the image's
#                   vector table and sections, its worst-case stack
#                                                              (mk/stm32f4.mk)
#   make check-port the Linux port: timerfd natively, SocketCAN on vcan
#   make check-vcan the CAN integration tests (tests/integration) on vcan
#                                                                (mk/vcan.mk)
#   make fuzz       the libFuzzer harnesses, FUZZ_SECONDS (60) each; make test
#                   runs fuzz-smoke: the regressions, then 10 s each (mk/fuzz.mk)
#   make lint       cppcheck + clang-tidy on firmware/, failing on any finding
#                                                                (mk/lint.mk)
#   make bench      native ns, callgrind instructions per tick / push, the worst
#                   single tick / push, Cortex-M4 instructions under QEMU, bus
#                   load, lockstep over vcan, sizes               (mk/bench.mk)
#   make soak       the property test with 10^6 random cases (two shards)
#                                                                (mk/host.mk)
#   make stm32f4    the board image and its flash/RAM use      (mk/stm32f4.mk)
#   make demo       tools/deps.sh, all, then the paper's benchmark over vcan
#                   (planned, run, verified, plotted, compared) into build/demo
#   make compare    ours beside cubicpolytraj, trapveltraj, Ruckig and, on
#                   issue 11's dense A* paths, justblend
#   make deps       tools/deps.sh: the Debian packages and .venv
#   make clean      remove build/ (make distclean also removes .venv)
#
# test, demo, bench, soak and compare run tools/deps.sh first, so they work
# on a fresh Debian machine; the other targets expect the tools installed
# (a missing cross compiler stops the build with a pointer to make deps).
# Everything lands under $(BUILD)/<variant>/. Each fragment mk/*.mk is one
# toolchain or tool; all of them compile through the one rule of mk/rules.mk.

BUILD := build
PY    := .venv/bin/python

# Matplotlib must never try to open a window (CI has no display).
export MPLBACKEND := Agg

# The default needs no cross toolchain: the host programs that the host
# tests (pytest) and the CAN tools use.
.DEFAULT_GOAL := host

include mk/rules.mk
include mk/host.mk
include mk/vcan.mk
include mk/cross.mk
include mk/qemu.mk
include mk/stm32f4.mk
include mk/fuzz.mk
include mk/lint.mk
include mk/bench.mk

.PHONY: all build test demo compare deps clean distclean

build: host cross qemu-images stm32f4-image

all: build stm32f4
	@bash tools/size-table.sh $(SIZE_SPECS)

# The steps run as separate sub-makes in a fixed order: deps.sh may install
# the compilers the later steps need, and a failing step must stop the rest.
test:
	bash tools/deps.sh
	$(MAKE) --no-print-directory all unit-bins
	$(MAKE) --no-print-directory check-unit
	$(MAKE) --no-print-directory check-qemu
	$(MAKE) --no-print-directory check-rt
	$(MAKE) --no-print-directory check-stm32f4
	$(MAKE) --no-print-directory fuzz-smoke
	$(MAKE) --no-print-directory lint
	$(MAKE) --no-print-directory check-port
	$(MAKE) --no-print-directory check-vcan
	bash tools/check-no-heap.sh $(BUILD)
	bash tools/gen-codec.sh --check  # firmware/proto matches protocol/parablend.dbc
	@if [ -d host/tests ]; then \
	    $(PY) -m pytest host/tests; \
	else \
	    echo "pytest: no host/tests directory, skipped"; \
	fi

demo:
	bash tools/deps.sh
	$(MAKE) --no-print-directory all
	bash tools/with-vcan.sh -- $(PY) -m parablend demo --plan $(PLAN_BIN) --fw $(FW_BIN) --out $(BUILD)/demo

# Our planner beside cubicpolytraj, trapveltraj and Ruckig (parablend.dev.compare):
# the paper case (ours from the C CLI), 100 seeded random cases, then issue 11's
# dense-path table beside justblend (about 4 minutes on 2 cores). The C CLI is
# built after deps.sh, which may install its compiler.
compare:
	bash tools/deps.sh
	$(MAKE) --no-print-directory host
	$(PY) -m parablend compare --cases 100 --seed 1 --plan $(PLAN_BIN) --dense

deps:
	bash tools/deps.sh

clean:
	rm -rf $(BUILD)

distclean: clean
	rm -rf .venv

# Header dependencies of every object (DEPFLAGS, mk/rules.mk).
-include $(wildcard $(BUILD)/*/*.d $(BUILD)/*/*/*.d $(BUILD)/*/*/*/*.d $(BUILD)/*/*/*/*/*.d)
