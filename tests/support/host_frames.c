/// Host-side frames shared by the tests: see host_frames.h.
#include "host_frames.h"

#include <string.h>

#include "parablend_can.h"

int pb_host_config_item(uint8_t d[8], uint8_t item, float f, uint32_t u, uint16_t session)
{
    struct parablend_can_config_t m;
    memset(&m, 0, sizeof m);
    m.item = item;
    m.commit_version = (uint8_t)u;
    m.session = session;
    m.ratio = f;
    m.rate_hz = m.min_ramp_ticks = m.hb_timeout_ms = m.telemetry_every = u;
    m.vmax1 = m.vmax2 = m.vmax3 = m.vmax4 = f;
    m.amax1 = m.amax2 = m.amax3 = m.amax4 = f;
    m.jmax1 = m.jmax2 = m.jmax3 = m.jmax4 = f;
    m.qmin1 = m.qmin2 = m.qmin3 = m.qmin4 = f;
    m.qmax1 = m.qmax2 = m.qmax3 = m.qmax4 = f;
    return parablend_can_config_pack(d, &m, 8u);
}

int pb_host_waypoint_part(uint8_t d[8], uint8_t part, uint16_t seq, const int32_t q[4], uint16_t speed)
{
    struct parablend_can_waypoint_t m;
    memset(&m, 0, sizeof m);
    m.part = part;
    m.seq = seq;
    m.q1 = q[0];
    m.q2 = q[1];
    m.q3 = q[2];
    m.q4 = q[3];
    m.speed = speed;
    return parablend_can_waypoint_pack(d, &m, 8u);
}
