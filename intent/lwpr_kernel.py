"""The compiled LWPR kernel (numba): the same algorithm as :class:`intent.lwpr.Bank`, one RF at a
time with explicit loops over receptive fields, directions and inputs.

Why compiled: the numpy bank is bound by numpy's per-call dispatch (a sample step is ~300 calls
on arrays of ~30 numbers), not by arithmetic. Why numba and not Cython or a Rust extension: it
ships wheels for x86_64 and aarch64 Linux (the companion computers), needs no compiler on the
target, and the kernel stays Python source next to its numpy reference.

The functions are small, stateless and work in place on the bank's preallocated arrays (the
packed RF rows of :class:`intent.lwpr.Layout`, the per-model counters) plus scratch buffers
owned by the caller, so nothing is allocated and no Python object is touched in the hot path.
They are compiled ahead for one fixed signature each (``SIGNATURES``), with ``cache=True`` (the
machine code is written next to this module or where ``NUMBA_CACHE_DIR`` points) and
``nogil=True`` (the engine's worker thread does not hold the GIL while it learns), numpy's error
model (a division by zero gives inf or nan, as in the reference, instead of raising). No
``fastmath``: every sum runs in the order the numpy reference uses (first input, RF or
direction first), and products are associated as the reference writes them, so the two backends
agree to rounding (the golden fixture's 1e-10 bound holds for both).

Importing this module compiles the kernels (or loads them from the cache): that is the
deployment's ``teleopd warmup``; :mod:`intent.lwpr_compiled` imports it and falls back to numpy
when it cannot.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# index of each packed field's first column in the offsets array ``o`` (Layout.FIELDS order)
C, D, M, ALPHA, B, HM, MEAN_X, BETA0, VAR_X = 0, 1, 2, 3, 4, 5, 6, 7, 8
U, P, SXY, SSX, SUM_W, SS2, SSY, BETA, N_DATA = 9, 10, 11, 12, 13, 14, 15, 16, 17
LAM, SEC, H, RR, SUM_E2, SSP, N_REG, TRUST, ERR_READY = 18, 19, 20, 21, 22, 23, 24, 25, 26
FIELD_NAMES = (
    "c", "D", "M", "alpha", "b", "hM", "mean_x", "beta0", "var_x", "U", "P", "SXresYres",
    "SSXres", "sum_w", "SSs2", "SSYres", "beta", "n_data", "lam", "sum_e_cv2", "H", "r",
    "sum_e2", "SSp", "n_reg", "trust", "err_ready",
)  # fmt: skip

# float parameters ``prm``
K_INIT_S2, K_INIT_LAMBDA, K_W_GEN, K_W_PRUNE, K_METRIC_START = 0, 1, 2, 3, 4
K_ADD_THRESHOLD, K_PEN2, K_TAU, K_LAM_STEP, K_META_RATE, K_NORM_OUT = 5, 6, 7, 8, 9, 10
N_FLOAT_PARAMS = 11
# integer flags ``flg``
G_N_IN, G_GAUSSIAN, G_META, G_DIAG_ONLY, G_UPDATE_D, G_DIAG_D, G_TRACK, G_N_REG_NEW = range(8)
N_FLAGS = 8
# rows of the vector scratch ``vec`` (16, n_in + 1)
V_XMZ, V_S_OLD, V_EV, V_WS, V_S_NEW, V_XR, V_S_M, V_PS, V_DX, V_G, V_G2, V_ROWSQ = range(12)
V_MDX, V_XN = 12, 15
N_VEC = 16
UPDATE_THRESHOLD = 0.001  # intent.lwpr.UPDATE_THRESHOLD
NO_PREDICTION_CONF = 1e20  # intent.lwpr.NO_PREDICTION_CONF

# error_model="numpy": a float division by zero gives inf/nan as in the numpy reference (and
# costs no check), instead of raising ZeroDivisionError
_JIT = dict(cache=True, nogil=True, error_model="numpy")
# the small helpers and the per-sample step are inlined into their callers at numba's IR level:
# ~11% off the queue tick's CPU p50 in an alternating A/B (272 -> 241 us at load 4.4), at the
# same compile time (inlining the large RF update as well gained 2% more but doubled it)
_INLINE = dict(_JIT, inline="always")


@njit(**_INLINE)
def _activation(row, o, x, n, diag_d):
    """Quadratic form q = (x - c)' D (x - c) of one RF (only D's diagonal when it is diagonal)."""
    oc, od = o[C], o[D]
    q = 0.0
    if diag_d:
        for i in range(n):
            dx = x[i] - row[oc + i]
            q += row[od + i * (n + 1)] * (dx * dx)
        return q
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += row[od + i * n + j] * (x[j] - row[oc + j])
        q += acc * (x[i] - row[oc + i])
    return q


@njit(**_INLINE)
def _kernel(q, gaussian):
    """Activation w, dw/dq and d2w/dq2 of the quadratic form q."""
    if gaussian:
        w = math.exp(q * -0.5)
        return w, w * -0.5, w * 0.25
    base = 1.0 - 0.25 * q
    if base >= 0.0:
        return base * base, -0.5 * base, 0.125
    return 0.0, 0.0, 0.0


@njit(**_INLINE)
def _clip(v, lo, hi):
    return lo if v < lo else (hi if v > hi else v)


@njit(**_JIT)
def _update_metric(row, o, x, w, dwdq, ddwdqdq, e_cv, e, R, oml0, last_ok, prm, flg, vec, mat):
    """Step c of LWPR.md for one RF: a PRESS-gradient step on M (IDBD with meta), then H, r."""
    n = flg[G_N_IN]
    ms = prm[K_METRIC_START]
    oL, oN, oSS2, oSEC, oH, oRR = o[LAM], o[N_DATA], o[SS2], o[SEC], o[H], o[RR]
    s = vec[V_S_NEW]
    s_m = vec[V_S_M]
    Ps = vec[V_PS]
    hsum = 0.0
    for r in range(R):
        sm = s[r] if row[oN + r] * oml0 > ms else 0.0  # directions not yet counted: s = 0
        s_m[r] = sm
        Ps[r] = sm / row[oSS2 + r]
        hsum += (sm * sm) / row[oSS2 + r]
    h = w * hsum
    W = row[o[SUM_W]]
    if R == 1:
        E = row[oSEC]
    elif last_ok:
        E = row[oSEC + R - 1]
    else:
        E = row[oSEC + R - 2]
    tr = row[o[SUM_E2]] / (E + 1e-10)
    tr = tr * tr
    tr = tr * tr
    if tr > 1.0:
        tr = 1.0
    acc = 0.0
    for r in range(R):
        acc += (e * Ps[r]) * row[oH + r] + Ps[r] * Ps[r] * row[oRR + r]
    e_cv2 = e_cv * e_cv
    dJ1dw = (e_cv2 - E / W - 2.0 * acc) / W
    wW = w / W
    pen2 = prm[K_PEN2]
    meta = flg[G_META] != 0
    dd = 0.0
    if meta:  # the per-RF factor of the second derivative (Bank._ddJ1dwdw_terms)
        sPse = 0.0
        for r in range(R):
            sPse += s[r] * (e * Ps[r])
        dd = 2.0 * (e * e * h / w - e_cv2 / W) + E / (W * W)
        acc2 = 0.0
        for r in range(R):
            acc2 += 4.0 * ((e * Ps[r]) / W + Ps[r] * sPse) * row[oH + r]
        dd = (dd + acc2) / W
    dx = vec[V_DX]
    oc = o[C]
    for i in range(n):
        dx[i] = x[i] - row[oc + i]
    oM, oD, oA, oB, oHM = o[M], o[D], o[ALPHA], o[B], o[HM]
    rate = prm[K_META_RATE]
    if flg[G_DIAG_ONLY] != 0:
        d = n + 1
        g = vec[V_G]
        maxM = 0.0
        for i in range(n):
            Md = row[oM + i * d]
            aux = 2.0 * Md
            dx2 = dx[i] * dx[i]
            g[i] = aux * ((wW * pen2) * row[oD + i * d] + (dwdq * dJ1dw) * dx2)
            am = abs(Md)
            if i == 0 or am > maxM:
                maxM = am
        for i in range(n):
            Md = row[oM + i * d]
            if meta:
                aux = 2.0 * Md
                dqdM = (dx[i] * dx[i]) * aux
                dwdM = dqdM * dwdq
                ddwdMdM = ddwdqdq * dqdM * dqdM + 2.0 * dwdq * dx[i] * dx[i]
                ddJ2 = pen2 * (2.0 * row[oD + i * d] + aux * aux)
                g2 = wW * ddJ2 + ddwdMdM * dJ1dw + dwdM * dwdM * dd
                _idbd(row, oB + i * d, oHM + i * d, oA + i * d, rate, tr, g[i], g2)
            dM = row[oA + i * d] * tr * g[i]
            if dM > 0.1 * maxM:
                row[oA + i * d] = 0.5 * row[oA + i * d]
            else:
                Md = Md - dM
                row[oM + i * d] = Md
            row[oD + i * d] = Md * Md
    else:
        Mdx = vec[V_MDX]
        g = mat[1]
        maxM = 0.0
        for a in range(n):
            acc = 0.0
            for j in range(n):
                acc += row[oM + a * n + j] * dx[j]
            Mdx[a] = acc
        for a in range(n):
            for b in range(a, n):
                dqdM = 2.0 * Mdx[a] * dx[b]
                dJ2 = 0.0
                for i in range(n):
                    dJ2 += row[oM + a * n + i] * row[oD + i * n + b]
                g[a, b] = wW * ((2.0 * pen2) * dJ2) + (dqdM * dwdq) * dJ1dw
                am = abs(row[oM + a * n + b])
                if am > maxM:
                    maxM = am
        if meta:
            rowsq = vec[V_ROWSQ]
            for a in range(n):
                acc = 0.0
                for j in range(n):
                    acc += row[oM + a * n + j] * row[oM + a * n + j]
                rowsq[a] = acc
            for a in range(n):
                for b in range(a, n):
                    dqdM = 2.0 * Mdx[a] * dx[b]
                    dwdM = dqdM * dwdq
                    ddwdMdM = ddwdqdq * dqdM * dqdM + 2.0 * dwdq * (dx[b] * dx[b])
                    Mab = row[oM + a * n + b]
                    ddJ2 = (2.0 * pen2) * (row[oD + b * n + b] + rowsq[a] + Mab * Mab)
                    g2 = wW * ddJ2 + ddwdMdM * dJ1dw + dwdM * dwdM * dd
                    j = a * n + b
                    _idbd(row, oB + j, oHM + j, oA + j, rate, tr, g[a, b], g2)
        for a in range(n):
            for b in range(a, n):
                j = a * n + b
                dM = row[oA + j] * tr * g[a, b]
                if dM > 0.1 * maxM:
                    row[oA + j] = 0.5 * row[oA + j]
                else:
                    row[oM + j] = row[oM + j] - dM
        for i in range(n):  # D = M'M
            for j in range(n):
                acc = 0.0
                for k in range(n):
                    acc += row[oM + k * n + i] * row[oM + k * n + j]
                row[oD + i * n + j] = acc
    one_mh = 1.0 - h
    fH = ((w / one_mh) * e_cv) * tr
    fr = ((w * w * e_cv2) / one_mh) * tr
    for r in range(R):
        lr = row[oL + r] if row[oN + r] * oml0 > ms else 1.0
        sm = s_m[r]
        row[oH + r] = row[oH + r] * lr + sm * fH
        row[oRR + r] = row[oRR + r] * lr + (sm * sm) * fr


@njit(**_INLINE)
def _idbd(row, ib, ih, ia, rate, tr, g, g2):
    """Incremental delta-bar-delta on one element of M (b, hM, alpha at columns ib, ih, ia)."""
    b_new = _clip(row[ib] - _clip(rate * tr * g * row[ih], -0.1, 0.1), -10.0, 10.0)
    a_new = math.exp(b_new)
    row[ih] = row[ih] * max(1.0 - a_new * g2 * tr, 0.0) - a_new * tr * g
    row[ib] = b_new
    row[ia] = a_new


@njit(**_JIT)
def _update_rf(row, o, x, y, w, dwdq, ddwdqdq, prm, flg, vec, mat):
    """Steps a-e of LWPR.md on one active RF (its packed row, in place); returns its
    post-update fit (beta0 + f) and whether it is trustworthy."""
    n = flg[G_N_IN]
    R = int(row[o[N_REG]])
    oL, oN, oSW = o[LAM], o[N_DATA], o[SUM_W]
    lam0 = row[oL]
    nd0 = row[oN]
    lam_last = row[oL + R - 1]
    nd_last = row[oN + R - 1]
    # a. weighted means with forgetting
    swl = row[oSW] * lam0
    inv = 1.0 / (swl + w)
    oMX, oVX, oB0 = o[MEAN_X], o[VAR_X], o[BETA0]
    xmz = vec[V_XMZ]
    for i in range(n):
        mx = (row[oMX + i] * swl + w * x[i]) * inv
        row[oMX + i] = mx
        xmz[i] = x[i] - mx
    beta0 = (row[oB0] * swl + w * y) * inv
    row[oB0] = beta0
    ymz = y - beta0
    for i in range(n):
        row[oVX + i] = (row[oVX + i] * swl + w * (xmz[i] * xmz[i])) * inv
    # b. PLS: project with the old U, P
    oU, oP, oBeta = o[U], o[P], o[BETA]
    xres = mat[0]
    s_old = vec[V_S_OLD]
    for i in range(n):
        xres[0, i] = xmz[i]
    for r in range(R):
        acc = 0.0
        for i in range(n):
            acc += row[oU + r * n + i] * xres[r, i]
        s_old[r] = acc
        if r + 1 < R:
            for i in range(n):
                xres[r + 1, i] = xres[r, i] - row[oP + r * n + i] * acc
    # ev[0] = y~ (target of direction 1), ev[r + 1] = e_cv of direction r (old betas)
    ev = vec[V_EV]
    ev[0] = ymz
    cum = 0.0
    for r in range(R):
        cum = row[oBeta + r] * s_old[r] + cum
        ev[r + 1] = ymz - cum
    oSS2, oSY, oSXY, oSSX = o[SS2], o[SSY], o[SXY], o[SSX]
    ssp_inc = 0.0
    for r in range(R):
        lr = row[oL + r]
        so = s_old[r]
        t = ev[r]
        wsr = w * so
        row[oSW + r] = row[oSW + r] * lr + w
        row[oSS2 + r] = row[oSS2 + r] * lr + so * wsr
        row[oSY + r] = row[oSY + r] * lr + t * wsr
        ls = 0.9 + 0.1 * lr
        wt = w * t
        un = 0.0
        for i in range(n):
            v = row[oSXY + r * n + i] * ls + wt * xres[r, i]
            row[oSXY + r * n + i] = v
            un += v * v
        if un > 1e-24:
            sq = math.sqrt(un)
            for i in range(n):
                row[oU + r * n + i] = row[oSXY + r * n + i] / sq
        is2 = 1.0 / row[oSS2 + r]
        for i in range(n):
            v = row[oSSX + r * n + i] * lr + wsr * xres[r, i]
            row[oSSX + r * n + i] = v
            row[oP + r * n + i] = v * is2
        row[oBeta + r] = row[oSY + r] * is2
        ssp_inc += wsr * wsr * is2
    oSSP = o[SSP]
    row[oSSP] = row[oSSP] * lam_last + ssp_inc
    # project again with the new U, P
    s_new = vec[V_S_NEW]
    xr = vec[V_XR]
    for i in range(n):
        xr[i] = xmz[i]
    for r in range(R):
        acc = 0.0
        for i in range(n):
            acc += row[oU + r * n + i] * xr[i]
        s_new[r] = acc
        if r + 1 < R:
            for i in range(n):
                xr[i] = xr[i] - row[oP + r * n + i] * acc
    last_ok = nd_last > 2.0 * n
    n_use = R if last_ok else R - 1  # the last direction counts once its n_data > 2N
    ypred = 0.0
    for r in range(n_use):
        ypred += row[oBeta + r] * s_new[r]
    e_cv_R = ev[max(n_use - 1, 0) + 1]
    e = ymz - ypred
    oml0 = 1.0 - lam0
    err_on = nd0 * oml0 > prm[K_METRIC_START]
    if err_on:
        oE2, oSEC = o[SUM_E2], o[SEC]
        row[oE2] = row[oE2] * lam_last + w * e * e
        for r in range(R):
            ec = ev[r + 1]
            row[oSEC + r] = row[oSEC + r] * row[oL + r] + w * ec * ec
        row[o[ERR_READY]] = 1.0
    if nd0 > 2.0 * n:
        row[o[TRUST]] = 1.0
    trust = row[o[TRUST]]
    yp = ypred + beta0
    # c. distance metric
    if err_on and flg[G_UPDATE_D] != 0:
        _update_metric(row, o, x, w, dwdq, ddwdqdq, e_cv_R, e, R, oml0, last_ok, prm, flg, vec, mat)
    # d. add a PLS direction
    if R < n and nd_last * (1.0 - lam_last) > 0.5:
        oSEC = o[SEC]
        if R > 1:
            mse_r1 = row[oSEC + R - 2] / row[oSW + R - 2] + 1e-10
            mse_r = row[oSEC + R - 1] / row[oSW + R - 1] + 1e-10
        else:
            mse_r = mse_r1 = row[oSEC] / row[oSW] + 1e-10
        if mse_r < prm[K_ADD_THRESHOLD] * mse_r1 and nd_last > 0.99 * row[oN]:
            r = R
            for i in range(n):
                row[oU + r * n + i] = 0.0
                row[oP + r * n + i] = 0.0
                row[oSXY + r * n + i] = 0.0
                row[oSSX + r * n + i] = 0.0
            row[oU + r * n + r] = 1.0
            row[oP + r * n + r] = 1.0
            for f in (SSY, BETA, N_DATA, SEC, H, RR):
                row[o[f] + r] = 0.0
            row[oSS2 + r] = prm[K_INIT_S2]
            row[oSW + r] = 1e-10
            row[oL + r] = prm[K_INIT_LAMBDA]
            row[o[N_REG]] = r + 1
            row[oSSP] = 0.0
    # e. forgetting schedule over the directions in use (after a possible addition)
    tau, lam_step = prm[K_TAU], prm[K_LAM_STEP]
    for r in range(int(row[o[N_REG]])):
        lr = row[oL + r]
        row[oN + r] = row[oN + r] * lr + 1.0
        row[oL + r] = lr * tau + lam_step
    return yp, trust


@njit(**_JIT)
def _add_or_prune(rows, b, n_rfs, valid, cap_hits, n_pruned, o, x, y, w_all, m, prm, flg, fresh):
    """Step 4 for sub-model b after its RFs learned the sample (``w_all[:m]`` their activations
    before it): a new RF at x where none is activated above w_gen, else prune an overlapping
    pair (the one with the smaller trace of D)."""
    n = flg[G_N_IN]
    w_gen = prm[K_W_GEN]
    w_max = 0.0
    i_max = 0
    for i in range(m):
        if w_all[i] > w_max:
            w_max = w_all[i]
            i_max = i
    if w_max <= w_gen:
        k = n_rfs[b]
        if k >= rows.shape[1]:
            cap_hits[b] += 1
            return
        new = rows[b, k]
        src = rows[b, i_max]
        if m > 0 and w_max > 0.1 * w_gen and src[o[TRUST]] > 0.0:
            new[:] = fresh[int(src[o[N_REG]])]
            for j in range(o[D], o[ALPHA] + n * n):  # D, M, alpha are adjacent fields
                new[j] = src[j]
            new[o[BETA0]] = src[o[BETA0]]
            oA, oB = o[ALPHA], o[B]
            for i in range(n):
                for j in range(n):
                    new[oB + i * n + j] = math.log(new[oA + i * n + j] + 1e-10) if j >= i else 0.0
        else:
            new[:] = fresh[flg[G_N_REG_NEW]]
            new[o[BETA0]] = y
        for i in range(n):
            new[o[C] + i] = x[i]
        n_rfs[b] = k + 1
        valid[b, k] = 1.0
        return
    if prm[K_W_PRUNE] >= 1.0 or m < 2:
        return
    i_sec = 0
    w_sec = -2.0
    for i in range(m):
        wi = -1.0 if i == i_max else w_all[i]
        if wi > w_sec:
            w_sec = wi
            i_sec = i
    if w_sec <= prm[K_W_PRUNE]:
        return
    od = o[D]
    tr_max = 0.0
    tr_sec = 0.0
    for i in range(n):
        tr_max += rows[b, i_max, od + i * (n + 1)]
        tr_sec += rows[b, i_sec, od + i * (n + 1)]
    gone = i_max if tr_max < tr_sec else i_sec
    last = m - 1
    if gone < last:
        rows[b, gone, :] = rows[b, last, :]
    n_rfs[b] = last
    valid[b, last] = 0.0
    n_pruned[b] += 1


@njit(**_INLINE)
def _learn(rows, b, n_rfs, valid, cap_hits, n_pruned, o, xn, yn, prm, flg, fresh, wbuf, vec, mat):
    """One normalised sample (xn, yn) through sub-model b: activations, every RF above the
    update threshold learns, then add or prune; returns the reference's update value."""
    n = flg[G_N_IN]
    gaussian = flg[G_GAUSSIAN] != 0
    diag_d = flg[G_DIAG_D] != 0
    m = n_rfs[b]
    wa = wbuf[0]
    d1 = wbuf[1]
    d2 = wbuf[2]
    for i in range(m):
        w, dw, ddw = _kernel(_activation(rows[b, i], o, xn, n, diag_d), gaussian)
        wa[i] = w
        d1[i] = dw
        d2[i] = ddw
    num = 0.0
    den = 0.0
    for i in range(m):
        w = wa[i]
        if w > UPDATE_THRESHOLD:
            yp, trust = _update_rf(rows[b, i], o, xn, yn, w, d1[i], d2[i], prm, flg, vec, mat)
            wt = w * trust
            num += wt * yp
            den += wt
    _add_or_prune(rows, b, n_rfs, valid, cap_hits, n_pruned, o, xn, yn, wa, m, prm, flg, fresh)
    return num / den if den > 0.0 else 0.0


@njit(**_JIT)
def _predict(rows, b, m, o, X, cutoff, with_conf, flg, norm_in, scale, mean, conf, trusted, vec):
    """Sub-model b's (first m RFs) prediction, one-sigma confidence and trusted flag at the raw
    rows X (normalised by norm_in here), outputs scaled by ``scale`` (norm_out)."""
    n = flg[G_N_IN]
    gaussian = flg[G_GAUSSIAN] != 0
    diag_d = flg[G_DIAG_D] != 0
    oN, oNR, oU, oP, oBeta, oSS2 = o[N_DATA], o[N_REG], o[U], o[P], o[BETA], o[SS2]
    oMX, oB0, oSEC, oSW, oSSP = o[MEAN_X], o[BETA0], o[SEC], o[SUM_W], o[SSP]
    oT, oER = o[TRUST], o[ERR_READY]
    xn = vec[V_XN]
    xr = vec[V_XR]
    for j in range(X.shape[0]):
        for i in range(n):
            xn[i] = X[j, i] / norm_in[i]
        sum_w = 0.0
        sum_wy = 0.0
        sum_tot = 0.0
        any_ready = False
        for k in range(m):
            row = rows[b, k]
            if row[oT] <= 0.0:
                continue
            w = _kernel(_activation(row, o, xn, n, diag_d), gaussian)[0]
            if not w > cutoff:
                continue
            R = int(row[oNR])
            n_use = R - 1 if row[oN + R - 1] <= 2.0 * n else R
            if n_use < 1:
                n_use = 1
            for i in range(n):
                xr[i] = xn[i] - row[oMX + i]
            yk = row[oB0]
            s2 = 0.0
            for r in range(n_use):
                s = 0.0
                for i in range(n):
                    s += row[oU + r * n + i] * xr[i]
                if r + 1 < n_use:
                    for i in range(n):
                        xr[i] = xr[i] - row[oP + r * n + i] * s
                yk += s * row[oBeta + r]
                s2 += s * s * (1.0 / row[oSS2 + r])
            sum_w += w
            wy = w * yk
            sum_wy += wy
            if with_conf:
                den = row[oSW + n_use - 1] - row[oSSP]
                gamma = row[oSEC + n_use - 1] / den if den != 0.0 else 0.0
                sum_tot += w * (gamma * (1.0 + w * s2)) + wy * yk
                if row[oER] > 0.0:
                    any_ready = True
        if sum_w > 0.0:
            mu = sum_wy / sum_w
            if not math.isfinite(mu):
                mu = 0.0
        else:
            mu = 0.0
        mean[j] = mu * scale
        if with_conf:
            if sum_w > 0.0:
                total = sum_tot - sum_wy * (sum_wy / sum_w)
                c = math.sqrt(abs(total)) / sum_w
                if not math.isfinite(c):
                    c = NO_PREDICTION_CONF
            else:
                c = NO_PREDICTION_CONF
            conf[j] = c * scale
            trusted[j] = any_ready


@njit(**_INLINE)
def _input_stats(b, n_data, mean_x, var_x, x):
    """The model-level running mean and variance of the raw input (statistics only)."""
    cnt = float(n_data[b] - 1)
    inv_n1 = 1.0 / (cnt + 1.0)
    for i in range(x.shape[0]):
        mx = (mean_x[b, i] * cnt + x[i]) * inv_n1
        mean_x[b, i] = mx
        dev = x[i] - mx
        var_x[b, i] = (var_x[b, i] * cnt + dev * dev) * inv_n1


# ---------------------------------------------------------------------- entry points
_STATE = (
    "float64[:, :, ::1], int64[::1], float64[:, ::1], int64[::1], int64[::1], int64[::1], "
    "float64[:, ::1], float64[:, ::1]"
)  # rows, n_rfs, valid, capacity_hits, n_pruned, n_data, mean_x, var_x
_CONST = "int64[::1], float64[::1], int64[::1], float64[:, ::1], float64[::1]"
# offsets, float params, flags, fresh rows (R = 0..N), norm_in
_WORK = "float64[:, ::1], float64[:, ::1], float64[:, :, ::1]"  # wbuf, vec, mat

SIGNATURES = {
    "bank_learn": f"void({_STATE}, {_CONST}, {_WORK}, float64[:, ::1], float64[:, ::1], "
    "float64[:, ::1])",
    "bank_predict": f"void({_STATE}, {_CONST}, {_WORK}, int64, float64[:, ::1], float64, boolean, "
    "float64[::1], float64[::1], boolean[::1])",
    "queue_tick": f"void({_STATE}, {_CONST}, {_WORK}, int64[::1], int64, int64, "
    "float64[:, :, ::1], float64[:, ::1], float64[:, :, ::1], float64, float64[:, ::1], "
    "float64[:, ::1], boolean[:, ::1], int64[::1], boolean)",
}


@njit(SIGNATURES["bank_learn"], **_JIT)
def bank_learn(
    rows, n_rfs, valid, cap_hits, n_pruned, n_data, mean_x, var_x,
    o, prm, flg, fresh, norm_in, wbuf, vec, mat, X, Y, value,
):  # fmt: skip
    """Learn the raw samples X (S, N) with targets Y (S, B) in order, every sample in every
    sub-model b (the standalone LWPR's outputs, which share the input); ``value`` (S, B) gets
    each sample's update values in output units."""
    n = flg[G_N_IN]
    norm_out = prm[K_NORM_OUT]
    xn = vec[V_XN]
    for s in range(X.shape[0]):
        x = X[s]
        for i in range(n):
            xn[i] = x[i] / norm_in[i]
        for b in range(rows.shape[0]):
            n_data[b] += 1
            if flg[G_TRACK] != 0:
                _input_stats(b, n_data, mean_x, var_x, x)
            value[s, b] = norm_out * _learn(
                rows, b, n_rfs, valid, cap_hits, n_pruned, o, xn, Y[s, b] / norm_out,
                prm, flg, fresh, wbuf, vec, mat,
            )  # fmt: skip


@njit(SIGNATURES["bank_predict"], **_JIT)
def bank_predict(
    rows, n_rfs, valid, cap_hits, n_pruned, n_data, mean_x, var_x,
    o, prm, flg, fresh, norm_in, wbuf, vec, mat, b, X, cutoff, with_conf, mean, conf, trusted,
):  # fmt: skip
    """Sub-model b's predictions (and, with ``with_conf``, confidences and trusted flags) at the
    raw rows X (n, N), in output units."""
    _predict(rows, b, n_rfs[b], o, X, cutoff, with_conf, flg, norm_in, prm[K_NORM_OUT], mean,
             conf, trusted, vec)  # fmt: skip


@njit(SIGNATURES["queue_tick"], **_JIT)
def queue_tick(
    rows, n_rfs, valid, cap_hits, n_pruned, n_data, mean_x, var_x,
    o, prm, flg, fresh, norm_in, wbuf, vec, mat,
    retired, k, front, X, Y, C, cutoff, mean, conf, trusted, front_n_rfs, rotate,
):  # fmt: skip
    """One tick of a model queue of G groups of k models (bank row g * k + slot): every model of
    group g learns X[g] (S, N) / Y[g] (S,) in order (S may be 0), group g's front model (slot
    ``front``) predicts its candidate rows C[g] (n, N; n may be 0) into mean/conf/trusted[g],
    ``front_n_rfs[g]`` gets its RF count, then, with ``rotate``, every group's front model is
    retired (its capacity hits added to ``retired[g]``) and emptied."""
    n = flg[G_N_IN]
    norm_out = prm[K_NORM_OUT]
    G = X.shape[0]
    xn = vec[V_XN]
    for g in range(G):
        for j in range(k):
            b = g * k + j
            for s in range(X.shape[1]):
                for i in range(n):
                    xn[i] = X[g, s, i] / norm_in[i]
                n_data[b] += 1
                _learn(rows, b, n_rfs, valid, cap_hits, n_pruned, o, xn, Y[g, s] / norm_out,
                       prm, flg, fresh, wbuf, vec, mat)  # fmt: skip
    for g in range(C.shape[0]):
        b = g * k + front
        _predict(rows, b, n_rfs[b], o, C[g], cutoff, True, flg, norm_in, norm_out, mean[g],
                 conf[g], trusted[g], vec)  # fmt: skip
    for g in range(G):
        front_n_rfs[g] = n_rfs[g * k + front]
    if rotate:
        for g in range(G):
            b = g * k + front
            retired[g] += cap_hits[b]
            n_rfs[b] = 0
            valid[b, :] = 0.0
            cap_hits[b] = 0
            n_pruned[b] = 0
            n_data[b] = 0
            mean_x[b, :] = 0.0
            var_x[b, :] = 0.0


def scratch(n_in: int, capacity: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Fresh scratch buffers (wbuf, vec, mat) for a bank of ``n_in`` inputs and ``capacity``
    RFs per sub-model; one set per bank, so banks in different threads never share them."""
    return np.zeros((3, capacity)), np.zeros((N_VEC, n_in + 1)), np.zeros((2, n_in, n_in))
