#!/usr/bin/env bash
# Print .text/.data/.bss of the core library for each cross target, summed
# over the archive members with the target's own `size`.
#
#   tools/size-table.sh TARGET:SIZE_TOOL:ARCHIVE ...
set -euo pipefail

cd "$(dirname "$0")/.."

printf '%-16s %10s %10s %10s\n' "core size" ".text" ".data" ".bss"
for spec in "$@"; do
    IFS=: read -r name tool lib <<<"$spec"
    if [ ! -f "$lib" ]; then
        printf '%-16s %10s\n' "$name" "(not built)"
        continue
    fi
    # Berkeley format: a header line, then "text data bss dec hex file" per member.
    "$tool" -B "$lib" | awk -v name="$name" '
        NR > 1 { t += $1; d += $2; b += $3 }
        END    { printf "%-16s %10d %10d %10d\n", name, t, d, b }'
done
