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
    # Members are grouped by the folder their source is in, so the core row is
    # the interpolator alone: firmware/core, then the app and the CAN codec.
    members() { ls "$1"/*.c 2>/dev/null | xargs -n1 basename 2>/dev/null | sed 's/\.c$/.o/' | tr '\n' ' '; }
    "$tool" -B "$lib" | awk -v name="$name" -v ram="$ram" \
        -v app=" $(members firmware/app)" -v proto=" $(members firmware/proto)" '
        NR > 1 {
            g = index(proto, " " $6 " ") ? "codec" : (index(app, " " $6 " ") ? "app" : "core")
            t[g] += $1; d[g] += $2; b[g] += $3; n[g]++
        }
        END {
            printf "%-22s %10d %10d %10d %14s\n", name " core", t["core"], d["core"], b["core"], ram
            if (n["app"]) printf "%-22s %10d %10d %10d %14s\n", name " app", t["app"], d["app"], b["app"], "-"
            if (n["codec"]) printf "%-22s %10d %10d %10d %14s\n", name " CAN codec", t["codec"], d["codec"], b["codec"], "-"
        }'
done
