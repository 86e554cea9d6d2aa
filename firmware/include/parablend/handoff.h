/// parablend handoff: the lock-free single-producer single-consumer link
/// between the planning context (the producer: pb_push, pb_end_stream,
/// pb_stop, pb_quick_stop, pb_service) and the tick context (the consumer:
/// pb_tick), issue 13.
///
/// What crosses it:
///  - prepared segments: up to three variants of the NEXT segment (the one
///    after the running one), each fully prepared (piece.h: the profile
///    unpacked, the first piece built), so the tick that starts it only
///    selects a buffer. PB_HO_NORMAL is the segment planned with its full
///    lookahead (R1: P_{k+2} known, or the end of the stream), PB_HO_NEXT
///    the same segment planned seeing only P_{k+1} (a stream still open
///    that has not sent P_{k+2} yet, sync.h), PB_HO_REST planned to end at
///    rest (R5, and the controlled stop). Four buffers: the running segment
///    and the three variants of the next one;
///  - commands (stop, quick stop) as request counters the producer bumps and
///    the consumer acknowledges at a tick boundary;
///  - counters the consumer publishes (segments started, finished).
///
/// Rules (each one is what makes it safe without a lock):
///  (H1) Every field below is written by one side only: the producer's
///       fields by the planning context, the consumer's by the tick.
///  (H2) A variant is published by writing its tag (segment index + 1) AFTER
///       PB_BARRIER(); the consumer reads the tag, then PB_BARRIER(), then
///       the buffer. A buffer whose tag the consumer has read is never
///       written again by the producer until the consumer has published a
///       later `started` (H3): a segment never changes once started.
///  (H3) The consumer, starting segment k, writes run_buf, PB_BARRIER(),
///       then started = k + 1. The producer reads started, PB_BARRIER(),
///       then run_buf; from then on it writes only the two buffers that are
///       not run_buf, for segment k + 1. Tags are segment indices, which only
///       grow, so a stale variant (of k, say, published after the tick chose
///       the other one) can never be taken for k + 1.
///  (H4) A command is posted by writing its payload, PB_BARRIER(), then
///       req + 1; the consumer, at the start of a tick, sees req != ack,
///       reads the payload, answers in its own fields, PB_BARRIER(), then
///       ack = req. The producer writes no payload while req != ack.
///  (H5) Counters are uint32_t, read and written whole (one aligned word: a
///       single load or store on every target here), compared for equality
///       or by difference, so wrapping at 2^32 is harmless.
///
/// PB_BARRIER() is chosen per port at compile time (C99 has no atomics):
/// on Arm (Cortex-M) `dmb`, which orders the memory accesses of the CPU and
/// is the CMSIS __DMB(); with GCC/Clang elsewhere (Linux hosts, RISC-V)
/// __sync_synchronize(), a full hardware fence that is also a compiler
/// barrier; with another compiler the port supplies pb_port_barrier(). A
/// port may define its own PB_BARRIER before including this header
/// (-DPB_BARRIER=...). The shared fields are volatile so that the
/// compiler reloads them in a loop; the barrier orders them against the
/// non-volatile buffers.
///
/// Memory: 4 prepared buffers (pb_prep_t) and a handful of words; no heap.
/// Work: every function here is O(1).
#ifndef PARABLEND_HANDOFF_H
#define PARABLEND_HANDOFF_H

#include "parablend/piece.h"

#ifndef PB_BARRIER
#if defined(__arm__) && defined(__GNUC__)
#define PB_BARRIER() __asm__ volatile("dmb 0xF" ::: "memory")
#elif defined(__GNUC__)
#define PB_BARRIER() __sync_synchronize()
#else
/* Another compiler: the port supplies the fence as a function (which is a
 * compiler barrier too, being opaque). */
void pb_port_barrier(void);
#define PB_BARRIER() pb_port_barrier()
#endif
#endif

/// Variants of the next segment, in the order the tick prefers them.
enum { PB_HO_NORMAL = 0, PB_HO_NEXT = 1, PB_HO_REST = 2, PB_HO_VARIANTS = 3 };

/// Buffers: the running segment and the three variants of the next one.
#define PB_HO_BUFS 4u

/// A segment ready to run: every joint's pieces from its start, where it
/// ends (the waypoint, R3) and how long it takes.
typedef struct {
    pb_run_t run[PB_JOINTS];
    pb_real_t q_end_deg[PB_JOINTS];  ///< the waypoint it ends on (its last setpoint)
    uint32_t n_ticks;
    uint32_t tag;                    ///< the waypoint's tag (pb_waypoint_t)
} pb_prep_t;

typedef struct {
    pb_prep_t buf[PB_HO_BUFS];
    /* Producer's fields (planning context). */
    volatile uint32_t var_tag[PB_HO_VARIANTS]; ///< segment index + 1 of each variant; 0 none
    volatile int32_t var_rc[PB_HO_VARIANTS];   ///< PB_OK, or why that variant could not be planned
    volatile uint8_t var_buf[PB_HO_VARIANTS];  ///< buffer of each variant
    volatile uint32_t stop_req;                ///< controlled stops posted
    volatile uint32_t qs_req;                  ///< quick stops posted
    volatile uint32_t qs_seq;                  ///< payload: the setpoint sequence the brakes start from
    /* Consumer's fields (tick context). */
    volatile uint32_t started;   ///< segments started
    volatile uint32_t done;      ///< segments finished (waypoints reached)
    volatile uint8_t run_buf;    ///< buffer of the running (or last) segment
    volatile uint32_t stop_ack;
    volatile uint32_t stop_n;    ///< answer: segments that will have run when the stop is at rest
    volatile uint32_t qs_ack;
    volatile uint8_t qs_taken;   ///< answer: the brakes were taken (else the setpoint moved on)
    volatile uint32_t sp_seq;    ///< odd while the last setpoint is being written (a seqlock)
} pb_handoff_t;

/// Both sides at rest, nothing published (before either context runs).
void pb_ho_init(pb_handoff_t *h);

/* Producer (planning context). */

/// The buffer to prepare variant v of the next segment in (the segment whose
/// index is `started`, H3): of the three buffers that are not run_buf, the
/// first for PB_HO_REST, the second for PB_HO_NEXT, the third for
/// PB_HO_NORMAL. Unpublishes v first.
pb_prep_t *pb_ho_claim(pb_handoff_t *h, int v);

/// Publishes variant v of segment `seg` (H2), or its failure rc < 0 (the
/// tick then returns rc if it needs that variant).
void pb_ho_publish(pb_handoff_t *h, int v, uint32_t seg, int rc);

/// Publishes variant v of `seg` as the buffer variant `same` already holds
/// (the last segment of a stream: its lookahead is the end, so both are one plan).
void pb_ho_alias(pb_handoff_t *h, int v, int same, uint32_t seg);

/// Whether variant v of segment `seg` is published (1) or failed (rc < 0 in *rc).
int pb_ho_has(const pb_handoff_t *h, int v, uint32_t seg);

/// Posts a command: *req + 1 after a barrier (H4).
void pb_ho_post(volatile uint32_t *req);

/* Consumer (tick context). */

/// The variant to start segment `seg` with, PB_HO_NORMAL before PB_HO_NEXT
/// before PB_HO_REST (only PB_HO_REST if rest_only): its index, or -1 when neither is
/// published. A published failure is returned as that variant's index
/// with *rc set; *rc is PB_OK otherwise.
int pb_ho_pick(const pb_handoff_t *h, uint32_t seg, int rest_only, int *rc);

/// Starts segment `seg` from variant v's buffer (H3); returns that buffer.
const pb_prep_t *pb_ho_start(pb_handoff_t *h, int v, uint32_t seg);

/// Acknowledges a command (H4).
void pb_ho_ack(volatile uint32_t *ack, uint32_t req);

/* The last setpoint's seqlock (sp_seq): the tick writes its state between
 * pb_ho_write_begin and pb_ho_write_end; the planning side copies it between
 * pb_ho_read_begin and pb_ho_read_ok, and uses the copy only if that says 1. */

/// Tick: sp_seq odd, then a barrier.
void pb_ho_write_begin(pb_handoff_t *h);
/// Tick: a barrier, then sp_seq even again.
void pb_ho_write_end(pb_handoff_t *h);
/// Planning: the sequence to copy under (odd: being written, try later), then a barrier.
uint32_t pb_ho_read_begin(const pb_handoff_t *h);
/// Planning: a barrier, then 1 if no write began since pb_ho_read_begin gave seq (even).
int pb_ho_read_ok(const pb_handoff_t *h, uint32_t seq);

#endif
