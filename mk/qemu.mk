# mk/qemu.mk: the QEMU test images (tests/qemu, docs/qemu.md), with the
# cortex-m4f and cortex-m0plus compilers of mk/cross.mk. Their firmware/core
# objects (float) linked into a bare-metal image (vector table, linker script
# for QEMU's MPS2 boards, newlib's rdimon semihosting for the harness's
# stdio; the heap rdimon's stdio uses is the harness's). The image plans
# every case of tests/vectors/cases.csv and tests/qemu/cases.csv, compiled in
# as C arrays that tests/qemu/gen_vectors.py generates, and prints the
# setpoints.
#   make qemu-images  build/qemu/<target>/parablend-qemu.elf
#   make check-qemu   compare them with the host double build (part of make test)
#   make qemu-bench   instructions per tick / push under QEMU -icount (make bench)
#   make check-rt     the real application (app + core, fake port) on the
#                     Cortex-M4F with a CMSDK timer interrupt as the tick
#                     context, -icount: no tick late, the host float
#                     planner's setpoints (issue 13; part of make test)
# The Cortex-M4F image runs on mps2-an386 (Cortex-M4 with FPU); QEMU has no
# Cortex-M0+ board, so the Cortex-M0+ image (ARMv6-M code) runs on
# mps2-an385's Cortex-M3 (ARMv7-M executes ARMv6-M code).

QEMU_ARM     := qemu-system-arm
QEMU_DIR     := $(BUILD)/qemu
QEMU_TARGETS := cortex-m4f cortex-m0plus
QEMU_VECTORS := $(QEMU_DIR)/pbq_vectors.c
QEMU_LDSCRIPT := tests/qemu/mps2.ld
QEMU_IMAGES  := $(QEMU_TARGETS:%=$(QEMU_DIR)/%/parablend-qemu.elf)
cortex-m4f_QEMU_MACHINE    := mps2-an386
cortex-m0plus_QEMU_MACHINE := mps2-an385
QEMU_IMAGE_ARGS = $(foreach t,$(QEMU_TARGETS),--image $(t):$($(t)_QEMU_MACHINE):$(QEMU_DIR)/$(t)/parablend-qemu.elf)

# The cases: tests/vectors/cases.csv, and tests/qemu/cases.csv (long streams).
QEMU_CASES   := tests/vectors/cases.csv tests/qemu/cases.csv

$(QEMU_VECTORS): tests/qemu/gen_vectors.py $(QEMU_CASES) $(wildcard tests/vectors/*.csv tests/qemu/*.csv)
	@mkdir -p $(@D)
	python3 tests/qemu/gen_vectors.py $(QEMU_CASES:%=--cases %) -o $@

# $(call QEMU_IMAGE,target): the harness (tests/qemu/*.c and the generated
# vectors) with the target's flags and WARN, its startup.S, linked with the
# target's core objects (firmware/core only).
define QEMU_IMAGE
$(call compile_rule,$(QEMU_DIR)/$(1),tests/qemu,$$($(1)_PREFIX)gcc,$$($(1)_FLAGS),-Itests/qemu -Itests/support -Ifirmware/ports/cortexm,check-cross-$(1))

$(call compile_rule,$(QEMU_DIR)/$(1),$(QEMU_DIR),$$($(1)_PREFIX)gcc,$$($(1)_FLAGS),-Itests/qemu,check-cross-$(1))

# Assembler, not C: no C warnings or include paths.
$(QEMU_DIR)/$(1)/startup_s.o: tests/qemu/startup.S $$(MAKEFILE_DEPS) | check-cross-$(1)
	@mkdir -p $$(@D)
	$$($(1)_PREFIX)gcc $$($(1)_FLAGS) -c $$< -o $$@

$(QEMU_DIR)/$(1)/parablend-qemu.elf: $(QEMU_DIR)/$(1)/startup_s.o $(QEMU_DIR)/$(1)/startup.o \
        $(QEMU_DIR)/$(1)/main.o $(QEMU_DIR)/$(1)/pbq_rows.o $(QEMU_DIR)/$(1)/pbq_vectors.o \
        $$($(1)_CORE_OBJS) $(QEMU_LDSCRIPT)
	$$($(1)_PREFIX)gcc $$($(1)_FLAGS) --specs=rdimon.specs -nostartfiles -T $(QEMU_LDSCRIPT) \
	    -Wl,--gc-sections -Wl,-Map=$$(@:.elf=.map) -o $$@ $$(filter %.o,$$^) -lm
endef

$(foreach t,$(QEMU_TARGETS),$(eval $(call QEMU_IMAGE,$(t))))

# check-rt's image (tests/qemu/rt_main.c): the same start-up, the fake port
# of tests/support, and the whole cortex-m4f firmware library (core, codec,
# app), as a board image links it.
QEMU_RT_ELF := $(QEMU_DIR)/rt/parablend-rt.elf
QEMU_M4F    := $(QEMU_DIR)/cortex-m4f
$(eval $(call compile_rule,$(QEMU_M4F)/support,tests/support,$$(cortex-m4f_PREFIX)gcc,$$(cortex-m4f_FLAGS),,check-cross-cortex-m4f))

$(QEMU_RT_ELF): $(QEMU_M4F)/startup_s.o $(QEMU_M4F)/startup.o $(QEMU_M4F)/rt_main.o $(QEMU_M4F)/pbq_rows.o \
        $(QEMU_M4F)/pbq_vectors.o $(QEMU_M4F)/support/fake_port.o $(QEMU_M4F)/support/host_frames.o \
        $(cortex-m4f_LIB) $(QEMU_LDSCRIPT)
	@mkdir -p $(@D)
	$(cortex-m4f_PREFIX)gcc $(cortex-m4f_FLAGS) --specs=rdimon.specs -nostartfiles -T $(QEMU_LDSCRIPT) \
	    -Wl,--gc-sections -Wl,-Map=$(@:.elf=.map) -o $@ $(filter %.o,$^) $(cortex-m4f_LIB) -lm

.PHONY: qemu-images check-qemu qemu-bench check-rt
qemu-images: $(QEMU_IMAGES) $(QEMU_RT_ELF)

check-rt: $(QEMU_RT_ELF) $(PLAN_FLOAT_BIN)
	@$(call need_tool,$(QEMU_ARM))
	$(PY) tests/qemu/run_qemu.py rt --qemu $(QEMU_ARM) --plan-float $(PLAN_FLOAT_BIN) \
	    --cases tests/qemu/cases.csv --image rt:mps2-an386:$(QEMU_RT_ELF)

check-qemu: qemu-images $(PLAN_BIN) $(PLAN_FLOAT_BIN)
	@$(call need_tool,$(QEMU_ARM))
	$(PY) tests/qemu/run_qemu.py check --qemu $(QEMU_ARM) --plan $(PLAN_BIN) \
	    --plan-float $(PLAN_FLOAT_BIN) $(QEMU_CASES:%=--cases %) $(QEMU_IMAGE_ARGS)

qemu-bench: qemu-images
	@$(call need_tool,$(QEMU_ARM))
	python3 tests/qemu/run_qemu.py bench --qemu $(QEMU_ARM) --out $(BUILD)/bench \
	    $(QEMU_CASES:%=--cases %) $(QEMU_IMAGE_ARGS)
