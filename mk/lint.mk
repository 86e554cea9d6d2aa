# mk/lint.mk: static analysis (cppcheck, clang-tidy) of firmware/, failing
# on any finding. clang-tidy's checks are in .clang-tidy (repo root),
# cppcheck's suppressions, each with its reason, in tools/cppcheck.supp.
# cppcheck sees every file, the generated codec too, as the double and the
# PB_REAL_FLOAT build; unusedFunction is not enabled: the core and the codec
# are libraries whose callers (CLI, tests) are not given. clang-tidy skips
# the generated firmware/proto/parablend_can.c (cantools' code: fixes would
# be lost at the next tools/gen-codec.sh), and runs the portable layers once
# more as the float build.
#   make lint  lint-cppcheck, lint-tidy (firmware/ but the board port),
#              lint-stm32f4 (the board port and its host test)

LINT_SRCS        := $(FW_LIB_SRCS) $(FW_LINUX_SRCS)
LINT_TIDY_SRCS   := $(filter-out firmware/proto/parablend_can.c,$(LINT_SRCS))
LINT_TIDY_PORTABLE := $(filter-out $(FW_LINUX_SRCS),$(LINT_TIDY_SRCS))
LINT_INCLUDES    := -Ifirmware/include -Ifirmware/proto -Ifirmware/ports/linux
LINT_CPPCHECK_FLAGS := --std=c99 --enable=warning,style,performance,portability,information \
                       --inconclusive --library=posix --error-exitcode=1 --quiet \
                       --suppressions-list=tools/cppcheck.supp $(LINT_INCLUDES)

.PHONY: lint lint-cppcheck lint-tidy lint-stm32f4
lint: lint-cppcheck lint-tidy lint-stm32f4
	@echo "lint: cppcheck and clang-tidy clean on firmware/"

# Once per real type, each configuration on its own: left to enumerate the
# configurations itself, cppcheck 2.10's cross-file analysis mixes them (a
# pb_real_t u[5] of floats indexed as doubles: a false ctuArrayIndex).
lint-cppcheck:
	@$(call need_tool,cppcheck)
	cppcheck $(LINT_CPPCHECK_FLAGS) -UPB_REAL_FLOAT $(LINT_SRCS)
	cppcheck $(LINT_CPPCHECK_FLAGS) -DPB_REAL_FLOAT $(filter-out $(FW_LINUX_SRCS),$(LINT_SRCS))

# The two runs side by side (2 cores); clang-tidy's "N warnings generated"
# counts the diagnostics it filtered out (system headers, the codec header),
# so only real findings are shown.
lint-tidy:
	@$(call need_tool,clang-tidy)
	@mkdir -p $(BUILD)/lint
	@echo "clang-tidy $(LINT_TIDY_SRCS) (double; float for the portable layers)"
	@clang-tidy --quiet $(LINT_TIDY_SRCS) -- -std=c99 $(LINT_INCLUDES) > $(BUILD)/lint/tidy-double.log 2>&1 & p1=$$!; \
	clang-tidy --quiet $(LINT_TIDY_PORTABLE) -- -std=c99 -DPB_REAL_FLOAT $(LINT_INCLUDES) > $(BUILD)/lint/tidy-float.log 2>&1 & p2=$$!; \
	rc=0; wait $$p1 || rc=1; wait $$p2 || rc=1; \
	grep -hv 'warnings* generated\.$$' $(BUILD)/lint/tidy-double.log $(BUILD)/lint/tidy-float.log || true; \
	if [ $$rc -ne 0 ]; then echo "clang-tidy: findings above (logs in $(BUILD)/lint/)"; fi; \
	exit $$rc

# The board port on its own: the register header needs the port's include
# path; cppcheck as the float build the image is.
lint-stm32f4:
	@$(call need_tool,cppcheck)
	@$(call need_tool,clang-tidy)
	cppcheck $(LINT_CPPCHECK_FLAGS) -Ifirmware/ports/stm32f4 -Ifirmware/ports/cortexm -DPB_REAL_FLOAT $(STM32F4_SRCS) tests/stm32f4/*.c
	@mkdir -p $(BUILD)/lint
	@clang-tidy --quiet $(STM32F4_SRCS) tests/stm32f4/*.c -- -std=c99 $(LINT_INCLUDES) -Ifirmware/ports/stm32f4 -Ifirmware/ports/cortexm \
	    -DPB_REAL_FLOAT > $(BUILD)/lint/tidy-stm32f4.log 2>&1 || \
	    { grep -v 'warnings* generated\.$$' $(BUILD)/lint/tidy-stm32f4.log; exit 1; }
	@echo "lint: cppcheck and clang-tidy clean on firmware/ports/stm32f4"
