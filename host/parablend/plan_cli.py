"""``python -m parablend plan``: plans a waypoint CSV with the numpy reference
(parablend.reference) and prints one CSV row per servo tick.

Same interface and output format as the C tool build/host/parablend-plan::

    python -m parablend plan [--vmax V|V1,..,VN] [--amax ..] [--jmax ..]
        [--ratio R] [--rate HZ] [--min-ramp-ticks N] [-o OUT] WAYPOINTS.csv

Input: a header naming the columns q1..qN (N is the number of q columns;
the C tool is built for N = 4) and optionally ``speed`` (deg/s, empty =
none); one row per waypoint, the first row is the start. Output: header
``t,q1..qN,v1..vN,a1..aN`` and one row per tick from t = 0 (the start, at
rest) to the tick the last waypoint is reached; t is tick / rate with 9
decimals, values are printed with %.17g.

Errors: one line on stderr naming the problem (file:line and column for the
CSV), exit status 2 for usage and bad options, 1 for the input and the
planner; nothing is written to stdout (or OUT) on any error.
"""
import math
import os
import re
import sys

import numpy as np

from .reference import PlanError, plan

PROG = "parablend plan"
DEFAULTS = {"vmax": "10", "amax": "20", "jmax": "0"}
_NUMBER = re.compile(r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?\Z")
_QCOL = re.compile(r"q([1-9]\d*)\Z")

USAGE = (
    f"usage: {PROG} [--vmax V[,V..]] [--amax A[,..]] [--jmax J[,..]] [--ratio R]\n"
    "       [--rate HZ] [--min-ramp-ticks N] [-o OUT.csv] WAYPOINTS.csv\n"
    "  limits are deg/s, deg/s^2, deg/s^3: one value for every joint or one per joint;\n"
    "  defaults: vmax 10, amax 20, jmax 0 (none), ratio 0.8, rate 1000, min-ramp-ticks 4\n"
)


class UsageError(Exception):
    """Bad command line: exit status 2."""


class InputError(Exception):
    """Bad input file or planner failure: exit status 1."""


def parse_number(text):
    """A finite decimal number (like strtod, without hex/inf/nan), or None."""
    if not _NUMBER.match(text):
        return None
    x = float(text)
    return x if math.isfinite(x) else None


def parse_list(opt, text):
    """``V`` or ``V1,..,VN`` -> list of floats (the count is checked later)."""
    vals = []
    for item in text.split(","):
        item = item.strip(" \t")
        x = parse_number(item)
        if x is None:
            raise UsageError(f"{opt}: not a number: '{item}'")
        vals.append(x)
    return vals


def parse_args(argv):
    opts = {"vmax": None, "amax": None, "jmax": None, "ratio": 0.8, "rate": 1000,
            "min_ramp_ticks": 4, "output": None, "path": None}
    i = 0
    while i < len(argv):
        a = argv[i]
        if a in ("-h", "--help"):
            return None
        if a.startswith("-") and a != "-":
            if i + 1 >= len(argv):
                raise UsageError(f"option {a} needs a value")
            v = argv[i + 1]
            i += 2
            if a in ("--vmax", "--amax", "--jmax"):
                opts[a[2:]] = (a, parse_list(a, v))
            elif a == "--ratio":
                x = parse_number(v.strip(" \t"))
                if x is None:
                    raise UsageError(f"--ratio: not a number: '{v}'")
                opts["ratio"] = x
            elif a in ("--rate", "--min-ramp-ticks"):
                x = parse_number(v.strip(" \t"))
                if x is None or x < 0 or x > 1e6 or math.floor(x) != x:
                    raise UsageError(f"{a}: not a whole number: '{v}'")
                opts["rate" if a == "--rate" else "min_ramp_ticks"] = int(x)
            elif a in ("-o", "--output"):
                opts["output"] = v
            else:
                raise UsageError(f"unknown option {a}\n{USAGE.rstrip()}")
        else:
            if opts["path"] is not None:
                raise UsageError(f"more than one input file: '{a}'")
            opts["path"] = a
            i += 1
    if opts["path"] is None:
        raise UsageError(USAGE.rstrip())
    return opts


def _split(line):
    return [c.strip(" \t") for c in line.rstrip("\r\n").split(",")]


def parse_header(cols, path):
    """Returns ``(q_cols, speed_col)``: the column index of q1..qN, and of
    ``speed`` or None."""
    q_at, speed_col = {}, None
    for c, name in enumerate(cols):
        if name == "speed":
            if speed_col is not None:
                raise InputError(f"{path}: header: column 'speed' appears twice")
            speed_col = c
            continue
        m = _QCOL.match(name)
        if m is None:
            raise InputError(f"{path}: header: unknown column '{name}'")
        j = int(m.group(1))
        if j in q_at:
            raise InputError(f"{path}: header: column '{name}' appears twice")
        q_at[j] = c
    n = max(q_at) if q_at else 4
    for j in range(1, n + 1):
        if j not in q_at:
            raise InputError(f"{path}: header: missing column 'q{j}'")
    return [q_at[j] for j in range(1, n + 1)], speed_col


def read_waypoints(path):
    """Reads the waypoint CSV: ``(q rows, speeds)``; InputError on problems."""
    try:
        with open(path, "r", newline="") as f:
            lines = f.readlines()
    except OSError as e:
        raise InputError(f"{path}: cannot open: {e.strerror or e}") from None
    except UnicodeDecodeError:
        raise InputError(f"{path}: not a text file") from None
    if not lines:
        raise InputError(f"{path}: empty file (expected a header q1..qN)")
    header = _split(lines[0])
    q_cols, speed_col = parse_header(header, path)
    rows, speeds = [], []
    for lineno, line in enumerate(lines[1:], start=2):
        if not line.strip(" \t\r\n"):
            continue
        where = f"{path}:{lineno}"
        cols = _split(line)
        if len(cols) != len(header):
            raise InputError(f"{where}: {len(cols)} fields, the header has {len(header)}")
        q = []
        for j, c in enumerate(q_cols, start=1):
            x = parse_number(cols[c])
            if x is None:
                raise InputError(f"{where}: column 'q{j}': not a number: '{cols[c]}'")
            if abs(x) > 1e5:
                raise InputError(
                    f"{where}: column 'q{j}': position out of range (|q| <= 1e5 deg): '{cols[c]}'")
            q.append(x)
        sp = 0.0
        if speed_col is not None and cols[speed_col] != "":
            x = parse_number(cols[speed_col])
            if x is None or x <= 0.0:
                raise InputError(
                    f"{where}: column 'speed': must be a positive number or empty: '{cols[speed_col]}'")
            sp = x
        rows.append(q)
        speeds.append(sp)
    if not rows:
        raise InputError(f"{path}: no waypoints (the first row is the start)")
    return rows, speeds


def _limits(opts, n):
    out = {}
    for key in ("vmax", "amax", "jmax"):
        if opts[key] is None:
            out[key] = float(DEFAULTS[key])
            continue
        opt, vals = opts[key]
        if len(vals) not in (1, n):
            raise UsageError(f"{opt}: expected 1 or {n} values")
        out[key] = vals[0] if len(vals) == 1 else vals
    return out


def format_rows(traj):
    """The output CSV text (header and one line per tick)."""
    n = traj.q.shape[1]
    head = ["t"] + [f"{p}{j}" for p in "qva" for j in range(1, n + 1)]
    out = [",".join(head)]
    rate = float(traj.rate_hz)
    data = np.concatenate([traj.q, traj.v, traj.a], axis=1).tolist()
    for tick, row in enumerate(data):
        out.append(f"{tick / rate:.9f}," + ",".join("%.17g" % x for x in row))
    return "\n".join(out) + "\n"


def run(argv):
    """Parses, plans and writes; returns the exit status."""
    opts = parse_args(argv)
    if opts is None:
        sys.stdout.write(USAGE)
        return 0
    # Check the configuration before reading the file (as the C tool does).
    ratio, rate, ramp = opts["ratio"], opts["rate"], opts["min_ramp_ticks"]
    vals = {k: (opts[k][1] if opts[k] else [float(DEFAULTS[k])]) for k in DEFAULTS}
    if not (all(0.0 < x <= 1e5 for x in vals["vmax"])
            and all(0.0 < x <= 1e7 for x in vals["amax"])
            and all(x >= 0.0 for x in vals["jmax"])
            and 0.0 <= ratio <= 0.99 and 50 <= rate <= 20000 and ramp <= 1000):
        raise UsageError("invalid limits: need vmax > 0, amax > 0, jmax >= 0, "
                         "0 <= ratio <= 0.99, rate 50..20000 Hz, min-ramp-ticks <= 1000")
    rows, speeds = read_waypoints(opts["path"])
    lim = _limits(opts, len(rows[0]))
    try:
        traj = plan(rows, speeds, vmax=lim["vmax"], amax=lim["amax"], jmax=lim["jmax"],
                    ratio=ratio, rate_hz=rate, min_ramp_ticks=ramp)
    except ValueError as e:
        msg = str(e)
        if msg.startswith(("vmax", "amax", "jmax")):
            raise UsageError(f"invalid limits: {msg}") from None
        raise InputError(f"{opts['path']}: {msg}") from None
    except PlanError as e:
        raise InputError(f"planner: internal planner error: {e}") from None
    except MemoryError:
        raise InputError(f"{opts['path']}: trajectory too long for the reference "
                         "(the ticks do not fit in memory)") from None
    text = format_rows(traj)
    out_path = opts["output"]
    if out_path is None:
        sys.stdout.write(text)
        sys.stdout.flush()
        return 0
    tmp = out_path + ".part"
    try:
        with open(tmp, "w", newline="") as f:
            f.write(text)
        os.replace(tmp, out_path)
    except OSError as e:
        try:
            os.remove(tmp)
        except OSError:
            pass
        raise InputError(f"{out_path}: cannot write: {e.strerror or e}") from None
    return 0


def main(argv=None):
    """Entry point of ``python -m parablend plan``; returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        return run(argv)
    except UsageError as e:
        print(f"{PROG}: {e}", file=sys.stderr)
        return 2
    except InputError as e:
        print(f"{PROG}: {e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
