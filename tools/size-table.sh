#!/usr/bin/env bash
# Print .text/.data/.bss of the core library for each cross target, summed
# over the archive members with the target's own `size`.
#
#   tools/size-table.sh TARGET:SIZE_TOOL:ARCHIVE[:STATE_PROBE_OBJECT] ...
#
# The last column is the RAM of one planner instance (pb_planner_t, owned by
# the caller), read as the .bss of an object that defines one.
set -euo pipefail

cd "$(dirname "$0")/.."

printf '%-22s %10s %10s %10s %14s\n' "size" ".text" ".data" ".bss" "planner RAM"
for spec in "$@"; do
    IFS=: read -r name tool lib probe <<<"$spec"
    if [ ! -f "$lib" ]; then
        printf '%-22s %10s\n' "$name" "(not built)"
        continue
    fi
    ram="-"
    if [ -n "${probe:-}" ] && [ -f "$probe" ]; then
        ram=$("$tool" -B "$probe" | awk 'NR > 1 { b += $3 }; END { print b }')
    fi
    # Berkeley format: a header line, then "text data bss dec hex member (ex archive)".
    # Members built from firmware/proto (the CAN codec) get a row of their own,
    # so the core's row is the interpolator alone.
    proto=" $(ls firmware/proto/*.c 2>/dev/null | xargs -n1 basename 2>/dev/null | sed 's/\.c$/.o/' | tr '\n' ' ')"
    "$tool" -B "$lib" | awk -v name="$name" -v ram="$ram" -v proto="$proto" '
        NR > 1 {
            if (index(proto, " " $6 " ")) { pt += $1; pd += $2; pb += $3; np++ }
            else { t += $1; d += $2; b += $3 }
        }
        END {
            printf "%-22s %10d %10d %10d %14s\n", name " core", t, d, b, ram
            if (np) printf "%-22s %10d %10d %10d %14s\n", name " CAN codec", pt, pd, pb, "-"
        }'
done
