/// @file cortexm_basepri.h
/// The tick lock of port.h (tick_lock / tick_unlock, app.h C17) on an
/// ARMv7-M core: BASEPRI masks every interrupt at the tick's priority and
/// below while the planning context handles one frame, and leaves the
/// higher-priority ones (CAN RX) running. Shared by the boards that need it
/// (ports/stm32f4, and the check-rt image of tests/qemu), so the lock is
/// written once. ARMv6-M (Cortex-M0+) has no BASEPRI.
#ifndef PARABLEND_CORTEXM_BASEPRI_H
#define PARABLEND_CORTEXM_BASEPRI_H

#include <stdint.h>

/// Masks interrupts of priority value >= @p prio (0 unmasks all). The
/// "memory" clobber keeps the compiler from moving accesses to the shared
/// state across the lock.
static inline void pb_cm_basepri_set(uint32_t prio)
{
    __asm__ volatile("msr basepri, %0" ::"r"(prio) : "memory");
}

#endif
