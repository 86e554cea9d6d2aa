/// The shared fake port (fake_port.h): the three pb_port_t callbacks over
/// an in-memory RX queue and TX log, with injected faults.
#include "fake_port.h"

#include <stddef.h>
#include <string.h>

static int fake_send(void *ctx, uint32_t id, const uint8_t *data, uint8_t len)
{
    pb_fake_port_t *f = ctx;
    f->sends++;
    if (f->on_send != NULL) {
        f->on_send(f->user, id, data, len);
    }
    const uint32_t off = id - f->base;
    if (f->eio_after > 0u && --f->eio_after == 0u) {
        return -PB_PORT_EIO;
    }
    if ((f->busy_mask & 0x80u) || (off >= 2u && off <= 8u && (f->busy_mask & (1u << (off - 2u))))) {
        return -PB_PORT_EBUSY;
    }
    if (f->link_down) {
        return -PB_PORT_ELINK;
    }
    if (f->tx != NULL) {
        if (f->tx_n >= f->tx_cap) {
            f->tx_lost++; /* the log is full: the test checks tx_lost == 0 */
            return 0;
        }
        pb_fake_frame_t *fr = &f->tx[f->tx_n++];
        fr->id = id;
        fr->len = len;
        memset(fr->d, 0, sizeof fr->d);
        memcpy(fr->d, data, len > 8u ? 8u : len);
    }
    return 0;
}

static int fake_recv(void *ctx, uint32_t *id, uint8_t data[8], uint8_t *len)
{
    pb_fake_port_t *f = ctx;
    f->recvs++;
    if (f->overflow_next > 0u) {
        f->overflow_next--;
        return -PB_PORT_EOVERFLOW;
    }
    if (f->rx_n == 0u) {
        return 0;
    }
    const pb_fake_frame_t *fr = &f->rx[f->rx_head];
    *id = fr->id;
    *len = fr->len;
    memcpy(data, fr->d, 8);
    f->rx_head = (f->rx_head + 1u) % f->rx_cap;
    f->rx_n--;
    return 1;
}

static uint32_t fake_now(void *ctx)
{
    return ((const pb_fake_port_t *)ctx)->now_us;
}

void pb_fake_init(pb_fake_port_t *f, uint32_t base, unsigned rx_cap, pb_fake_frame_t *tx, unsigned tx_cap)
{
    memset(f, 0, sizeof *f);
    f->base = base;
    f->rx_cap = (rx_cap == 0u || rx_cap > PB_FAKE_RX_MAX) ? PB_FAKE_RX_MAX : rx_cap;
    f->tx = tx;
    f->tx_cap = tx != NULL ? tx_cap : 0u;
}

void pb_fake_port(pb_fake_port_t *f, pb_port_t *port, int with_clock)
{
    port->ctx = f;
    port->can_send = fake_send;
    port->can_recv = fake_recv;
    port->now_us = with_clock ? fake_now : NULL;
    port->can_flush = NULL; /* can_send hands each frame over at once */
    port->tick_lock = NULL; /* one context (a test sets its own, tests/qemu/rt) */
    port->tick_unlock = NULL;
}

int pb_fake_host_send(pb_fake_port_t *f, uint32_t id, const uint8_t *d, uint8_t len)
{
    if (f->rx_n >= f->rx_cap) {
        return -1;
    }
    pb_fake_frame_t *fr = &f->rx[(f->rx_head + f->rx_n) % f->rx_cap];
    fr->id = id & 0x7FFu;
    fr->len = len;
    memset(fr->d, 0, sizeof fr->d);
    if (d != NULL && len > 0u) {
        memcpy(fr->d, d, len > 8u ? 8u : len);
    }
    f->rx_n++;
    return 0;
}
