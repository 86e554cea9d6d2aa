/// Services of the QEMU test images: start-up (tests/qemu/startup.c) and the
/// setpoint rows (tests/qemu/pbq_rows.c).
#ifndef PBQ_HARNESS_H
#define PBQ_HARNESS_H

#include <stddef.h>
#include <stdint.h>

#include "parablend/pb_config.h"

/// The semihosting command line (SYS_GET_CMDLINE: the program name, then
/// QEMU's `-semihosting-config arg=...` words); 0, or -1 with buf = "".
int pbq_cmdline(char *buf, size_t len);

/// Stack painting: fill the stack's unused lowest part (32 kB above the
/// floor, up to just below the caller's frame) with a pattern;
/// pbq_stack_low() then gives the lowest address the stack has reached since.
void pbq_stack_paint(void);
uintptr_t pbq_stack_low(void);
uint32_t *pbq_stack_floor(void);

/// One setpoint row on stdout (pbq_rows.c): "tick,q1..,v1..,a1.." with
/// every value as the 8 hex digits of its float bits.
void pbq_put_row(uint32_t tick, const pb_real_t *q, const pb_real_t *v, const pb_real_t *a);

#endif
