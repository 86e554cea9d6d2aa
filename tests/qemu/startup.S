/* Vector table and reset entry of the QEMU test images (tests/qemu).
 *
 * Cortex-M: the core loads SP from word 0 and jumps to word 1 at reset. The
 * same table serves the Cortex-M4F build (mps2-an386) and the Cortex-M0+
 * build (ARMv6-M code, run on mps2-an385's Cortex-M3). Every exception but
 * reset goes to pbq_fault (startup.c), which reports it over semihosting and
 * exits with a failure status, so a fault never hangs the test.
 */
    .syntax unified
    .thumb

    .section .vectors, "a", %progbits
    .align 2
    .globl pbq_vector_table
pbq_vector_table:
    .word _estack           /* initial SP (top of RAM, linker script) */
    .word pbq_reset         /* Reset */
    .word pbq_fault         /* NMI */
    .word pbq_fault         /* HardFault */
    .word pbq_fault         /* MemManage (ARMv7-M) */
    .word pbq_fault         /* BusFault (ARMv7-M) */
    .word pbq_fault         /* UsageFault (ARMv7-M) */
    .word 0, 0, 0, 0        /* reserved */
    .word pbq_fault         /* SVCall */
    .word pbq_fault         /* DebugMonitor (ARMv7-M) */
    .word 0                 /* reserved */
    .word pbq_fault         /* PendSV */
    .word pbq_fault         /* SysTick */
    /* External interrupts 0..10: only the CMSDK timers of the MPS2 boards
     * (IRQ 8 TIMER0, IRQ 9 TIMER1, IRQ 10 DUALTIMER) may be used, by the check-rt image
     * (rt_main.c); the other images never enable an interrupt. */
    .rept 8
    .word pbq_fault
    .endr
    .word pbq_timer0_irq    /* IRQ 8: CMSDK APB TIMER0 (startup.c: weak, pbq_fault) */
    .word pbq_timer1_irq    /* IRQ 9: CMSDK APB TIMER1 (startup.c: weak, pbq_fault) */
    .word pbq_dualtimer_irq /* IRQ 10: CMSDK APB DUALTIMER (startup.c: weak, pbq_fault) */

    .text
    .align 1
    .thumb_func
    .globl pbq_reset
    .type pbq_reset, %function
pbq_reset:
#if defined(__ARM_FP)
    /* Hard-float build: grant CP10/CP11 full access in CPACR before any
     * floating-point instruction runs (the C code below may use them). */
    ldr r0, =0xE000ED88
    ldr r1, [r0]
    orr r1, r1, #(0xF << 20)
    str r1, [r0]
    dsb
    isb
#endif
    bl pbq_start            /* startup.c: .data, .bss, semihosting, main, exit */
1:  b 1b
    .size pbq_reset, . - pbq_reset
    .ltorg

/* void pbq_calib_loop(uint32_t n): exactly 2 n instructions in its loop (n > 0),
 * the bench's reference for the counter (main.c). */
    .align 1
    .thumb_func
    .globl pbq_calib_loop
    .type pbq_calib_loop, %function
pbq_calib_loop:
1:  subs r0, r0, #1
    bne 1b
    bx lr
    .size pbq_calib_loop, . - pbq_calib_loop

/* int pbq_stub_tick(pb_planner_t *, pb_setpoint_t *): PB_RUNNING in exactly
 * 2 instructions; main.c runs its tick loop around it to subtract the loop. */
    .align 1
    .thumb_func
    .globl pbq_stub_tick
    .type pbq_stub_tick, %function
pbq_stub_tick:
    movs r0, #0
    bx lr
    .size pbq_stub_tick, . - pbq_stub_tick
