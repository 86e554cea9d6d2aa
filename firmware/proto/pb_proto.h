/// parablend CAN protocol glue (docs/protocol.md), hand-written, on top of the
/// codec that tools/gen-codec.sh generates from protocol/parablend.dbc
/// (parablend_can.h: frame ids, lengths, pack/unpack, value-table macros;
/// parablend_can_limits.h: each integer signal's raw range).
///
/// What is here is the part of the protocol that a DBC cannot say:
///  - identifiers for a run-time base (the DBC uses base 0x100);
///  - setpoint encoding with saturation (values outside a signal's range are
///    clamped to the range end and the frame's Sat bit is set);
///  - reassembly of a waypoint from its three parts, with the rules that keep
///    parts of different waypoints from being mixed up.
/// No heap, no globals; the caller owns every struct.
#ifndef PB_PROTO_H
#define PB_PROTO_H

#include <stddef.h>
#include <stdint.h>

#include "parablend/pb_error.h"
#include "parablend/planner.h"
#include "parablend_can.h"
#include "parablend_can_limits.h"

/// Protocol version (STATUS.ProtoVersion; hosts send it in CONTROL,
/// HEARTBEAT and CONFIG COMMIT). Equal to the DBC's ProtocolVersion attribute.
#define PB_PROTO_VERSION 2u
/// The protocol always carries four joints, whatever PB_JOINTS is.
#define PB_PROTO_JOINTS 4
/// Base identifier the DBC is written with.
#define PB_PROTO_DBC_BASE 0x100u
/// Identifiers per controller: base + 0x0 .. base + 0xF (0xD..0xF reserved).
#define PB_PROTO_ID_SPAN 0x10u
/// Allowed bases: multiples of 0x10 in [MIN, MAX] except 0x080, so that no
/// identifier of the block is 0x000, 0x080 or >= 0x700 (CANopen NMT, SYNC,
/// NMT error control / LSS).
#define PB_PROTO_BASE_MIN 0x010u
#define PB_PROTO_BASE_MAX 0x6F0u

/// Raw ranges of the setpoint signals, from the DBC through the generated
/// limits header (tools/gen-limits.py, run by tools/gen-codec.sh). The four
/// SETPOINT_Jn messages share one layout, so J1's ranges serve all of them;
/// tests/unit/proto/test_proto.c checks every Jn against the generated
/// *_is_in_range functions.
#define PB_PROTO_POS_RAW_MIN PARABLEND_CAN_SETPOINT_J1_POS_RAW_MIN
#define PB_PROTO_POS_RAW_MAX PARABLEND_CAN_SETPOINT_J1_POS_RAW_MAX
#define PB_PROTO_VEL_RAW_MIN PARABLEND_CAN_SETPOINT_J1_VEL_RAW_MIN
#define PB_PROTO_VEL_RAW_MAX PARABLEND_CAN_SETPOINT_J1_VEL_RAW_MAX
#define PB_PROTO_ACC_RAW_MIN PARABLEND_CAN_SETPOINT_J1_ACC_RAW_MIN
#define PB_PROTO_ACC_RAW_MAX PARABLEND_CAN_SETPOINT_J1_ACC_RAW_MAX

/// 1 if base is an allowed base identifier, else 0.
int pb_proto_base_ok(uint32_t base);

/// The identifier of a message for a controller with this base:
/// dbc_frame_id (a PARABLEND_CAN_*_FRAME_ID) - 0x100 + base.
uint32_t pb_proto_id(uint32_t base, uint32_t dbc_frame_id);

/// The inverse: the DBC frame id (PARABLEND_CAN_*_FRAME_ID, or a reserved
/// 0x10D..0x10F) of a received 11-bit identifier, or 0 if it lies outside
/// this controller's block.
uint32_t pb_proto_dbc_id(uint32_t base, uint32_t can_id);

/// The raw contents of one joint's SETPOINT_Jn frame.
typedef struct {
    uint8_t tick_tag;  ///< tick mod 8
    uint8_t sat;       ///< 1 if pos, vel or acc was saturated
    int32_t pos, vel, acc;
} pb_proto_sp_joint_t;

/// Encodes one joint and packs SETPOINT_J<joint> (joint 1..4)
/// into data[8]. A value that does not round into its signal's range
/// (beyond the DBC's [min|max] by more than half an LSB), or NaN, is
/// saturated: sent as the range end (NaN as 0) with Sat = 1. Values are
/// converted with the generated float codec (round to nearest). Returns the
/// Sat bit (0/1), or PB_ERR_ARG for a bad joint index.
int pb_proto_pack_sp_joint(uint32_t tick, int joint, float q_deg, float v_deg_s, float a_deg_s2,
                           uint8_t data[8]);

/// Unpacks SETPOINT_J<joint> (joint 1..4, len must be 8). 0 or PB_ERR_ARG.
int pb_proto_unpack_sp_joint(int joint, const uint8_t *data, size_t len, pb_proto_sp_joint_t *out);

#if PB_JOINTS == PB_PROTO_JOINTS
/// Packs the four setpoint frames of one tick, data[j] = SETPOINT_J<j+1>.
/// Returns a mask of the saturated joints (bit j = joint j+1).
unsigned pb_proto_pack_setpoint(const pb_setpoint_t *sp, uint8_t data[PB_PROTO_JOINTS][8]);
#endif

/// A waypoint as it arrives: raw values of the three WAYPOINT parts.
typedef struct {
    uint16_t seq;
    int32_t q_raw[PB_PROTO_JOINTS];  ///< 1e-4 deg
    uint16_t speed_raw;              ///< 0.01 deg/s, 0 = none
} pb_proto_waypoint_t;

/// Reassembly state of one controller: at most one waypoint in progress.
typedef struct {
    pb_proto_waypoint_t wp;
    uint8_t next_part;  ///< part expected next: 0 = none in progress
} pb_proto_wp_asm_t;

/// pb_proto_wp_feed() results (a refusal returns PB_ERR_PROTO_REJECT).
enum {
    PB_PROTO_WP_PART = 0,  ///< part accepted, waypoint not complete yet
    PB_PROTO_WP_DONE = 1   ///< part 2 accepted: *out holds the waypoint
};

void pb_proto_wp_asm_init(pb_proto_wp_asm_t *a);

/// Feeds one received WAYPOINT frame. Rules (docs/protocol.md):
///  - the length must be 8, else BAD_LENGTH (Info = 8);
///  - Part 3 is UNKNOWN_VALUE;
///  - Part 0 opens a waypoint when none is in progress; Parts 1 and 2 must
///    follow in order with the same Seq; anything else is PART_ORDER
///    (Info = the part expected), which also drops the waypoint in
///    progress. The first two refusals leave it alone: such a frame is no
///    part of any waypoint (another node's, issue 14), so it cannot mix
///    two waypoints, and dropping ours for it would break our stream. On a refusal the
/// return value is PB_ERR_PROTO_REJECT and rej gets Reason, Selector (= Part, 0 for a
/// short frame), Seq and Info (RejectedId is left to the caller); *out is
/// untouched unless PB_PROTO_WP_DONE. Seq order, limits, state and free
/// slots are checked by the caller on the complete waypoint.
int pb_proto_wp_feed(pb_proto_wp_asm_t *a, const uint8_t *data, size_t len, pb_proto_waypoint_t *out,
                     struct parablend_can_reject_t *rej);

#if PB_JOINTS == PB_PROTO_JOINTS
/// Physical values for pb_push(), decoded with the generated (float) codec.
void pb_proto_to_waypoint(const pb_proto_waypoint_t *in, pb_waypoint_t *out);
#endif

#endif
