/// The planning/tick handoff (handoff.h): rules H1-H5 are stated there.
#include "parablend/handoff.h"

#include <string.h>

void pb_ho_init(pb_handoff_t *h)
{
    memset(h, 0, sizeof *h);
    h->run_buf = (uint8_t)(PB_HO_BUFS - 1u); /* nothing runs: buffers 0 .. 2 are free */
}

pb_prep_t *pb_ho_claim(pb_handoff_t *h, int v)
{
    h->var_tag[v] = 0u;
    PB_BARRIER();
    const uint32_t run = h->run_buf;
    /* The buffers that are not the running one: REST first, then NEXT,
     * then NORMAL (H3). */
    uint32_t b = (uint32_t)(PB_HO_VARIANTS - 1 - v);
    if (b >= run) {
        b++;
    }
    h->var_buf[v] = (uint8_t)b;
    return &h->buf[b];
}

void pb_ho_publish(pb_handoff_t *h, int v, uint32_t seg, int rc)
{
    h->var_rc[v] = (int32_t)rc;
    PB_BARRIER(); /* H2: the buffer (and rc) before the tag */
    h->var_tag[v] = seg + 1u;
}

void pb_ho_alias(pb_handoff_t *h, int v, int same, uint32_t seg)
{
    h->var_tag[v] = 0u;
    PB_BARRIER();
    h->var_buf[v] = h->var_buf[same];
    pb_ho_publish(h, v, seg, h->var_rc[same]);
}

int pb_ho_has(const pb_handoff_t *h, int v, uint32_t seg)
{
    return h->var_tag[v] == seg + 1u;
}

void pb_ho_post(volatile uint32_t *req)
{
    PB_BARRIER(); /* H4: the payload before the request */
    *req = *req + 1u;
}

int pb_ho_pick(const pb_handoff_t *h, uint32_t seg, int rest_only, int *rc)
{
    *rc = 0;
    for (int v = rest_only ? PB_HO_REST : PB_HO_NORMAL; v < PB_HO_VARIANTS; v++) {
        if (h->var_tag[v] == seg + 1u) {
            PB_BARRIER(); /* H2: the tag before the buffer */
            *rc = (int)h->var_rc[v];
            return v;
        }
    }
    return -1;
}

const pb_prep_t *pb_ho_start(pb_handoff_t *h, int v, uint32_t seg)
{
    const uint8_t b = h->var_buf[v];
    h->run_buf = b;
    PB_BARRIER(); /* H3: run_buf before started */
    h->started = seg + 1u;
    return &h->buf[b];
}

void pb_ho_ack(volatile uint32_t *ack, uint32_t req)
{
    PB_BARRIER(); /* H4: the answer before the acknowledgement */
    *ack = req;
}

void pb_ho_write_begin(pb_handoff_t *h)
{
    h->sp_seq = h->sp_seq + 1u;
    PB_BARRIER();
}

void pb_ho_write_end(pb_handoff_t *h)
{
    PB_BARRIER();
    h->sp_seq = h->sp_seq + 1u;
}

uint32_t pb_ho_read_begin(const pb_handoff_t *h)
{
    const uint32_t seq = h->sp_seq;
    PB_BARRIER();
    return seq;
}

int pb_ho_read_ok(const pb_handoff_t *h, uint32_t seq)
{
    PB_BARRIER();
    return (seq & 1u) == 0u && h->sp_seq == seq;
}
