/// The setpoint rows of the QEMU images (main.c, rt_main.c): the tick in
/// decimal, then q, v, a of every joint as the hex of their float bits,
/// which tests/qemu/run_qemu.py reads back exactly.
#include <stdio.h>
#include <string.h>

#include "pbq_harness.h"

static char *put_hex(char *p, pb_real_t x)
{
    static const char digits[] = "0123456789abcdef";
    uint32_t w;
    memcpy(&w, &x, sizeof w);
    *p++ = ',';
    for (int s = 28; s >= 0; s -= 4) {
        *p++ = digits[(w >> (unsigned)s) & 0xFu];
    }
    return p;
}

void pbq_put_row(uint32_t tick, const pb_real_t *q, const pb_real_t *v, const pb_real_t *a)
{
    char line[16 + 3 * PB_JOINTS * 9 + 2];
    char *p = line + 10;
    char *d = p;
    do { /* the tick in decimal, written backwards from line + 10 */
        *--d = (char)('0' + tick % 10u);
        tick /= 10u;
    } while (tick != 0u);
    const size_t lead = (size_t)(p - d);
    memmove(line, d, lead);
    p = line + lead;
    for (int j = 0; j < PB_JOINTS; j++) {
        p = put_hex(p, q[j]);
    }
    for (int j = 0; j < PB_JOINTS; j++) {
        p = put_hex(p, v[j]);
    }
    for (int j = 0; j < PB_JOINTS; j++) {
        p = put_hex(p, a[j]);
    }
    *p++ = '\n';
    fwrite(line, 1, (size_t)(p - line), stdout);
}

