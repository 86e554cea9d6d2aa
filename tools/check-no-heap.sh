#!/usr/bin/env bash
# Fail if any object compiled from firmware/ (core of every host variant and
# cross target, and the CLI) defines or references a heap allocator.
#
#   tools/check-no-heap.sh [BUILD_DIR]     (default: build)
#
# Objects are found by the Makefile's layout: BUILD/<variant>/core/*.o and
# BUILD/<variant>/cli/*.o, BUILD/host/fw/*.o (the Linux port). Each is read with the nm of its own architecture
# (from the ELF header), so cross objects are read by the cross nm.
set -euo pipefail

cd "$(dirname "$0")/.."
build=${1:-build}

FORBIDDEN=" malloc calloc realloc free strdup strndup aligned_alloc posix_memalign memalign valloc pvalloc reallocarray "

nm_for() {
    case "$(readelf -h "$1" 2>/dev/null | sed -n 's/^ *Machine: *//p')" in
        ARM) echo arm-none-eabi-nm ;;
        RISC-V) echo riscv64-unknown-elf-nm ;;
        *) echo nm ;;
    esac
}

mapfile -t objs < <(find "$build" -type f \( -path '*/core/*.o' -o -path '*/cli/*.o' -o -path '*/fw/*.o' \) 2>/dev/null | sort)
if [ ${#objs[@]} -eq 0 ]; then
    echo "check-no-heap: no firmware objects under $build/ (build first)" >&2
    exit 1
fi

hits=0
for obj in "${objs[@]}"; do
    nmtool=$(nm_for "$obj")
    command -v "$nmtool" >/dev/null 2>&1 || {
        echo "check-no-heap: $nmtool not found (run tools/deps.sh)" >&2
        exit 1
    }
    # nm -P: "name type [value size]"; strip any @VERSION suffix.
    while read -r sym type _; do
        sym=${sym%%@*}
        if [[ $FORBIDDEN == *" $sym "* ]]; then
            echo "check-no-heap: $obj: $sym ($type)"
            hits=$((hits + 1))
        fi
    done < <("$nmtool" -P "$obj")
done

if [ "$hits" -ne 0 ]; then
    echo "check-no-heap: FAILED, $hits heap symbol(s) in firmware objects" >&2
    exit 1
fi
echo "check-no-heap: ${#objs[@]} objects checked, no heap symbols"
