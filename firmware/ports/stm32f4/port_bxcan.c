/// bxCAN1 driver of the STM32F4 port: pb_port_t over CAN1 on PA11 (RX) /
/// PA12 (TX), AF9 (port_stm32f4.h has the behaviour, stm32f4_calc.c the
/// bit-timing arithmetic). RM0390 chapter 30 (bxCAN): 30.4 "bxCAN
/// operating modes" (init / normal, INRQ/INAK), 30.7.4 "Identifier
/// filtering" (32-bit mask mode), 30.7.1 "Transmission handling", 30.7.3
/// "Reception handling", 30.7.6 "Error management" (TEC/REC, bus-off,
/// ABOM), 30.8 "bxCAN interrupts".
#include "port_stm32f4.h"
#include "stm32f4_regs.h"

#include <stddef.h>

#define PB_STM_CAN_BITRATE  1000000u
#define PB_STM_CAN_SP       875u    /* target sample point, per mille */
#define PB_STM_CAN_SJW_MAX  4u
#define PB_STM_CAN_WAIT     1000000u

#if (PB_STM_RX_RING & (PB_STM_RX_RING - 1u)) != 0u || PB_STM_RX_RING < 2u
#error "PB_STM_RX_RING must be a power of two"
#endif

/* Keeps the compiler from moving ring accesses across the index update;
 * one core, so no barrier instruction is needed. */
#define PB_COMPILER_BARRIER() __asm__ volatile("" ::: "memory")

static void sat_inc(uint32_t *c)
{
    if (*c < 0xFFFFFFFFu) (*c)++;
}

/* The counters the interrupts write (read by the app's context). */
static void sat_inc_v(volatile uint32_t *c)
{
    const uint32_t v = *c;
    if (v < 0xFFFFFFFFu) *c = v + 1u;
}

static int wait_bits(const pb_reg_t *reg, uint32_t mask, uint32_t want)
{
    for (uint32_t i = 0; i < PB_STM_CAN_WAIT; i++) {
        if ((*reg & mask) == want) return 0;
    }
    return -1;
}

static void pins_init(void)
{
    pb_gpio_t *const g = PB_GPIOA;
    PB_RCC->AHB1ENR |= RCC_AHB1ENR_GPIOAEN;
    (void)PB_RCC->AHB1ENR;
    /* PA11, PA12: alternate function 9 (CAN1), high speed; pull-up on RX so
     * an unconnected transceiver reads recessive. */
    g->AFR[1] = (g->AFR[1] & ~((0xFu << 12) | (0xFu << 16))) | (9u << 12) | (9u << 16);
    g->OSPEEDR = (g->OSPEEDR & ~((3u << 22) | (3u << 24))) | (GPIO_SPEED_HIGH << 22) | (GPIO_SPEED_HIGH << 24);
    g->PUPDR = (g->PUPDR & ~((3u << 22) | (3u << 24))) | (GPIO_PUPD_UP << 22);
    g->OTYPER &= ~((1u << 11) | (1u << 12));
    g->MODER = (g->MODER & ~((3u << 22) | (3u << 24))) | (GPIO_MODE_AF << 22) | (GPIO_MODE_AF << 24);
}

int pb_stm_can_init(pb_stm_can_t *c, uint32_t base)
{
    /* Zero the state field by field (no memset of volatile members). */
    c->base = base;
    c->head = c->tail = 0u;
    c->rx_drops = c->bus_offs = 0u;
    c->rx_drops_seen = c->bus_offs_seen = 0u;
    c->running = 0u;
    c->tx_frames = c->tx_busy = c->tx_link = c->tx_aborted = c->tx_errors = c->rx_frames = 0u;

    pins_init();
    PB_RCC->APB1ENR |= RCC_APB1ENR_CAN1EN;
    (void)PB_RCC->APB1ENR;

    pb_can_t *const can = PB_CAN1;
    /* Leave sleep, enter init mode. */
    can->MCR = (can->MCR & ~CAN_MCR_SLEEP) | CAN_MCR_INRQ;
    if (wait_bits(&can->MSR, CAN_MSR_INAK | CAN_MSR_SLAK, CAN_MSR_INAK) != 0) return -1;

    /* Request-order transmission (TXFP), automatic bus-off recovery (ABOM),
     * automatic retransmission (NART = 0), FIFO overwrite on overrun, frozen
     * while a debugger halts the core (DBF). */
    can->MCR = CAN_MCR_INRQ | CAN_MCR_TXFP | CAN_MCR_ABOM | CAN_MCR_DBF;

    pb_stm_can_timing_t bt;
    if (pb_stm_can_timing(PB_STM_PCLK1_HZ, PB_STM_CAN_BITRATE, PB_STM_CAN_SP, PB_STM_CAN_SJW_MAX, &bt) != 0)
        return -1;
    can->BTR = pb_stm_can_btr(&bt);  /* 0x011B0002: BRP 3, BS1 12, BS2 2, SJW 2 */

    /* Filter bank 0: one 32-bit mask filter, to FIFO 0. The identifier word
     * has STID in [31:21], IDE bit 2, RTR bit 1: the mask compares the
     * block's 7 upper id bits and requires IDE = RTR = 0 (standard data
     * frames only), i.e. id & 0x7F0 == base. */
    can->FMR |= CAN_FMR_FINIT;
    can->FA1R &= ~1u;
    can->FS1R |= 1u;
    can->FM1R &= ~1u;
    can->FFA1R &= ~1u;
    can->FB[0].FR1 = (base & 0x7F0u) << CAN_IR_STID_Pos;
    can->FB[0].FR2 = (0x7F0u << CAN_IR_STID_Pos) | CAN_IR_IDE | CAN_IR_RTR;
    can->FA1R |= 1u;
    can->FMR &= ~CAN_FMR_FINIT;

    can->IER = CAN_IER_FMPIE0 | CAN_IER_FOVIE0 | CAN_IER_BOFIE | CAN_IER_ERRIE;

    /* Normal mode: INAK clears once the controller has seen 11 recessive
     * bits on RX. If it has not yet (bus held dominant), the hardware keeps
     * trying; can_send says ELINK until then. */
    can->MCR &= ~CAN_MCR_INRQ;
    if (wait_bits(&can->MSR, CAN_MSR_INAK, 0u) != 0) return -1;
    c->running = 1u;
    return 0;
}

static int stm_send(void *ctx, uint32_t id, const uint8_t *data, uint8_t len)
{
    pb_stm_can_t *const c = ctx;
    pb_can_t *const can = PB_CAN1;
    if (c == NULL || id > 0x7FFu || len > 8u || (len > 0u && data == NULL)) {
        if (c != NULL) sat_inc(&c->tx_errors);
        return -PB_PORT_EIO;
    }
    const uint32_t esr = can->ESR;
    if ((esr & CAN_ESR_BOFF) != 0u) {
        sat_inc(&c->tx_errors);
        return -PB_PORT_EIO;
    }
    if ((can->MSR & CAN_MSR_INAK) != 0u) {  /* not (yet) synchronised to the bus */
        sat_inc(&c->tx_link);
        return -PB_PORT_ELINK;
    }
    c->running = 1u;
    const uint32_t tsr = can->TSR;
    if ((tsr & CAN_TSR_TME_ALL) == 0u) {
        if ((esr >> CAN_ESR_TEC_Pos & 0xFFu) > 127u) {
            /* Transmit error passive with every mailbox pending: nobody
             * acknowledges (unplugged, no other node). Drop the stale frames
             * so none goes out late when the bus is back (port.h). */
            can->TSR = CAN_TSR_ABRQ(0u) | CAN_TSR_ABRQ(1u) | CAN_TSR_ABRQ(2u);
            c->tx_aborted = c->tx_aborted > 0xFFFFFFFCu ? 0xFFFFFFFFu : c->tx_aborted + 3u;
            sat_inc(&c->tx_link);
            return -PB_PORT_ELINK;
        }
        sat_inc(&c->tx_busy);
        return -PB_PORT_EBUSY;
    }
    uint32_t mb = 0u;
    while ((tsr & CAN_TSR_TME(mb)) == 0u) mb++;
    uint8_t b[8] = {0, 0, 0, 0, 0, 0, 0, 0};
    for (uint8_t i = 0; i < len; i++) b[i] = data[i];
    pb_can_txmb_t *const m = &can->TX[mb];
    m->TDTR = len;
    m->TDLR = (uint32_t)b[0] | (uint32_t)b[1] << 8 | (uint32_t)b[2] << 16 | (uint32_t)b[3] << 24;
    m->TDHR = (uint32_t)b[4] | (uint32_t)b[5] << 8 | (uint32_t)b[6] << 16 | (uint32_t)b[7] << 24;
    m->TIR = (id << CAN_IR_STID_Pos) | CAN_TIR_TXRQ;
    sat_inc(&c->tx_frames);
    return 0;
}

static int stm_recv(void *ctx, uint32_t *id, uint8_t data[8], uint8_t *len)
{
    pb_stm_can_t *const c = ctx;
    if (c == NULL || id == NULL || data == NULL || len == NULL) return -PB_PORT_EIO;
    /* Re-arm the bus-off interrupt once the controller has recovered. */
    pb_can_t *const can = PB_CAN1;
    if ((can->IER & CAN_IER_BOFIE) == 0u && (can->ESR & CAN_ESR_BOFF) == 0u) can->IER |= CAN_IER_BOFIE;

    const uint32_t boffs = c->bus_offs;
    if (boffs != c->bus_offs_seen) {
        c->bus_offs_seen = boffs;
        return -PB_PORT_EIO;
    }
    const uint32_t drops = c->rx_drops;
    if (drops != c->rx_drops_seen) {
        c->rx_drops_seen = drops;
        return -PB_PORT_EOVERFLOW;
    }
    const uint32_t tail = c->tail;
    if (c->head == tail) return 0;
    PB_COMPILER_BARRIER();
    const pb_stm_frame_t *const f = &c->ring[tail & (PB_STM_RX_RING - 1u)];
    *id = f->id;
    *len = f->len;
    for (unsigned i = 0; i < 8u; i++) data[i] = f->data[i];
    PB_COMPILER_BARRIER();
    c->tail = tail + 1u;
    return 1;
}

void pb_stm_can_rx0_isr(pb_stm_can_t *c)
{
    pb_can_t *const can = PB_CAN1;
    while ((can->RF0R & CAN_RFR_FMP_Msk) != 0u) {
        const uint32_t rir = can->RX[0].RIR, rdtr = can->RX[0].RDTR;
        const uint32_t lo = can->RX[0].RDLR, hi = can->RX[0].RDHR;
        can->RF0R = CAN_RFR_RFOM;  /* release the output mailbox */
        if ((rir & (CAN_IR_IDE | CAN_IR_RTR)) != 0u) continue;  /* the filter keeps these out */
        const uint32_t head = c->head;
        if (head - c->tail >= PB_STM_RX_RING) {
            sat_inc_v(&c->rx_drops);
            continue;
        }
        pb_stm_frame_t *const f = &c->ring[head & (PB_STM_RX_RING - 1u)];
        f->id = rir >> CAN_IR_STID_Pos;
        const uint32_t dlc = rdtr & 0xFu;
        f->len = (uint8_t)(dlc > 8u ? 8u : dlc);
        for (unsigned i = 0; i < 4u; i++) {
            f->data[i] = (uint8_t)(lo >> (8u * i));
            f->data[4u + i] = (uint8_t)(hi >> (8u * i));
        }
        for (unsigned i = f->len; i < 8u; i++) f->data[i] = 0u;
        PB_COMPILER_BARRIER();
        c->head = head + 1u;
        sat_inc(&c->rx_frames);
    }
    if ((can->RF0R & CAN_RFR_FOVR) != 0u) {  /* the 3-frame hardware FIFO overran */
        can->RF0R = CAN_RFR_FOVR;
        sat_inc_v(&c->rx_drops);
    }
}

void pb_stm_can_sce_isr(pb_stm_can_t *c)
{
    pb_can_t *const can = PB_CAN1;
    if ((can->ESR & CAN_ESR_BOFF) != 0u) {
        sat_inc_v(&c->bus_offs);
        /* Off until recovery (stm_recv re-arms it): one count per bus-off. */
        can->IER &= ~CAN_IER_BOFIE;
    }
    can->MSR = CAN_MSR_ERRI;  /* rc_w1 */
}

void pb_stm_can_port(pb_stm_can_t *c, pb_port_t *port)
{
    port->ctx = c;
    port->can_send = stm_send;
    port->can_recv = stm_recv;
    port->now_us = pb_stm_now_us;
    port->can_flush = NULL; /* can_send hands each frame over at once */
    port->tick_lock = NULL; /* main.c sets them: it owns the priorities */
    port->tick_unlock = NULL;
}
