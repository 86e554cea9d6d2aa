/// C start-up of the QEMU test images (tests/qemu), entered from pbq_reset
/// (startup.S): copies .data, clears .bss, paints the stack, opens the
/// semihosting stdio of newlib's rdimon, runs main() and exits with its
/// status (SYS_EXIT: QEMU's exit status).
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "pbq_harness.h"

extern uint32_t _sidata[], _sdata[], _edata[], _sbss[], _ebss[], _estack[];

/* newlib: the rdimon semihosting file handles, the init/fini arrays. */
void initialise_monitor_handles(void);
void __libc_init_array(void);
void _init(void);
void _fini(void);
void pbq_start(void);
void pbq_fault(void);
/* IRQ 8, 9 and 10 (CMSDK TIMER0, TIMER1, DUALTIMER): a fault, unless an image
 * defines them (rt_main.c). */
void pbq_timer0_irq(void) __attribute__((weak, alias("pbq_fault")));
void pbq_timer1_irq(void) __attribute__((weak, alias("pbq_fault")));
void pbq_dualtimer_irq(void) __attribute__((weak, alias("pbq_fault")));
int main(void);

/* Called by __libc_init_array / __libc_fini_array; nothing to do here. */
void _init(void) {}
void _fini(void) {}

/// Semihosting call (BKPT 0xAB on M-profile): op in r0, argument in r1.
static uint32_t semihost(uint32_t op, const void *arg)
{
    register uint32_t r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

#define SYS_WRITE0 0x04u
#define SYS_GET_CMDLINE 0x15u
#define SYS_EXIT 0x18u
#define ADP_STOPPED_RUNTIME_ERROR 0x20023u

void pbq_fault(void)
{
    uint32_t ipsr;
    __asm__ volatile("mrs %0, ipsr" : "=r"(ipsr));
    static char msg[] = "pbq: fault, exception 00\n";
    msg[22] = (char)('0' + (ipsr / 10u) % 10u);
    msg[23] = (char)('0' + ipsr % 10u);
    (void)semihost(SYS_WRITE0, msg);
    (void)semihost(SYS_EXIT, (const void *)(uintptr_t)ADP_STOPPED_RUNTIME_ERROR);
    for (;;) {
    }
}

int pbq_cmdline(char *buf, size_t len)
{
    uint32_t block[2];
    block[0] = (uint32_t)(uintptr_t)buf;
    block[1] = (uint32_t)len;
    if (semihost(SYS_GET_CMDLINE, block) != 0u) {
        buf[0] = '\0';
        return -1;
    }
    return 0;
}

/* Stack painting: the lowest PBQ_STACK_PAINT bytes below the top of RAM
 * that the start-up has not used yet are filled with a pattern, so that
 * pbq_stack_low() can tell the deepest point the stack reached. */
#define PBQ_STACK_PAINT 32768u
#define PBQ_PAINT 0xA5C3E1F0u

uint32_t *pbq_stack_floor(void)
{
    return (uint32_t *)((uintptr_t)_estack - PBQ_STACK_PAINT);
}

void __attribute__((noinline)) pbq_stack_paint(void)
{
    volatile uint32_t here = 0u;
    /* Up to 64 bytes below this function's own frame. */
    const uint32_t *top = (const uint32_t *)(uintptr_t)(((uintptr_t)&here - 64u) & ~(uintptr_t)3u);
    uint32_t *p = pbq_stack_floor();
    while (p < top) {
        *p++ = PBQ_PAINT;
    }
}

uintptr_t pbq_stack_low(void)
{
    const uint32_t *p = pbq_stack_floor();
    while (p < _estack && *p == PBQ_PAINT) {
        p++;
    }
    return (uintptr_t)p;
}

void pbq_start(void)
{
    uint32_t *src = _sidata;
    uint32_t *dst = _sdata;
    while (dst < _edata) {
        *dst++ = *src++;
    }
    for (dst = _sbss; dst < _ebss; dst++) {
        *dst = 0u;
    }
    pbq_stack_paint();
    initialise_monitor_handles();
    __libc_init_array();
    exit(main());
}
