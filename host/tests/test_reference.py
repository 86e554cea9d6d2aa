"""Tests of the numpy reference planner (parablend.reference) and its CLI.

(a) the shared vectors of tests/vectors/cases.csv give exactly the listed
    number of ticks;
(b) the reference agrees with the C tool build/host/parablend-plan on every
    tick (same ticks, same waypoint ticks, |dq|, |dv|, |da| <= 1e-9) for the
    vectors and a seeded random set;
(c) properties of the reference output itself on the random set (limits,
    jerk, waypoints, rest at both ends, direction, holds, q/v consistency);
(d) CLI errors (python -m parablend plan): exit status and no output.

The C tool must have been built (`make`); its absence is a failure.
"""
import csv
import math
import os
from pathlib import Path
import subprocess
import sys

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "host"))

from parablend.io.waypoint_csv import read_waypoint_lists  # noqa: E402
from parablend.reference import plan_cli  # noqa: E402
from parablend.reference import plan  # noqa: E402
from parablend.reference.config import check_waypoints, make_config  # noqa: E402
from parablend.reference.planner import plan_segments, targets  # noqa: E402
from parablend.reference.ticks import evaluate  # noqa: E402

VECTORS = ROOT / "tests" / "vectors"
PLAN_BIN = ROOT / "build" / "host" / "parablend-plan"
AGREE = 1e-9          # deg, deg/s, deg/s^2: the contract between C and reference
TIME_ULPS = 16        # size (in ulps) of the rounding perturbations, see check_agreement
DEFAULTS = dict(vmax=10.0, amax=20.0, jmax=0.0, ratio=0.8, rate=1000, ramp=4)


# ---------------------------------------------------------------------------
# cases
# ---------------------------------------------------------------------------

def _limit(text):
    vals = [float(x) for x in text.split(";")]
    return vals[0] if len(vals) == 1 else vals


def load_vector_cases():
    cases = []
    with open(VECTORS / "cases.csv", newline="") as f:
        for row in csv.DictReader(f):
            q, speeds = read_waypoint_lists(str(VECTORS / row["file"]))
            cases.append(dict(
                name=row["name"], q=np.array(q), speeds=np.array(speeds),
                vmax=_limit(row["vmax"]), amax=_limit(row["amax"]),
                jmax=_limit(row["jmax"]), ratio=float(row["ratio"]),
                rate=int(row["rate"]), ramp=4, ticks=int(row["ticks"])))
    return cases


def _random_case(rng, i):
    """2-12 waypoints, 4 joints, steps of 0-60 deg (holds, repeated rows,
    reversals, a few tiny steps), random per-joint limits."""
    K = int(rng.integers(2, 13))
    q = np.zeros((K, 4))
    for k in range(1, K):
        for j in range(4):
            r = rng.random()
            if r < 0.2:
                step = 0.0                                   # hold
            elif r < 0.3:
                step = float(rng.choice([1e-6, 1e-3, 0.05, 0.5]))
            else:
                step = float(rng.uniform(0.0, 60.0))
            q[k, j] = q[k - 1, j] + (-step if rng.random() < 0.4 else step)
        if rng.random() < 0.1:
            q[k] = q[k - 1]                                  # repeated waypoint
    q = np.round(q, 6)
    speeds = np.where(rng.random(K) < 0.3, rng.uniform(0.5, 40.0, K), 0.0)
    jmax = rng.uniform(10.0, 2000.0, 4) if rng.random() < 0.4 else np.zeros(4)
    if rng.random() < 0.3:
        jmax[rng.integers(0, 4)] = 0.0                       # mixed
    ratio = (float(rng.uniform(0.0, 0.95)) if rng.random() < 0.8
             else float(rng.choice([0.0, 0.8, 0.95])))
    return dict(name=f"random{i:03d}", q=q, speeds=speeds,
                vmax=rng.uniform(1.0, 50.0, 4), amax=rng.uniform(1.0, 200.0, 4),
                jmax=jmax, ratio=ratio,
                rate=int(rng.choice([100, 250, 500, 1000, 2000])),
                ramp=int(rng.choice([4, 4, 4, 4, 0, 1, 8])))


def make_random_cases(n=200, seed=20250101, max_ticks=12000):
    """Seeded random cases; a draw whose reference trajectory is longer than
    max_ticks is redrawn (keeps the C comparison within the time budget). A
    draw the reference cannot plan is kept, so that the tests report it."""
    rng = np.random.default_rng(seed)
    cases = []
    while len(cases) < n:
        case = _random_case(rng, len(cases))
        try:
            if len(run_reference(case).t) > max_ticks + 1:
                del _REF_CACHE[case["name"]]        # the name is drawn again
                continue
        except Exception:  # noqa: BLE001 - reported by the tests
            pass
        cases.append(case)
    return cases


_REF_CACHE = {}


def run_reference(case):
    key = case["name"]
    if key not in _REF_CACHE:
        _REF_CACHE[key] = plan(case["q"], case["speeds"], vmax=case["vmax"],
                               amax=case["amax"], jmax=case["jmax"],
                               ratio=case["ratio"], rate_hz=case["rate"],
                               min_ramp_ticks=case["ramp"])
    return _REF_CACHE[key]


VECTOR_CASES = load_vector_cases()
RANDOM_CASES = make_random_cases()


def _ids(cases):
    return [c["name"] for c in cases]


# ---------------------------------------------------------------------------
# the C tool
# ---------------------------------------------------------------------------

def _fmt_list(x):
    return ",".join(repr(float(v)) for v in np.atleast_1d(x))


def write_waypoints(path, q, speeds):
    n = q.shape[1]
    with open(path, "w") as f:
        f.write(",".join(f"q{j}" for j in range(1, n + 1)) + ",speed\n")
        for row, sp in zip(q, speeds):
            f.write(",".join(repr(float(x)) for x in row) + ","
                    + (repr(float(sp)) if sp > 0 else "") + "\n")


def cli_args(case, path):
    return ["--vmax", _fmt_list(case["vmax"]), "--amax", _fmt_list(case["amax"]),
            "--jmax", _fmt_list(case["jmax"]), "--ratio", repr(float(case["ratio"])),
            "--rate", str(case["rate"]), "--min-ramp-ticks", str(case["ramp"]),
            str(path)]


def parse_output(text, n=4):
    lines = text.split("\n", 1)
    assert lines[0] == ",".join(["t"] + [f"{p}{j}" for p in "qva"
                                         for j in range(1, n + 1)])
    vals = np.array(lines[1].replace("\n", ",").split(",")[:-1], dtype=float)
    return vals.reshape(-1, 1 + 3 * n)


def need_plan_bin():
    if not (PLAN_BIN.is_file() and os.access(PLAN_BIN, os.X_OK)):
        pytest.fail(f"{PLAN_BIN} is missing: run `make` (it builds the C tool "
                    "the reference is compared with)", pytrace=False)


def run_c(case, tmp_path):
    need_plan_bin()
    path = tmp_path / f"{case['name']}.csv"
    write_waypoints(path, case["q"], case["speeds"])
    p = subprocess.run([str(PLAN_BIN)] + cli_args(case, path),
                       capture_output=True, text=True)
    assert p.returncode == 0, f"C tool failed: {p.stderr.strip()}"
    return parse_output(p.stdout)


def check_agreement(case, tmp_path):
    ref = run_reference(case)
    c = run_c(case, tmp_path)
    n_ref, n_c = len(ref.t) - 1, len(c) - 1
    assert n_ref == n_c, (f"{case['name']}: reference {n_ref} ticks "
                          f"(segments {ref.segment_ticks.tolist()}), C {n_c} ticks")
    np.testing.assert_array_equal(np.rint(c[:, 0] * case["rate"]), np.arange(n_c + 1))
    for k, tk in enumerate(ref.waypoint_ticks):
        assert np.array_equal(c[tk, 1:5], case["q"][k]), (
            f"{case['name']}: C is not on waypoint {k} at its reference tick {tk}: "
            f"{c[tk, 1:5].tolist()} != {case['q'][k].tolist()}")
    sens = None
    for x, (name, r, cc) in enumerate((("q", ref.q, c[:, 1:5]), ("v", ref.v, c[:, 5:9]),
                                       ("a", ref.a, c[:, 9:13]))):
        d = np.abs(r - cc)
        if d.max() <= AGREE:
            continue
        # Only where 1e-9 is exceeded. Two correct implementations round
        # differently (local time i*dt, piece boundaries ta+t1+tc, the terms
        # of d(c)), and two things amplify that beyond 1e-9: a transition much
        # shorter than its segment (no jerk limit, small ramp floor, ratio
        # near 1) has a jerk A/tau up to ~1e8 deg/s^3, so an ulp of time moves
        # a; and the cruise speed c that solve() bisects for is only
        # determined to ~eps s / tc, so a near-zero cruise tc moves c and with
        # it t1 = Tt(|c-us|). Allow 1e-9 plus the reference's own change under
        # such rounding-sized perturbations (rounding_sensitivity); a different
        # decision of the algorithm changes far more than that.
        if sens is None:
            sens = rounding_sensitivity(case)
        excess = d - (AGREE + sens[x])
        i, j = np.unravel_index(int(np.argmax(excess)), d.shape)
        assert excess[i, j] <= 0, (
            f"{case['name']}: |d{name}| = {d[i, j]:.3g} at tick {i}, joint {j + 1}: "
            f"reference {r[i, j]!r}, C {cc[i, j]!r} (rounding sensitivity {sens[x][i, j]:.3g})")


def rounding_sensitivity(case):
    """Per tick and joint, the largest change of the reference's q, v, a
    under rounding-sized perturbations that two correct implementations
    can differ by: every tick of a segment evaluated TIME_ULPS ulps of its
    duration earlier or later, and the distance that solve() bisects for
    moved by TIME_ULPS ulps of the size of the terms of d(c) (solve_bias: it
    moves the cruise speed c within its rounding window, ~eps s / tc wide,
    and changes no decision of the algorithm)."""
    q, sp = check_waypoints(case["q"], case["speeds"])
    cfg = make_config(q.shape[1], case["vmax"], case["amax"], case["jmax"],
                      case["ratio"], case["rate"], case["ramp"])
    caps, laws = targets(sp, cfg.vmax), cfg.laws()
    plans = plan_segments(q, caps, cfg, laws)
    ticks = [p.n_ticks for p in plans]
    base = evaluate(q[0], plans, cfg.ratio, cfg.rate_hz)[1:4]
    out = [np.zeros_like(b) for b in base]
    delta = TIME_ULPS * np.finfo(float).eps
    for sign in (1.0, -1.0):
        moved = [evaluate(q[0], plans, cfg.ratio, cfg.rate_hz,
                          time_shift_rel=sign * delta)[1:4]]
        other = plan_segments(q, caps, cfg, laws, solve_bias=sign * delta)
        assert [p.n_ticks for p in other] == ticks  # no decision may change
        moved.append(evaluate(q[0], other, cfg.ratio, cfg.rate_hz)[1:4])
        for m in moved:
            out = [np.maximum(o, np.abs(x - b)) for o, x, b in zip(out, m, base)]
    return out


# ---------------------------------------------------------------------------
# (a) shared vectors
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("case", VECTOR_CASES, ids=_ids(VECTOR_CASES))
def test_vector_tick_count(case):
    traj = run_reference(case)
    assert len(traj.t) - 1 == case["ticks"]
    assert traj.waypoint_ticks[-1] == case["ticks"]
    assert traj.segment_ticks.sum() == case["ticks"]


def test_paper_benchmark_segments():
    """docs/algorithm.md sec. 5: 0.779 + 3 x 1.055 + 2 x 0.778 + 2 x 1.055 s.
    At P_1 joints 2 and 4 pass at their full 10 deg/s (V4' checks M_2
    against its estimated duration and their own estimated speeds at P_2,
    where V4 held them to 9.85 for leaving M_2 at 10 deg/s in its lower
    bound), and joint 3 keeps V4's 9.85 deg/s (V4k: V4' would lower it to
    9.10 and make M_1 781 ticks long)."""
    case = next(c for c in VECTOR_CASES if c["name"] == "paper_formula2")
    traj = run_reference(case)
    assert traj.segment_ticks.tolist() == [779, 1055, 1055, 1055, 778, 778, 1055, 1055]
    v1 = np.abs(traj.v[traj.waypoint_ticks[1]])
    assert v1[0] == 0.0
    assert abs(v1[1] - 10.0) < 1e-9 and abs(v1[3] - 10.0) < 1e-9, v1
    assert abs(v1[2] - 9.85) < 0.005, v1


# ---------------------------------------------------------------------------
# (b) agreement with the C tool
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("case", VECTOR_CASES, ids=_ids(VECTOR_CASES))
def test_agrees_with_c_vectors(case, tmp_path):
    check_agreement(case, tmp_path)


@pytest.mark.parametrize("case", RANDOM_CASES, ids=_ids(RANDOM_CASES))
def test_agrees_with_c_random(case, tmp_path):
    check_agreement(case, tmp_path)


# ---------------------------------------------------------------------------
# (c) properties of the reference output
# ---------------------------------------------------------------------------

def _per_joint(x, n):
    return np.broadcast_to(np.asarray(x, dtype=float), (n,))


def check_properties(case):
    traj = run_reference(case)
    q_in = case["q"]
    K, N = q_in.shape
    vmax, amax, jmax = (_per_joint(case[k], N) for k in ("vmax", "amax", "jmax"))
    rate, ramp = case["rate"], case["ramp"]
    dt = 1.0 / rate
    q, v, a, wt = traj.q, traj.v, traj.a, traj.waypoint_ticks
    ticks = len(traj.t) - 1

    # bookkeeping
    assert traj.t.shape == (ticks + 1,) and q.shape == v.shape == a.shape == (ticks + 1, N)
    np.testing.assert_array_equal(traj.t, np.arange(ticks + 1) / rate)
    assert wt[0] == 0 and wt[-1] == ticks
    np.testing.assert_array_equal(np.diff(wt), traj.segment_ticks)
    assert np.all(traj.segment_ticks >= 1)

    # limits (sec. 5): speeds never exceed vmax, |a| <= amax (P1).
    assert np.all(np.abs(v) <= vmax * (1 + 1e-12)), "speed limit"
    assert np.all(np.abs(a) <= amax * (1 + 1e-12)), "acceleration limit"

    # jerk: the change of a over one tick is the mean jerk of that tick, so it
    # is bounded by the peak jerk, which is exactly jmax when the sqrt term of
    # Tt is active (P3) and less otherwise. Tolerance: 1e-9 relative for the
    # rounding of Tt/P3, plus the absolute rounding of a (a few ulp of amax,
    # taken as 1e-13 amax) divided by dt.
    da = np.abs(np.diff(a, axis=0))
    jerk_tol = jmax * 1e-9 + 1e-13 * amax * rate
    limited = jmax > 0
    assert np.all(da[:, limited] * rate <= (jmax + jerk_tol)[limited]), "jerk limit"
    # ramp floor F (sec. 1): with ramps of >= 4 ticks, a changes by less than
    # A/2 <= amax/2 per tick.
    if ramp >= 4:
        assert np.all(da <= amax / 2 * (1 + 1e-9)), "acceleration step per tick"

    # waypoints hit exactly on their ticks; rest at both ends.
    for k in range(K):
        np.testing.assert_array_equal(q[wt[k]], q_in[k])
    assert np.all(v[0] == 0) and np.all(a[0] == 0)
    assert np.all(v[-1] == 0) and np.all(a[-1] == 0)

    for k in range(1, K):
        rows = slice(wt[k - 1] + 1, wt[k] + 1)          # ticks of segment k
        prev = slice(wt[k - 1], wt[k] + 1)              # with the tick before
        d = q_in[k] - q_in[k - 1]
        sg = np.sign(d)
        for j in range(N):
            if sg[j] == 0:
                # a holding joint does not move at all.
                assert np.all(q[rows, j] == q_in[k, j]), f"hold moved (seg {k}, joint {j + 1})"
                assert np.all(v[rows, j] == 0) and np.all(a[rows, j] == 0)
                continue
            # never against the segment's direction, never beyond its ends.
            assert np.all(sg[j] * v[rows, j] >= -1e-12 * vmax[j]), (
                f"moves backwards (seg {k}, joint {j + 1})")
            tol_q = 1e-12 * (1.0 + np.abs(q_in[k - 1:k + 1, j]).max())
            assert np.all(sg[j] * np.diff(q[prev, j]) >= -tol_q), (
                f"position goes backwards (seg {k}, joint {j + 1})")
            lo, hi = sorted((q_in[k - 1, j], q_in[k, j]))
            assert np.all((q[rows, j] >= lo - tol_q) & (q[rows, j] <= hi + tol_q)), (
                f"overshoot (seg {k}, joint {j + 1})")

    # finite differences of q against the trapezoid of v: the error of the
    # trapezoid rule over one tick is <= amax dt / 4 (v is amax-Lipschitz)
    # and <= J dt^2 / 12 with J the peak jerk (jmax if set; A / tau <=
    # 2 amax / (m_ramp dt) from the ramp floor F). Added: position rounding
    # and the fit tolerance eps (1 + s) of the last tick, both divided by dt.
    fd = np.diff(q, axis=0) * rate
    trap = (v[1:] + v[:-1]) / 2.0
    J = np.where(jmax > 0, jmax, np.inf)
    if ramp > 0:
        J = np.minimum(J, 2.0 * amax * rate / ramp)
    bound = np.minimum(amax * dt / 4.0, J * dt * dt / 12.0)
    s_max = np.abs(np.diff(q_in, axis=0)).max(initial=0.0)
    q_abs = np.abs(q_in).max()
    round_tol = (1e-12 * (1.0 + s_max) + 8 * np.finfo(float).eps * (1.0 + q_abs)) * rate
    err = np.abs(fd - trap)
    assert np.all(err <= bound * (1 + 1e-9) + round_tol), (
        f"q and v inconsistent: max error {err.max():.3g}")


@pytest.mark.parametrize("case", VECTOR_CASES, ids=_ids(VECTOR_CASES))
def test_properties_vectors(case):
    check_properties(case)


@pytest.mark.parametrize("case", RANDOM_CASES, ids=_ids(RANDOM_CASES))
def test_properties_random(case):
    check_properties(case)


# ---------------------------------------------------------------------------
# plan() argument checks
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("kwargs, word", [
    (dict(waypoints=[[0, 0], [float("nan"), 1]]), "waypoints"),
    (dict(waypoints=[[0, 0], [2e5, 1]]), "waypoints"),
    (dict(waypoints=[0, 1, 2]), "waypoints"),
    (dict(vmax=0.0), "vmax"),
    (dict(vmax=[1.0, 2.0, 3.0]), "vmax"),
    (dict(vmax=float("inf")), "vmax"),
    (dict(amax=-1.0), "amax"),
    (dict(jmax=-1.0), "jmax"),
    (dict(ratio=1.0), "ratio"),
    (dict(ratio=-0.1), "ratio"),
    (dict(rate_hz=49), "rate"),
    (dict(rate_hz=20001), "rate"),
    (dict(rate_hz=1000.5), "rate"),
    (dict(min_ramp_ticks=1001), "min_ramp_ticks"),
    (dict(speeds=[0.0, -1.0]), "speeds"),
    (dict(speeds=[0.0, 1.0, 2.0]), "speeds"),
])
def test_plan_rejects(kwargs, word):
    args = dict(waypoints=[[0.0, 0.0], [1.0, 2.0]])
    args.update(kwargs)
    with pytest.raises(ValueError, match=word):
        plan(**args)


def test_plan_speed_none_forms():
    """0 and NaN both mean no target speed."""
    q = [[0.0], [30.0], [60.0]]
    a = plan(q, [0.0, 0.0, 0.0], vmax=10.0)
    b = plan(q, [np.nan, np.nan, np.nan], vmax=10.0)
    c = plan(q, None, vmax=10.0)
    for x in (b, c):
        np.testing.assert_array_equal(a.q, x.q)
    slow = plan(q, [0.0, 5.0, 5.0], vmax=10.0)
    assert slow.waypoint_ticks[-1] > a.waypoint_ticks[-1]
    assert np.abs(slow.v).max() <= 5.0 * (1 + 1e-12)


# ---------------------------------------------------------------------------
# (d) the CLI
# ---------------------------------------------------------------------------

def _cli(argv, capsys):
    rc = plan_cli.main(argv)
    out, err = capsys.readouterr()
    return rc, out, err


def test_cli_output_matches_plan(tmp_path, capsys):
    case = next(c for c in VECTOR_CASES if c["name"] == "fig5")
    rc, out, err = _cli([str(VECTORS / "fig5.csv")], capsys)
    assert rc == 0 and err == ""
    rows = parse_output(out)
    traj = run_reference(case)
    np.testing.assert_array_equal(rows[:, 1:5], traj.q)
    np.testing.assert_array_equal(rows[:, 5:9], traj.v)
    np.testing.assert_array_equal(rows[:, 9:13], traj.a)
    assert out.splitlines()[1] == "0.000000000,0,0,0,0,0,0,0,0,0,0,0,0"
    # -o writes the same text and nothing to stdout
    target = tmp_path / "out.csv"
    rc, out2, _ = _cli(["-o", str(target), str(VECTORS / "fig5.csv")], capsys)
    assert rc == 0 and out2 == "" and target.read_text() == out


def test_cli_module_entry(tmp_path):
    """python -m parablend plan dispatches to plan_cli.main."""
    env = dict(os.environ, PYTHONPATH=str(ROOT / "host"))
    p = subprocess.run([sys.executable, "-m", "parablend", "plan", "--vmax", "10",
                        "--rate", "500", str(VECTORS / "r2r_5deg.csv")],
                       capture_output=True, text=True, env=env, cwd=str(tmp_path))
    assert p.returncode == 0, p.stderr
    rows = parse_output(p.stdout)
    assert len(rows) == 1 + math.ceil(2 * math.sqrt(5 / 18) * 500 - 1e-9)


def test_cli_other_joint_counts(tmp_path, capsys):
    path = tmp_path / "two.csv"
    path.write_text("q2,q1\n0,0\n5,-3\n")
    rc, out, err = _cli(["--vmax", "10,20", str(path)], capsys)
    assert rc == 0, err
    rows = parse_output(out, n=2)
    np.testing.assert_array_equal(rows[-1, 1:3], [-3.0, 5.0])


@pytest.mark.parametrize("text, where", [
    ("q1,q2,q3,q4\n0,0,0,0\n1,x,0,0\n", ":3: column 'q2': not a number"),
    ("q1,q2,q3,q4\n0,0,0,0\n1,nan,0,0\n", ":3: column 'q2': not a number"),
    ("q1,q2,q3,q4\n0,0,0,0\n1,,0,0\n", ":3: column 'q2': not a number"),
    ("q1,q2,q3,q4\n0,0,0,0\n1,0,0\n", ":3: 3 fields, the header has 4"),
    ("q1,q2,q4\n0,0,0\n", "missing column 'q3'"),
    ("q1,q2,q3,q4,foo\n0,0,0,0,1\n", "unknown column 'foo'"),
    ("q1,q1,q3,q4\n0,0,0,0\n", "appears twice"),
    ("q1,q2,q3,q4,speed\n0,0,0,0,\n1,0,0,0,-2\n", ":3: column 'speed'"),
    ("q1,q2,q3,q4\n0,0,0,0\n1e6,0,0,0\n", ":3: column 'q1': position out of range"),
    ("q1,q2,q3,q4\n", "no waypoints"),
    ("", "empty file"),
])
def test_cli_bad_csv(tmp_path, capsys, text, where):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    rc, out, err = _cli([str(path)], capsys)
    assert rc == 1
    assert out == ""
    assert len(err.strip().splitlines()) == 1 and str(path) in err and where in err, err


@pytest.mark.parametrize("argv, word", [
    (["--vmax", "abc"], "--vmax: not a number"),
    (["--vmax", "10,20"], "--vmax: expected 1 or 4 values"),
    (["--vmax", "0"], "vmax"),
    (["--vmax", "-5"], "vmax"),
    (["--amax", "1,2,x,4"], "--amax: not a number"),
    (["--jmax", "-1"], "jmax"),
    (["--ratio", "1"], "ratio"),
    (["--ratio", "zero"], "--ratio: not a number"),
    (["--rate", "1000.5"], "--rate: not a whole number"),
    (["--rate", "40"], "rate"),
    (["--min-ramp-ticks", "-1"], "--min-ramp-ticks"),
    (["--bogus", "1"], "unknown option --bogus"),
    (["--vmax"], "needs a value"),
])
def test_cli_bad_arguments(capsys, argv, word):
    rc, out, err = _cli(argv + [str(VECTORS / "r2r_5deg.csv")]
                        if argv != ["--vmax"] else argv, capsys)
    assert rc == 2
    assert out == ""
    assert word in err.splitlines()[0], err


def test_cli_usage(tmp_path, capsys):
    rc, out, err = _cli([], capsys)
    assert rc == 2 and out == "" and "usage" in err
    rc, out, err = _cli([str(tmp_path / "a.csv"), str(tmp_path / "b.csv")], capsys)
    assert rc == 2 and out == "" and "more than one input file" in err
    rc, out, err = _cli([str(tmp_path / "missing.csv")], capsys)
    assert rc == 1 and out == "" and "cannot open" in err
    rc, out, _ = _cli(["--help"], capsys)
    assert rc == 0 and out.startswith("usage")


def test_cli_error_leaves_no_output_file(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("q1,q2,q3,q4\n0,0,0,0\n1,x,0,0\n")
    target = tmp_path / "out.csv"
    rc, out, _ = _cli(["-o", str(target), str(bad)], capsys)
    assert rc == 1 and out == ""
    assert not target.exists() and not (tmp_path / "out.csv.part").exists()


@pytest.mark.parametrize("text, argv, rc", [
    ("q1,q2,q3,q4\n0,0,0,0\n1,x,0,0\n", [], 1),
    ("q1,q2,q4\n0,0,0\n", [], 1),
    ("q1,q2,q3,q4\n0,0,0,0\n1,0,0,0\n", ["--vmax", "abc"], 2),
    ("q1,q2,q3,q4\n0,0,0,0\n1,0,0,0\n", ["--vmax", "0"], 2),
])
def test_cli_errors_match_c(tmp_path, capsys, text, argv, rc):
    """The C tool gives the same exit status and no output either."""
    need_plan_bin()
    path = tmp_path / "in.csv"
    path.write_text(text)
    p = subprocess.run([str(PLAN_BIN)] + argv + [str(path)], capture_output=True, text=True)
    assert (p.returncode, p.stdout) == (rc, "")
    got, out, _ = _cli(argv + [str(path)], capsys)
    assert (got, out) == (rc, "")
