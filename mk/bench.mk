# mk/bench.mk: make bench, the cost of the core and of the CAN link. Native
# ns timings and callgrind instructions per tick, per push, per pb_service
# and the planning per waypoint (pb_push + pb_service + pb_end_stream since
# issue 13's split) of the benchmark driver (tools/bench.py), the worst
# single tick, push, pb_service and planning call over the random suite,
# Cortex-M4 / M0+ instructions per pb_step and per waypoint under QEMU
# (qemu-bench, mk/qemu.mk), the Python reference's timings, the CAN bus
# load, lockstep over vcan, then the size table.

# The benchmark driver (tests/bench/bench_core.c), linked against the host
# core. It also runs the property suite's random cases
# (tests/unit/pb_testutil.c) for the worst single call under callgrind
# (valgrind/callgrind.h requests).
BENCH_BIN := $(BUILD)/host/bench_core

$(eval $(call compile_rule,$(BUILD)/host/bench,tests/bench,$$(CC),$$(host_FLAGS),-Itests/unit,))
$(eval $(call host_program,$(BENCH_BIN),$(BUILD)/host/bench/bench_core.o $(host_SUPPORT_OBJS) $(host_LIB),host,-lm))

.PHONY: bench
bench:
	bash tools/deps.sh
	$(MAKE) --no-print-directory build $(BENCH_BIN)
	python3 tools/bench.py --bin $(BENCH_BIN) --out $(BUILD)/bench
	$(MAKE) --no-print-directory qemu-bench
	@if [ -f host/parablend/dev/bench.py ]; then $(PY) -m parablend bench; fi
	$(PY) -m parablend busload
	PB_VCAN_TIMEOUT=900 bash tools/with-vcan.sh -- $(PY) -m parablend.dev.bench_can --fw $(FW_BIN)
	@bash tools/size-table.sh $(SIZE_SPECS)
