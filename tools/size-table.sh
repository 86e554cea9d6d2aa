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

printf '%-16s %10s %10s %10s %14s\n' "core size" ".text" ".data" ".bss" "planner RAM"
for spec in "$@"; do
    IFS=: read -r name tool lib probe <<<"$spec"
    if [ ! -f "$lib" ]; then
        printf '%-16s %10s\n' "$name" "(not built)"
        continue
    fi
    # Berkeley format: a header line, then "text data bss dec hex file" per member.
    ram="-"
    if [ -n "${probe:-}" ] && [ -f "$probe" ]; then
        ram=$("$tool" -B "$probe" | awk 'NR > 1 { b += $3 } END { print b }')
    fi
    "$tool" -B "$lib" | awk -v name="$name" -v ram="$ram" '
        NR > 1 { t += $1; d += $2; b += $3 }
        END    { printf "%-16s %10d %10d %10d %14s\n", name, t, d, b, ram }'
done
