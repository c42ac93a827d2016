"""The safety filter's incremental QP (rules.safety_qp) against hand values and numpy's
candidate QP ``safety.closest_feasible_numpy``, and its row selection against numpy's sort."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from formation_control.rules import safety_qp as qp
from formation_control.rules.safety_lp import LP_RADIUS
from numpy_ref import safety

PROP = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def lines_of(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rows a (K, 2), b (K,) as the unit lines (K, 3) the QP reads."""
    out = np.empty((len(b), 3))
    for k in range(len(b)):
        qp.set_line(out, k, a[k, 0], a[k, 1], b[k])
    return out


def reference(u: np.ndarray, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, bool]:
    """numpy's candidate QP for one robot, every row a safety row."""
    k = len(b)
    x, ok = safety.closest_feasible_numpy(
        u[None], a[None], b[None], np.ones((1, k), np.bool_), np.zeros(k, np.bool_)
    )
    return x[0], bool(ok[0])


def test_by_robot_hand() -> None:
    # rows of robots 1, 0, 1, 2: robot 0 has row 1, robot 1 rows 0 and 2, robot 2 row 3
    start, order = qp.by_robot(np.array([1, 0, 1, 2], np.intp), 4)
    assert start.tolist() == [0, 1, 3, 4, 4]
    assert order.tolist() == [1, 0, 2, 3]
    start, order = qp.by_robot(np.zeros(0, np.intp), 2)
    assert start.tolist() == [0, 0, 0] and order.shape == (0,)


def test_tightest_hand() -> None:
    # b = 0.3, 0.1, 0.2, 0.1: the two tightest are rows 1 and 3 (tie at 0.1: input order)
    b = np.array([0.3, 0.1, 0.2, 0.1])
    out = np.empty(2, np.intp)
    assert qp.tightest(np.arange(4), 0, 4, b, 2, out) == 2
    assert out.tolist() == [1, 3]
    assert qp.tightest(np.arange(4), 0, 0, b, 2, out) == 0
    assert qp.tightest(np.arange(4), 0, 4, b, 0, out) == 0


@PROP
@given(seed=st.integers(0, 2**32 - 1), r=st.integers(0, 60), keep=st.integers(1, 40))
def test_tightest_is_a_stable_sort_s_head(seed: int, r: int, keep: int) -> None:
    rng = np.random.default_rng(seed)
    b = rng.integers(0, 5, r).astype(np.float64)  # many ties
    order = rng.permutation(r).astype(np.intp)
    lo = int(rng.integers(0, r + 1))
    out = np.empty(keep, np.intp)
    count = qp.tightest(order, lo, r, b, keep, out)
    idx = order[lo:]
    ref = idx[np.argsort(b[idx], kind="mergesort")][:keep]
    assert out[:count].tolist() == ref.tolist()


def test_closest_point_hand_corner_and_edge() -> None:
    # x <= 1 and y <= 1 from u = (2, 3): the corner (1, 1); from u = (0.5, 3): (0.5, 1)
    a = np.array([[1.0, 0.0], [0.0, 2.0]])  # 2 y <= 2 is y <= 1 (normalised)
    b = np.array([1.0, 2.0])
    found, x, y = qp.closest_point(lines_of(a, b), 2, 2.0, 3.0)
    assert found and (x, y) == (1.0, 1.0)
    found, x, y = qp.closest_point(lines_of(a, b), 2, 0.5, 3.0)
    assert found and (x, y) == (0.5, 1.0)
    # u already feasible: u itself; no lines: u
    assert qp.closest_point(lines_of(a, b), 2, 0.25, -4.0) == (True, 0.25, -4.0)
    assert qp.closest_point(np.zeros((0, 3)), 0, 0.25, -4.0) == (True, 0.25, -4.0)
    # x <= -1 and -x <= -1 (x >= 1): empty
    a2, b2 = np.array([[1.0, 0.0], [-1.0, 0.0]]), np.array([-1.0, -1.0])
    assert not qp.closest_point(lines_of(a2, b2), 2, 0.0, 0.0)[0]


@PROP
@given(
    seed=st.integers(0, 2**32 - 1),
    k=st.integers(1, 24),
    tight=st.floats(0.0, 1.0),
    parallel=st.booleans(),
)
def test_closest_point_is_numpy_s(seed: int, k: int, tight: float, parallel: bool) -> None:
    """Random rows met at a point z (a fraction ``tight`` of them just: many lines through
    one point), optionally with parallel pairs and a zero row; the same point as numpy's
    candidates, whatever the row order."""
    rng = np.random.default_rng(seed)
    z = rng.uniform(-0.5, 0.5, 2)
    a = rng.normal(size=(k, 2))
    if parallel and k > 1:
        a[1::2] = a[0::2][: len(a[1::2])] * rng.choice([-1.0, 2.0])
    if k > 2 and seed % 3 == 0:
        a[2] = 0.0
    slack = rng.uniform(0.0, 0.3, k) * (rng.random(k) >= tight)
    b = a @ z + slack
    u = rng.uniform(-2.0, 2.0, 2)
    x_ref, ok = reference(u, a, b)
    assert ok
    for perm in (np.arange(k), rng.permutation(k)):
        found, x, y = qp.closest_point(lines_of(a[perm], b[perm]), k, u[0], u[1])
        assert found
        assert_allclose([x, y], x_ref, rtol=0, atol=1e-9)


@PROP
@given(seed=st.integers(0, 2**32 - 1), k=st.integers(2, 16))
def test_closest_point_finds_no_point_where_numpy_finds_none(seed: int, k: int) -> None:
    """Random bounds: some sets of rows are empty. Both agree on whether a point exists
    (they differ only in a 1e-10..1e-9 m/s round-off band), and on the point when it
    does; a point found breaks no row by more than 1e-9. The QP searches the disk of
    radius LP_RADIUS (1,000 m/s; the filter's wheel box keeps every command within 1 m/s),
    so a set whose only points lie beyond it (nearly parallel rows meeting far away,
    seed 230 with k = 2: 1,322 m/s out) counts as empty."""
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(k, 2))
    b = rng.uniform(-1.0, 0.3, k)
    u = rng.uniform(-1.0, 1.0, 2)
    x_ref, ok = reference(u, a, b)
    ok = ok and bool(np.hypot(*x_ref) < LP_RADIUS)
    found, x, y = qp.closest_point(lines_of(a, b), k, u[0], u[1])
    an = a / np.linalg.norm(a, axis=1)[:, None]
    bn = b / np.linalg.norm(a, axis=1)
    if found:
        assert np.max(an @ [x, y] - bn) <= 1e-9
    assert found == ok
    if ok:
        assert_allclose([x, y], x_ref, rtol=0, atol=1e-9)


@PROP
@given(seed=st.integers(0, 2**32 - 1), r=st.integers(0, 60), n=st.integers(1, 8))
def test_by_robot_and_by_robot_of_are_a_stable_sort(seed: int, r: int, n: int) -> None:
    """Sorted input (the fast path) or not, the groups of a stable argsort by robot; with
    a mask, the masked robots' groups only."""
    rng = np.random.default_rng(seed)
    who = rng.integers(0, n, r).astype(np.intp)
    mask = rng.random(n) < 0.5
    for w in (who, np.sort(who)):
        ref = np.argsort(w, kind="stable")
        start, order = qp.by_robot(w, n)
        assert start.tolist() == [0, *np.cumsum(np.bincount(w, minlength=n)).tolist()]
        assert order.tolist() == ref.tolist()
        start, order = qp.by_robot_of(w, n, mask)
        sel = ref[mask[w[ref]]]
        assert order.tolist() == sel.tolist()
        counts = np.bincount(w, minlength=n) * mask
        assert start.tolist() == [0, *np.cumsum(counts).tolist()]


def _sorted_choice(u, a, b, valid):
    """closest_feasible_rows' choice as the stable sort orders it: each robot's cheapest
    finite candidate that meets every row (the sorted loop, in plain numpy)."""
    from formation_control.rules import closest_feasible as cf

    m, k = b.shape
    out, ok, rank = u.copy(), np.zeros(m, np.bool_), np.full(m, -1)
    for r in range(m):
        nn = np.sqrt(np.maximum((a[r] ** 2).sum(1), 1e-24))
        an, bn = a[r] / nn[:, None], b[r] / nn
        cand = [(u[r, 0], u[r, 1], 0.0)]
        for q in range(k):
            if valid[r, q]:
                viol = an[q, 0] * u[r, 0] + an[q, 1] * u[r, 1] - bn[q]
                cand.append((u[r, 0] - viol * an[q, 0], u[r, 1] - viol * an[q, 1], 0.0))
            else:
                cand.append((np.nan, np.nan, np.inf))
        for p in range(k):
            for q in range(p + 1, k):
                det = an[p, 0] * an[q, 1] - an[p, 1] * an[q, 0]
                if not (valid[r, p] and valid[r, q]) or abs(det) <= 1e-9:
                    cand.append((np.nan, np.nan, np.inf))
                    continue
                x = (bn[p] * an[q, 1] - bn[q] * an[p, 1]) / det
                y = (an[p, 0] * bn[q] - an[q, 0] * bn[p]) / det
                cand.append((x, y, 0.0))
        cost = np.array([
            np.inf if c[2] else (c[0] - u[r, 0]) ** 2 + (c[1] - u[r, 1]) ** 2 for c in cand
        ])  # fmt: skip
        for t, c in enumerate(np.argsort(cost, kind="mergesort")):
            if not cost[c] < np.inf:
                break
            if cf._meets.py_func(cand[c][0], cand[c][1], an, bn, valid[r]):
                out[r], ok[r], rank[r] = cand[c][:2], True, t
                break
    return out, ok, rank


def test_closest_feasible_rows_picks_as_the_sorted_candidates() -> None:
    # random robots with 9 rows rounded to make ties and many infeasible candidates: the
    # compiled QP gives, bit for bit, the stable sort's first feasible candidate, also
    # where many cheaper ones break a row
    from formation_control.rules import closest_feasible as cf

    rng = np.random.default_rng(11)
    m, k = 400, 9
    u = np.round(rng.uniform(-1.0, 1.0, (m, 2)), 1)
    a = np.round(rng.normal(size=(m, k, 2)), 1)
    b = np.round(rng.uniform(-0.3, 0.6, (m, k)), 1)
    valid = rng.random((m, k)) < 0.85
    got, ok = cf.closest_feasible_rows(u, a, b, valid, np.zeros(k, np.bool_), False)
    want, ok_want, rank = _sorted_choice(u, a, b, valid)
    assert (ok == ok_want).all() and 50 < ok.sum() < m
    assert np.array_equal(got[ok].view(np.int64), want[ok].view(np.int64))
    assert (rank[ok] < 4).sum() > 20 and (rank[ok] >= 8).sum() > 20
