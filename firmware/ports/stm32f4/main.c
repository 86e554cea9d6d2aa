/// parablend-stm32f4: the CAN device application (parablend/app.h) on a
/// Nucleo-F446RE, the same firmware/app as the Linux port's parablend-fw,
/// with this folder as the port (port_stm32f4.h).
///
/// Boots with CAN base PB_STM_CAN_BASE (0x100 unless built with
/// STM32F4_CAN_BASE=..., docs/stm32f4.md) and the servo timer at 1000 Hz,
/// which then follows the committed RateHz (like parablend-fw without
/// --rate). Everything happens in interrupts, the tick above the rest
/// (issue 13, app.h C17, docs/stm32f4.md):
///
///   priority 0x20  TIM2      the tick context: one wake-up of the servo
///                            timer, pb_app_on_timer (timing, a tick per
///                            expiration: the setpoints), then pends PendSV
///   priority 0x40  CAN1_RX0  FIFO 0 -> ring, then pends PendSV
///                  CAN1_SCE  bus-off latch, then pends PendSV
///   priority 0xF0  PendSV    the planning context: pb_app_poll (frames,
///                            pushes, plans; lockstep SYNCs are answered at
///                            once), the lowest priority
///
/// TIM2 preempts the poll anywhere but where the poll holds it off
/// (tick_lock: BASEPRI at TIM2's priority) while it works on one frame's
/// app state; planner calls run unmasked, lock-free with the tick
/// (handoff.h). The main loop sleeps (WFI) and drives
/// the LED LD2 (PA5): on while RUNNING/STOPPING, a 1 Hz blink otherwise,
/// 5 Hz when FAULTED, steady fast 10 Hz if CAN1 did not start. No heap.
#include "cortexm_basepri.h"
#include "parablend/app.h"
#include "port_stm32f4.h"
#include "stm32f4_regs.h"

#ifndef PB_STM_CAN_BASE
#define PB_STM_CAN_BASE 0x100u
#endif
/* docs/protocol.md section 2: a multiple of 0x10 in 0x010..0x6F0, not 0x080
 * (pb_proto_base_ok() checks it again at boot). */
#if (PB_STM_CAN_BASE & 0xFu) != 0u || PB_STM_CAN_BASE < 0x010u || PB_STM_CAN_BASE > 0x6F0u || PB_STM_CAN_BASE == 0x080u
#error "PB_STM_CAN_BASE (STM32F4_CAN_BASE): a multiple of 0x10 in 0x010..0x6F0, not 0x080"
#endif
#define PB_STM_BOOT_RATE_HZ 1000u

#define PB_PRIO_TICK 0x20u /* TIM2: the highest of the application */
#define PB_PRIO_CAN 0x40u
#define PB_PRIO_PLAN 0xF0u /* PendSV: the lowest */

/* State shared with the handlers: the port's owner is this file. */
static pb_stm_can_t g_can;
static pb_stm_tick_t g_tick;
static pb_app_t g_app;
static volatile uint8_t g_app_up;
static int g_clock_src;

void CAN1_RX0_IRQHandler(void)
{
    pb_stm_can_rx0_isr(&g_can);
    PB_SCB->ICSR = SCB_ICSR_PENDSVSET;
}

void CAN1_SCE_IRQHandler(void)
{
    pb_stm_can_sce_isr(&g_can);
    PB_SCB->ICSR = SCB_ICSR_PENDSVSET;
}

void PendSV_Handler(void)
{
    if (g_app_up) (void)pb_app_poll(&g_app);
}

void TIM2_IRQHandler(void)
{
    uint32_t lat_us = 0u;
    const uint32_t n = pb_stm_tick_begin(&g_tick, &lat_us);
    if (n == 0u || !g_app_up) return;
    (void)pb_app_on_timer(&g_app, n, lat_us);
    /* Follow the committed RateHz (CONFIG is refused while moving). */
    if (pb_app_rate_hz(&g_app) != g_tick.rate_hz)
        (void)pb_stm_tick_set_rate(&g_tick, pb_app_rate_hz(&g_app));
    pb_stm_tick_end(&g_tick);
    /* The planning context runs after the tick: the next segment is planned
     * before the running one ends (planner.h T2), the heartbeat checked. */
    PB_SCB->ICSR = SCB_ICSR_PENDSVSET;
}

/* tick_lock/tick_unlock (port.h): BASEPRI masks TIM2 and everything below
 * it while the poll holds them (one frame's handling, app.h C17). */
static void stm_tick_lock(void *ctx)
{
    (void)ctx;
    pb_cm_basepri_set(PB_PRIO_TICK);
}

static void stm_tick_unlock(void *ctx)
{
    (void)ctx;
    pb_cm_basepri_set(0u);
}

static void led_init(void)
{
    PB_RCC->AHB1ENR |= RCC_AHB1ENR_GPIOAEN;
    (void)PB_RCC->AHB1ENR;
    PB_GPIOA->MODER = (PB_GPIOA->MODER & ~(3u << 10)) | (GPIO_MODE_OUT << 10);
}

static void led_set(int on)
{
    PB_GPIOA->BSRR = on ? (1u << 5) : (1u << (5 + 16));
}

/// Blinks with half-period half_us on the microsecond clock.
static int blink(uint32_t half_us)
{
    return (int)((pb_stm_now_us(0) / half_us) & 1u);
}

int main(void)
{
    g_clock_src = pb_stm_clock_init();
    led_init();
    pb_stm_us_init();

    const int can_ok = pb_stm_can_init(&g_can, PB_STM_CAN_BASE) == 0;
    pb_port_t port;
    pb_stm_can_port(&g_can, &port);
    port.tick_lock = stm_tick_lock;
    port.tick_unlock = stm_tick_unlock;
    if (pb_app_init(&g_app, &port, PB_STM_CAN_BASE) != PB_OK) {
        for (;;) led_set(blink(50000u));  /* bad build-time base */
    }
    g_app_up = 1u;
    (void)pb_stm_tick_init(&g_tick, PB_STM_BOOT_RATE_HZ);

    /* PendSV at the lowest priority (SHPR3 [23:16]); then the IRQs. */
    PB_SCB->SHPR[2] = (PB_SCB->SHPR[2] & ~(0xFFu << SCB_SHPR3_PENDSV_Pos)) | (PB_PRIO_PLAN << SCB_SHPR3_PENDSV_Pos);
    pb_nvic_enable(PB_IRQ_CAN1_RX0, PB_PRIO_CAN);
    pb_nvic_enable(PB_IRQ_CAN1_SCE, PB_PRIO_CAN);
    pb_nvic_enable(PB_IRQ_TIM2, PB_PRIO_TICK);

    for (;;) {
        __asm__ volatile("wfi" ::: "memory");  /* g_app is re-read after it */
        const int st = pb_app_state(&g_app);
        if (!can_ok && !g_can.running)
            led_set(blink(50000u));
        else if (st == PARABLEND_CAN_STATUS_STATE_RUNNING_CHOICE || st == PARABLEND_CAN_STATUS_STATE_STOPPING_CHOICE)
            led_set(1);
        else if (st == PARABLEND_CAN_STATUS_STATE_FAULTED_CHOICE)
            led_set(blink(100000u));
        else
            led_set(blink(500000u));
    }
}
