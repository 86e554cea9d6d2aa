#!/usr/bin/env bash
# Run a command with a SocketCAN vcan interface up.
#
#   tools/with-vcan.sh [--channel vcan0] [--uml|--native] -- COMMAND [ARGS...]
#
# Native: if CHANNEL already exists and is up, use it; else (as root)
# `modprobe vcan` and `ip link add dev CHANNEL type vcan`. If the kernel has no
# CAN support (AF_CAN sockets fail, no vcan module), fall back to User-Mode
# Linux: boot Debian's `linux.uml` with this machine's own filesystem as its
# root (hostfs), insmod can/can-raw/can-dev/vcan from the UML module tree,
# bring CHANNEL up and run COMMAND there. See docs/vcan.md.
#
# COMMAND runs with the repository root as cwd, no stdin, and the caller's
# exported environment plus PB_VCAN_CHANNEL and PB_VCAN_MODE (native|uml).
# The script exits with COMMAND's status; 124 when PB_VCAN_TIMEOUT expired,
# 125 when no vcan could be had (or UML failed before COMMAND ran).
#
# Environment:
#   PB_VCAN_TIMEOUT  seconds before COMMAND (and UML) is killed (default 600)
#   PB_VCAN_VERBOSE  1: show UML's boot chatter on stderr (it always goes to
#                    build/vcan/uml.log)
#   PB_VCAN_MEM      UML memory (default 1G)
#   PB_VCAN_KEEP     1: keep the per-run directory build/vcan/run.PID
#
# Under UML, COMMAND's stdout and stderr go to files that are copied to our
# stdout and stderr after it ends (the UML console is a tty that rewrites \n as
# \r\n, merges the two streams and mixes kernel messages in), so its output
# appears when it has finished, stdout first. UML has one CPU.
set -euo pipefail

# The caller's exported variables as bash `export` lines, minus the shell's
# own bookkeeping. Taken before this script assigns anything, so the command
# sees the caller's values even where a name collides with one of ours.
env_exports() {
    local __pb_n
    for __pb_n in $(compgen -e); do
        case "$__pb_n" in
            PWD|OLDPWD|SHLVL|_|BASHOPTS|SHELLOPTS|BASH_ENV|ENV) continue ;;
        esac
        [[ $__pb_n =~ ^[A-Za-z_][A-Za-z0-9_]*$ ]] || continue
        printf 'export %s=%q\n' "$__pb_n" "${!__pb_n}"
    done
}
CALLER_ENV=$(env_exports)

prog=with-vcan
die() { printf '%s: error: %s\n' "$prog" "$*" >&2; exit 125; }
note() { [ "${PB_VCAN_VERBOSE:-0}" = 1 ] && printf '%s: %s\n' "$prog" "$*" >&2; return 0; }
usage() {
    printf 'usage: %s [--channel vcan0] [--uml|--native] -- COMMAND [ARGS...]\n' "$0" >&2
    exit 125
}
help() {
    sed -n '2,/^set -euo/{/^set -euo/d;s/^# \{0,1\}//;p}' "${BASH_SOURCE[0]}"
    exit 0
}

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd -P)
CHANNEL=vcan0
MODE=auto
while [ $# -gt 0 ]; do
    case "$1" in
        --channel) [ $# -ge 2 ] || usage; CHANNEL=$2; shift 2 ;;
        --channel=*) CHANNEL=${1#*=}; shift ;;
        --uml) MODE=uml; shift ;;
        --native) MODE=native; shift ;;
        --) shift; break ;;
        -h|--help) help ;;
        *) usage ;;
    esac
done
[ $# -ge 1 ] || usage
[[ $CHANNEL =~ ^[A-Za-z0-9_.-]{1,15}$ ]] || die "bad channel name '$CHANNEL'"

TIMEOUT=${PB_VCAN_TIMEOUT:-600}
[[ $TIMEOUT =~ ^[1-9][0-9]*$ ]] || die "PB_VCAN_TIMEOUT must be a positive integer of seconds, not '$TIMEOUT'"
MEM=${PB_VCAN_MEM:-1G}
[[ $MEM =~ ^[0-9]+[KMG]?$ ]] || die "PB_VCAN_MEM must look like 1G or 512M, not '$MEM'"

VCAN_DIR=$ROOT/build/vcan
LOG=$VCAN_DIR/uml.log

# PID of the `timeout` wrapping COMMAND or UML; signals to us are passed on.
# RUN_DIR: the per-run directory of a UML run, removed when we are stopped.
child='' RUN_DIR=''
on_signal() {
    trap '' INT TERM HUP
    [ -n "$child" ] && kill -TERM "$child" 2>/dev/null
    wait 2>/dev/null
    if [ -n "$RUN_DIR" ] && [ "${PB_VCAN_KEEP:-0}" != 1 ]; then
        rm -rf "$RUN_DIR"
    fi
    exit "$1"
}
trap 'on_signal 130' INT
trap 'on_signal 143' TERM
trap 'on_signal 129' HUP

# --- native -----------------------------------------------------------------

# The flags of CHANNEL if it exists and is a CAN link, else fail.
can_link_flags() {
    local d
    d=$(ip -details link show dev "$CHANNEL" 2>/dev/null) || return 1
    grep -q 'link/can' <<<"$d" || return 1
    sed -n '1s/^[^<]*<\([^>]*\)>.*/\1/p' <<<"$d"
}

can_link_up() {
    local flags
    flags=$(can_link_flags) || return 1
    tr , '\n' <<<"$flags" | grep -qx UP
}

# Can this kernel open a CAN_RAW socket? (socket() autoloads can/can-raw.)
can_raw_works() {
    if command -v python3 >/dev/null 2>&1; then
        python3 -c 'import socket; socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW).close()' \
            >/dev/null 2>&1
        return
    fi
    grep -q '^CAN_RAW' /proc/net/protocols 2>/dev/null && return 0
    modprobe -q can-raw 2>/dev/null || true
    grep -q '^CAN_RAW' /proc/net/protocols 2>/dev/null
}

# Make CHANNEL usable on this kernel; fail (quietly) when it cannot be.
native_setup() {
    command -v ip >/dev/null 2>&1 || return 1
    if can_link_flags >/dev/null; then
        can_link_up || ip link set dev "$CHANNEL" up 2>/dev/null || return 1
        can_link_up && can_raw_works
        return
    fi
    [ "$(id -u)" -eq 0 ] || return 1
    modprobe -q vcan 2>/dev/null || true
    ip link add dev "$CHANNEL" type vcan 2>/dev/null || return 1
    if ip link set dev "$CHANNEL" up 2>/dev/null && can_link_up && can_raw_works; then
        note "created $CHANNEL"
        return 0
    fi
    ip link delete dev "$CHANNEL" 2>/dev/null || true
    return 1
}

run_native() {
    cd "$ROOT"
    note "native: running on $CHANNEL"
    local start=$SECONDS rc=0
    # In a subshell: restore the caller's environment, then run. Only the
    # positional parameters survive the eval unchanged, so all goes there.
    set -- "$CHANNEL" timeout --kill-after=10 "$TIMEOUT" "$@"
    (
        eval "$CALLER_ENV"
        export PB_VCAN_CHANNEL=$1 PB_VCAN_MODE=native
        shift
        exec "$@"
    ) </dev/null &
    child=$!
    wait "$child" || rc=$?
    child=''
    shift 4
    if [ "$rc" -eq 124 ] && [ $((SECONDS - start)) -ge "$TIMEOUT" ]; then
        printf '%s: error: timed out after %s s (PB_VCAN_TIMEOUT): %s\n' "$prog" "$TIMEOUT" "$*" >&2
    fi
    exit "$rc"
}

# --- UML --------------------------------------------------------------------

# Sets UML_KERNEL and UML_MODS (the directory holding kernel/net/can/...).
find_uml() {
    UML_KERNEL='' UML_MODS=''
    local f listed=
    if command -v dpkg >/dev/null 2>&1 && listed=$(dpkg -L user-mode-linux 2>/dev/null); then
        UML_KERNEL=$(grep -m1 '/linux\.uml$' <<<"$listed" || true)
        f=$(grep -m1 '/vcan\.ko[.a-z]*$' <<<"$listed" || true)
        [ -n "$f" ] && UML_MODS=${f%/kernel/drivers/net/can/vcan.ko*}
    fi
    if [ -z "$UML_KERNEL" ] || [ ! -x "$UML_KERNEL" ]; then
        UML_KERNEL=
        for f in /usr/bin/linux.uml /usr/local/bin/linux.uml; do
            [ -x "$f" ] && { UML_KERNEL=$f; break; }
        done
    fi
    if [ -z "$UML_MODS" ] || [ ! -d "$UML_MODS" ]; then
        UML_MODS=
        local ver=''
        [ -n "$UML_KERNEL" ] && ver=$("$UML_KERNEL" --version 2>/dev/null || true)
        for f in /usr/lib/uml/modules/"$ver" /usr/lib/uml/modules/*; do
            compgen -G "$f/kernel/drivers/net/can/vcan.ko*" >/dev/null && { UML_MODS=$f; break; }
        done
    fi
    [ -n "$UML_KERNEL" ] ||
        die "no CAN in this kernel and no User-Mode Linux kernel: apt-get install user-mode-linux"
    [ -n "$UML_MODS" ] ||
        die "no vcan.ko for $UML_KERNEL under /usr/lib/uml/modules: apt-get install --reinstall user-mode-linux"
}

# One module file (plain or compressed) under $UML_MODS/kernel.
uml_module() {
    local m
    m=$(compgen -G "$UML_MODS/kernel/$1.ko*" | head -n1) || true
    [ -n "$m" ] || die "UML module $1 not found under $UML_MODS"
    printf '%s' "$m"
}

write_init() {
    local init=$1 run=$2
    shift 2
    local can can_raw can_dev vcan cmd
    can=$(uml_module net/can/can)
    can_raw=$(uml_module net/can/can-raw)
    can_dev=$(uml_module drivers/net/can/dev/can-dev)
    vcan=$(uml_module drivers/net/can/vcan)
    printf -v cmd '%q ' "$@"
    printf '%s\n' \
        'sysfs  /sys     sysfs  defaults      0 0' \
        'devpts /dev/pts devpts X-mount.mkdir 0 0' \
        'tmpfs  /dev/shm tmpfs  X-mount.mkdir 0 0' \
        'tmpfs  /run     tmpfs  mode=0755     0 0' >"$run/fstab"
    printf 'link set dev lo up\nlink add dev %s type vcan\nlink set dev %s up\n' \
        "$CHANNEL" "$CHANNEL" >"$run/ip.batch"
    {
        cat <<EOF
#!/bin/bash
# Generated by tools/with-vcan.sh: PID 1 of a User-Mode Linux guest whose root
# is the host's filesystem. Its stdout/stderr are the UML console (the log).
export PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin
run=$(printf '%q' "$run")
finish() {
    sync
    echo o >/proc/sysrq-trigger 2>/dev/null; sleep 5
    poweroff -f; halt -f
    while :; do sleep 60; done
}
fail() { echo "\$*" >&2; echo "\$*" >"\$run/setup-error"; finish; }
trap finish EXIT
echo "with-vcan: init started"
mount -t proc proc /proc || fail "mount /proc failed"
[[ \$(</proc/mounts) == *" /dev devtmpfs "* ]] ||
    mount -t devtmpfs devtmpfs /dev || fail "mount /dev failed"
# /sys, /dev/pts, /dev/shm and a /run of the guest's own (its runtime state
# stays off the host's /run), in one exec: each exec costs ~0.1 s in UML.
mount -a -T "\$run/fstab" || fail "mount -a -T \$run/fstab failed"
echo $(printf '%q' "$(uname -n)") >/proc/sys/kernel/hostname
for m in $(printf '%q ' "$can" "$can_raw" "$can_dev" "$vcan"); do
    n=\${m##*/}; n=\${n%%.ko*}; n=\${n//-/_}
    [ -d "/sys/module/\$n" ] || insmod "\$m" || fail "insmod \$m failed"
done
# lo up; add CHANNEL; CHANNEL up.
ip -batch "\$run/ip.batch" || fail "ip link add dev $CHANNEL type vcan / set up failed"
cd $(printf '%q' "$ROOT") || fail "cd $(printf '%q' "$ROOT") failed"
echo "with-vcan: $CHANNEL up, running the command"
# The caller's environment (it may overwrite any variable above, so only
# literal paths follow).
EOF
        printf '%s\n' "$CALLER_ENV"
        cat <<EOF
export PB_VCAN_CHANNEL=$CHANNEL PB_VCAN_MODE=uml
( exec $cmd) </dev/null >$(printf '%q' "$run/stdout") 2>$(printf '%q' "$run/stderr")
__pb_rc=\$?
echo "\$__pb_rc" >$(printf '%q' "$run/rc")
echo "with-vcan: command exited \$__pb_rc"
EOF
    } >"$init"
    chmod +x "$init"
}

show_log_tail() {
    if [ -s "$LOG" ]; then
        printf '%s: last lines of %s:\n' "$prog" "${LOG#"$ROOT"/}" >&2
        tail -n 25 "$LOG" | sed 's/^/  | /' >&2
    fi
}

run_uml() {
    find_uml
    command -v insmod >/dev/null 2>&1 || [ -x /usr/sbin/insmod ] || [ -x /sbin/insmod ] ||
        die "insmod not found (needed inside UML): apt-get install kmod"
    command -v ip >/dev/null 2>&1 || [ -x /usr/sbin/ip ] || [ -x /sbin/ip ] || [ -x /usr/bin/ip ] ||
        die "ip not found (needed inside UML): apt-get install iproute2"

    mkdir -p "$VCAN_DIR"
    local run=$VCAN_DIR/run.$$
    # The init path goes on the kernel command line: it must not need quoting.
    if [[ ! $run =~ ^[A-Za-z0-9_./+-]+$ ]]; then
        run=$(mktemp -d /tmp/pb-vcan.XXXXXX)
    else
        rm -rf "$run" && mkdir -p "$run"
    fi
    RUN_DIR=$run
    # Not removed on failure, so it can be looked at.
    local keep=${PB_VCAN_KEEP:-0}
    write_init "$run/init" "$run" "$@"
    mkdir -p "$run/uml"

    local ulog=$run/uml.log args
    # con0=null,fd:1: console input from nothing, output to fd 1 (the log).
    # shellcheck disable=SC2054
    args=(mem="$MEM" root=/dev/root rootfstype=hostfs rootflags=/ rw
          init="$run/init" con=null con0=null,fd:1 uml_dir="$run/uml")
    [ "${PB_VCAN_VERBOSE:-0}" = 1 ] || args+=(quiet)
    note "uml: $UML_KERNEL ${args[*]}"

    local start=$SECONDS rc=0
    if [ "${PB_VCAN_VERBOSE:-0}" = 1 ]; then
        timeout --kill-after=10 "$TIMEOUT" "$UML_KERNEL" "${args[@]}" </dev/null \
            > >(tee "$ulog" >&2) 2>&1 &
    else
        timeout --kill-after=10 "$TIMEOUT" "$UML_KERNEL" "${args[@]}" </dev/null >"$ulog" 2>&1 &
    fi
    child=$!
    wait "$child" || rc=$?
    child=''
    # Let the verbose tee drain into the log.
    [ "${PB_VCAN_VERBOSE:-0}" = 1 ] && { wait 2>/dev/null || true; }
    local elapsed=$((SECONDS - start))
    cp -f "$ulog" "$LOG.$$" 2>/dev/null && mv -f "$LOG.$$" "$LOG"

    [ -f "$run/stdout" ] && cat "$run/stdout"
    [ -f "$run/stderr" ] && cat "$run/stderr" >&2

    local status
    if [ -f "$run/rc" ]; then
        status=$(cat "$run/rc")
        note "uml: command exited $status, ${elapsed} s in all"
    elif [ "$rc" -eq 124 ] || [ "$rc" -eq 137 ]; then
        printf '%s: error: timed out after %s s (PB_VCAN_TIMEOUT), UML killed: %s\n' \
            "$prog" "$TIMEOUT" "$*" >&2
        show_log_tail
        status=124 keep=1
    elif [ -f "$run/setup-error" ]; then
        printf '%s: error: UML setup failed: %s\n' "$prog" "$(cat "$run/setup-error")" >&2
        show_log_tail
        status=125 keep=1
    else
        printf '%s: error: UML exited %s before the command finished\n' "$prog" "$rc" >&2
        show_log_tail
        status=125 keep=1
    fi
    if [ "$keep" = 1 ]; then
        printf '%s: kept %s\n' "$prog" "$run" >&2
    else
        rm -rf "$run"
    fi
    exit "$status"
}

# --- main -------------------------------------------------------------------

case "$MODE" in
    native)
        native_setup ||
            die "no usable $CHANNEL on this kernel (needs CAN/vcan support, and root to create it); try --uml"
        run_native "$@"
        ;;
    uml)
        run_uml "$@"
        ;;
    auto)
        if native_setup; then
            run_native "$@"
        fi
        note "no native CAN, using User-Mode Linux"
        run_uml "$@"
        ;;
esac
