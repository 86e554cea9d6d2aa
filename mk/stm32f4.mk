# mk/stm32f4.mk: the STM32F4 board image (firmware/ports/stm32f4,
# docs/stm32f4.md), with the cortex-m4f compiler of mk/cross.mk. The
# cortex-m4f libparablend.a (core, codec, app: the same code the Linux port
# runs) linked with the board port for a Nucleo-F446RE (bxCAN1 on PA11/PA12,
# TIM2 servo tick, TIM5 microsecond clock) into build/stm32f4/
# parablend-stm32f4.elf, .bin, .hex. No C runtime start files; newlib-nano
# only for memcpy/memset/sqrtf and the like, no syscalls: with no _sbrk to
# link, nothing in the image can reach a heap.
#   make stm32f4-image  the image
#   make stm32f4        the image, then its flash and RAM use
#   make check-stm32f4  (part of make test) CMocka on the host for the port's
#                       arithmetic (bit timing, tick), the image's vector
#                       table, startup and sections (tools/check-stm32f4-image.sh),
#                       its worst-case stack from GCC's call graphs against the
#                       linker script's reserve, and that the tick (TIM2)
#                       reaches no planning and no RX (tools/stack-stm32f4.py)
# STM32F4_CAN_BASE=0x.. sets the CAN base the image boots with (0x100).

STM32F4_DIR      := $(BUILD)/stm32f4
STM32F4_SRCS     := $(wildcard firmware/ports/stm32f4/*.c)
STM32F4_OBJS     := $(STM32F4_SRCS:firmware/ports/stm32f4/%.c=$(STM32F4_DIR)/fw/%.o)
STM32F4_LDSCRIPT := firmware/ports/stm32f4/stm32f446re.ld
STM32F4_ELF      := $(STM32F4_DIR)/parablend-stm32f4.elf
STM32F4_IMAGE    := $(STM32F4_ELF) $(STM32F4_ELF:.elf=.bin) $(STM32F4_ELF:.elf=.hex)
STM32F4_CAN_BASE ?= 0x100
STM32F4_FLAGS    := $(cortex-m4f_FLAGS) -DPB_STM_CAN_BASE=$(STM32F4_CAN_BASE)u
STM32F4_STACK_SIZE := $(shell sed -n 's/^PB_STACK_SIZE *= *\([0-9A-Fa-fx]*\);.*/\1/p' $(STM32F4_LDSCRIPT))
STM32F4_SIZE_SPEC = stm32f4:$(ARM_PREFIX)size:$(STM32F4_ELF):512:128
# Holds the base last built, rewritten only when it changes: a different
# STM32F4_CAN_BASE rebuilds main.o.
STM32F4_BASE_STAMP := $(STM32F4_DIR)/can-base

$(eval $(call compile_rule,$(STM32F4_DIR)/fw,firmware/ports/stm32f4,$$(ARM_PREFIX)gcc,$$(STM32F4_FLAGS),-Ifirmware/ports/cortexm,check-cross-cortex-m4f))

$(STM32F4_DIR)/fw/main.o: $(STM32F4_BASE_STAMP)
$(STM32F4_BASE_STAMP): stm32f4-base-check
	@mkdir -p $(@D)
	@echo '$(STM32F4_CAN_BASE)' | cmp -s - $@ || echo '$(STM32F4_CAN_BASE)' > $@
.PHONY: stm32f4-base-check

$(STM32F4_ELF): $(STM32F4_OBJS) $(cortex-m4f_LIB) $(STM32F4_LDSCRIPT)
	$(ARM_PREFIX)gcc $(STM32F4_FLAGS) -nostartfiles --specs=nano.specs -T $(STM32F4_LDSCRIPT) \
	    -Wl,--gc-sections -Wl,-Map=$(@:.elf=.map) -o $@ $(STM32F4_OBJS) $(cortex-m4f_LIB) -lm

$(STM32F4_DIR)/%.bin: $(STM32F4_DIR)/%.elf
	$(ARM_PREFIX)objcopy -O binary $< $@

$(STM32F4_DIR)/%.hex: $(STM32F4_DIR)/%.elf
	$(ARM_PREFIX)objcopy -O ihex $< $@

# Host test of the port's pure arithmetic (tests/stm32f4): the test with the
# port's include path, stm32f4_calc.c as it is, both with the host compiler.
STM32F4_TEST_DIR := $(BUILD)/host/stm32f4-tests
STM32F4_TEST     := $(STM32F4_TEST_DIR)/test_stm32f4_calc

$(eval $(call compile_rule,$(STM32F4_TEST_DIR),tests/stm32f4,$$(CC),$$(host_FLAGS),-Ifirmware/ports/stm32f4,))
$(eval $(call compile_rule,$(STM32F4_TEST_DIR),firmware/ports/stm32f4,$$(CC),$$(host_FLAGS),,))
$(eval $(call host_program,$(STM32F4_TEST),$(STM32F4_TEST_DIR)/test_stm32f4_calc.o $(STM32F4_TEST_DIR)/stm32f4_calc.o,host,$$(TEST_LIBS)))

# Every source of the image once more with the image's flags plus GCC's
# stack usage and call graph (no change to the code), for the stack bound.
STM32F4_STACK_SRCS := $(FW_LIB_SRCS) $(STM32F4_SRCS)
STM32F4_STACK_OBJS := $(patsubst firmware/%.c,$(STM32F4_DIR)/stack/%.o,$(STM32F4_STACK_SRCS))

$(eval $(call compile_rule,$(STM32F4_DIR)/stack,firmware,$$(ARM_PREFIX)gcc,$$(STM32F4_FLAGS) -fstack-usage -fcallgraph-info=su,-Ifirmware/ports/stm32f4 -Ifirmware/ports/cortexm,check-cross-cortex-m4f))

# Issue 13: the tick context never plans and never polls. Checked on
# the image's call graph (every path from TIM2_IRQHandler, through the
# port's function pointers too).
STM32F4_TICK_FORBIDS := plan_slot,pb_service,pb_push,pb_end_stream,pb_stop,pb_quick_stop,pb_app_poll,pb_seg_fit,pb_seg_min_time

.PHONY: stm32f4 stm32f4-image check-stm32f4
stm32f4-image: $(STM32F4_IMAGE)

stm32f4: stm32f4-image
	@bash tools/image-size.sh $(STM32F4_SIZE_SPEC)

check-stm32f4: $(STM32F4_IMAGE) $(STM32F4_TEST) $(STM32F4_STACK_OBJS)
	@bash tools/run-unit.sh stm32f4 $(STM32F4_TEST_DIR) test_stm32f4_calc
	bash tools/check-stm32f4-image.sh $(STM32F4_IMAGE)
	python3 tools/stack-stm32f4.py --limit $(STM32F4_STACK_SIZE) \
	    --tick-forbids $(STM32F4_TICK_FORBIDS) $(STM32F4_STACK_OBJS)
