"""
Sliding-window least squares of Eqs. (16)-(18), O(1) per sample, for the adaptive observers.

What is regressed on what (docs/control.md, "Eq. (17)"): each control sample k contributes the
pair (X_k, w_k) with

    w_k = (x_hat_b(t_{k+1}) - x_hat_b(t_k)) / h - G(x_a) u_k
        = (1/h) * integral over the sample of [Lambda-hat X-hat + L_b eps] dt,

the observer's measured "acceleration minus known input" (Eq. (17) over one sample, divided by
the sample length h so that it is a rate, keeping the innovation term L_b eps that the printed
Eq. (17) subtracts), and X_k = [x_hat_mid; 1] with x_hat_mid the mean of x_hat at both ends of
the sample. The fit minimises

    sum over the window of |w_k - Lambda X_k|^2 + n * |Lambda_1 Sigma|^2_F,

Eq. (16) with a ridge on the state columns Lambda_1 only: Sigma = diag(sigma_q, sigma_q,
sigma_qd, sigma_qd) is an excitation floor (positions and velocities whose window spread is
well below sigma contribute little), in physical units, so the regularisation does not depend
on how the data are scaled. With the offset column (AADRC) the solve is done on window-centred
data, which decouples the offset from Lambda_1 exactly (the unregularised solution equals
Eq. (18)); without it (ASSC) the raw second moments are used.

Running sums over a ring buffer hold the window. Data enter the sums relative to an anchor
point (the window mean at the last exact resummation), which keeps the cancellation in
"second moment minus mean squared" small while the sun creeps; every time the ring wraps
(every window length) the sums are recomputed exactly from the ring, which bounds the round-off
drift over a 43.2 M-step day.

The condition number reported is the exact 2-norm condition number (cyclic Jacobi eigenvalues)
of the matrix actually factorised, Sigma^-1 (Gram) Sigma^-1 + I, computed every
``cond_every_steps`` solves and held in between.
"""

import math

from solartrack_core import jit

# State layout of the least-squares block inside the adaptive controllers' state vector.
ST_COUNT = 24
ST_HEAD = 25
ST_ANCHOR = 29
ST_SUM_D = 33
ST_SUM_DD = 37
ST_SUM_Z = 53
ST_SUM_DZ = 55
ST_LS_REJECTED = 63
ST_SCRATCH = 64
N_SCRATCH = 16
# Slots the controller keeps for itself between the scratch area and the ring.
ST_EXTRA = ST_SCRATCH + N_SCRATCH
N_EXTRA = 4
ST_RING = ST_EXTRA + N_EXTRA
RING_STRIDE = 6


@jit.njit(cache=True, error_model='numpy')
def _accumulate(st, base, sign):
    """Add (sign = +1) or remove (sign = -1) the ring sample at ``base`` from the sums."""
    d0 = st[base] - st[ST_ANCHOR]
    d1 = st[base + 1] - st[ST_ANCHOR + 1]
    d2 = st[base + 2] - st[ST_ANCHOR + 2]
    d3 = st[base + 3] - st[ST_ANCHOR + 3]
    z0 = st[base + 4]
    z1 = st[base + 5]
    st[ST_SUM_D] += sign * d0
    st[ST_SUM_D + 1] += sign * d1
    st[ST_SUM_D + 2] += sign * d2
    st[ST_SUM_D + 3] += sign * d3
    # Upper triangle of the 4 x 4 second moment, row-major.
    st[ST_SUM_DD + 0] += sign * d0 * d0
    st[ST_SUM_DD + 1] += sign * d0 * d1
    st[ST_SUM_DD + 2] += sign * d0 * d2
    st[ST_SUM_DD + 3] += sign * d0 * d3
    st[ST_SUM_DD + 5] += sign * d1 * d1
    st[ST_SUM_DD + 6] += sign * d1 * d2
    st[ST_SUM_DD + 7] += sign * d1 * d3
    st[ST_SUM_DD + 10] += sign * d2 * d2
    st[ST_SUM_DD + 11] += sign * d2 * d3
    st[ST_SUM_DD + 15] += sign * d3 * d3
    st[ST_SUM_Z] += sign * z0
    st[ST_SUM_Z + 1] += sign * z1
    st[ST_SUM_DZ + 0] += sign * d0 * z0
    st[ST_SUM_DZ + 1] += sign * d0 * z1
    st[ST_SUM_DZ + 2] += sign * d1 * z0
    st[ST_SUM_DZ + 3] += sign * d1 * z1
    st[ST_SUM_DZ + 4] += sign * d2 * z0
    st[ST_SUM_DZ + 5] += sign * d2 * z1
    st[ST_SUM_DZ + 6] += sign * d3 * z0
    st[ST_SUM_DZ + 7] += sign * d3 * z1


@jit.njit(cache=True, error_model='numpy')
def resum(st, count):
    """
    Recompute the window sums exactly from the ring, re-anchored at the window mean.

    Parameters
    ----------
    st : numpy.ndarray
        Controller state (modified in place).
    count : int
        Number of valid samples, stored at ring slots 0 .. count - 1.

    """
    for i in range(4):
        mean = 0.0
        for k in range(count):
            mean += st[ST_RING + RING_STRIDE * k + i]
        st[ST_ANCHOR + i] = mean / count if count > 0 else st[ST_ANCHOR + i]
    for i in range(ST_SUM_D, ST_SUM_DZ + 8):
        st[i] = 0.0
    for k in range(count):
        _accumulate(st, ST_RING + RING_STRIDE * k, 1.0)


@jit.njit(cache=True, error_model='numpy')
def push(st, n_window, x0, x1, x2, x3, w0, w1):
    """
    Append one sample (X, w) to the window, dropping the oldest once the window is full.

    Parameters
    ----------
    st : numpy.ndarray
        Controller state (modified in place).
    n_window : int
        Window length in samples.
    x0, x1, x2, x3 : float
        Regressor state x_hat_mid = [q1, q2, q1dot, q2dot]. [rad, rad/s]
    w0, w1 : float
        Regressand w per axis. [rad/s^2]

    """
    head = int(st[ST_HEAD])
    count = int(st[ST_COUNT])
    base = ST_RING + RING_STRIDE * head
    if count == n_window:
        _accumulate(st, base, -1.0)
    else:
        count += 1
        st[ST_COUNT] = count
    st[base] = x0
    st[base + 1] = x1
    st[base + 2] = x2
    st[base + 3] = x3
    st[base + 4] = w0
    st[base + 5] = w1
    _accumulate(st, base, 1.0)
    head += 1
    if head == n_window:
        head = 0
        resum(st, count)
    st[ST_HEAD] = head


@jit.njit(cache=True, error_model='numpy')
def _jacobi_cond(st, base):
    """Return the 2-norm condition number of the symmetric 4 x 4 matrix at ``base`` (full)."""
    for _sweep in range(12):
        off = 0.0
        diag = 0.0
        for p in range(4):
            diag += st[base + 5 * p] ** 2
            for q in range(p + 1, 4):
                off += st[base + 4 * p + q] ** 2
        if off <= 1e-30 * diag:
            break
        for p in range(3):
            for q in range(p + 1, 4):
                apq = st[base + 4 * p + q]
                if abs(apq) <= 1e-300:
                    continue
                app = st[base + 5 * p]
                aqq = st[base + 5 * q]
                theta = (aqq - app) / (2.0 * apq)
                t = 1.0 / (abs(theta) + math.sqrt(theta * theta + 1.0))
                if theta < 0.0:
                    t = -t
                c = 1.0 / math.sqrt(t * t + 1.0)
                s = t * c
                st[base + 5 * p] = app - t * apq
                st[base + 5 * q] = aqq + t * apq
                st[base + 4 * p + q] = 0.0
                st[base + 4 * q + p] = 0.0
                for r in range(4):
                    if r != p and r != q:
                        arp = st[base + 4 * r + p]
                        arq = st[base + 4 * r + q]
                        st[base + 4 * r + p] = c * arp - s * arq
                        st[base + 4 * p + r] = c * arp - s * arq
                        st[base + 4 * r + q] = s * arp + c * arq
                        st[base + 4 * q + r] = s * arp + c * arq
    lo = st[base]
    hi = st[base]
    for p in range(1, 4):
        lo = min(lo, st[base + 5 * p])
        hi = max(hi, st[base + 5 * p])
    if not lo > 0.0:
        return math.inf
    return hi / lo


@jit.njit(cache=True, error_model='numpy')
def solve(st, sigma, p_sigma, offset_column, lam_base, want_cond):
    """
    Solve the regularised normal equations (Eq. (18) with a ridge) for Lambda-hat.

    The 4 x 4 system is factorised by an unrolled Cholesky decomposition on scalars (no
    memory traffic in the hot path); the matrix is copied to the scratch area only when the
    condition number is due.

    Parameters
    ----------
    st : numpy.ndarray
        Controller state; Lambda-hat is written at ``lam_base`` (2 x 5 or 2 x 4, row-major)
        only when the solve succeeds.
    sigma : numpy.ndarray
        Params array holding the ridge scales (sigma_q, sigma_q, sigma_qd, sigma_qd).
    p_sigma : int
        Offset of the ridge scales in ``sigma``.
    offset_column : bool
        True for the AADRC regressor [x_hat; 1], False for the ASSC regressor x_hat.
    lam_base : int
        Offset of Lambda-hat in ``st``.
    want_cond : bool
        Also compute the condition number of the factorised matrix.

    Returns
    -------
    tuple
        (ok, cond): ok is False when the factorisation or the result is not finite (the
        previous Lambda-hat is then kept); cond is the condition number or -1.0 if not asked.

    """
    count = st[ST_COUNT]
    if count < 1.0:
        return False, -1.0
    inv_n = 1.0 / count
    s0 = sigma[p_sigma]
    s1 = sigma[p_sigma + 1]
    s2 = sigma[p_sigma + 2]
    s3 = sigma[p_sigma + 3]
    e0 = st[ST_SUM_D] * inv_n
    e1 = st[ST_SUM_D + 1] * inv_n
    e2 = st[ST_SUM_D + 2] * inv_n
    e3 = st[ST_SUM_D + 3] * inv_n
    z0 = st[ST_SUM_Z] * inv_n
    z1 = st[ST_SUM_Z + 1] * inv_n
    a0 = st[ST_ANCHOR]
    a1 = st[ST_ANCHOR + 1]
    a2 = st[ST_ANCHOR + 2]
    a3 = st[ST_ANCHOR + 3]
    dd = ST_SUM_DD
    if offset_column:
        m00 = st[dd] * inv_n - e0 * e0
        m01 = st[dd + 1] * inv_n - e0 * e1
        m02 = st[dd + 2] * inv_n - e0 * e2
        m03 = st[dd + 3] * inv_n - e0 * e3
        m11 = st[dd + 5] * inv_n - e1 * e1
        m12 = st[dd + 6] * inv_n - e1 * e2
        m13 = st[dd + 7] * inv_n - e1 * e3
        m22 = st[dd + 10] * inv_n - e2 * e2
        m23 = st[dd + 11] * inv_n - e2 * e3
        m33 = st[dd + 15] * inv_n - e3 * e3
        q00 = st[ST_SUM_DZ] * inv_n - e0 * z0
        q01 = st[ST_SUM_DZ + 1] * inv_n - e0 * z1
        q10 = st[ST_SUM_DZ + 2] * inv_n - e1 * z0
        q11 = st[ST_SUM_DZ + 3] * inv_n - e1 * z1
        q20 = st[ST_SUM_DZ + 4] * inv_n - e2 * z0
        q21 = st[ST_SUM_DZ + 5] * inv_n - e2 * z1
        q30 = st[ST_SUM_DZ + 6] * inv_n - e3 * z0
        q31 = st[ST_SUM_DZ + 7] * inv_n - e3 * z1
    else:
        # x x^T = d d^T + d a^T + a d^T + a a^T, x = a + d.
        m00 = st[dd] * inv_n + 2.0 * e0 * a0 + a0 * a0
        m01 = st[dd + 1] * inv_n + e0 * a1 + a0 * e1 + a0 * a1
        m02 = st[dd + 2] * inv_n + e0 * a2 + a0 * e2 + a0 * a2
        m03 = st[dd + 3] * inv_n + e0 * a3 + a0 * e3 + a0 * a3
        m11 = st[dd + 5] * inv_n + 2.0 * e1 * a1 + a1 * a1
        m12 = st[dd + 6] * inv_n + e1 * a2 + a1 * e2 + a1 * a2
        m13 = st[dd + 7] * inv_n + e1 * a3 + a1 * e3 + a1 * a3
        m22 = st[dd + 10] * inv_n + 2.0 * e2 * a2 + a2 * a2
        m23 = st[dd + 11] * inv_n + e2 * a3 + a2 * e3 + a2 * a3
        m33 = st[dd + 15] * inv_n + 2.0 * e3 * a3 + a3 * a3
        q00 = st[ST_SUM_DZ] * inv_n + a0 * z0
        q01 = st[ST_SUM_DZ + 1] * inv_n + a0 * z1
        q10 = st[ST_SUM_DZ + 2] * inv_n + a1 * z0
        q11 = st[ST_SUM_DZ + 3] * inv_n + a1 * z1
        q20 = st[ST_SUM_DZ + 4] * inv_n + a2 * z0
        q21 = st[ST_SUM_DZ + 5] * inv_n + a2 * z1
        q30 = st[ST_SUM_DZ + 6] * inv_n + a3 * z0
        q31 = st[ST_SUM_DZ + 7] * inv_n + a3 * z1
    # Normalise by the ridge scales and add the ridge: Sigma^-1 M Sigma^-1 + I.
    m00 = m00 / (s0 * s0) + 1.0
    m01 = m01 / (s0 * s1)
    m02 = m02 / (s0 * s2)
    m03 = m03 / (s0 * s3)
    m11 = m11 / (s1 * s1) + 1.0
    m12 = m12 / (s1 * s2)
    m13 = m13 / (s1 * s3)
    m22 = m22 / (s2 * s2) + 1.0
    m23 = m23 / (s2 * s3)
    m33 = m33 / (s3 * s3) + 1.0
    cond = -1.0
    if want_cond:
        w = ST_SCRATCH
        st[w] = m00
        st[w + 1] = m01
        st[w + 2] = m02
        st[w + 3] = m03
        st[w + 4] = m01
        st[w + 5] = m11
        st[w + 6] = m12
        st[w + 7] = m13
        st[w + 8] = m02
        st[w + 9] = m12
        st[w + 10] = m22
        st[w + 11] = m23
        st[w + 12] = m03
        st[w + 13] = m13
        st[w + 14] = m23
        st[w + 15] = m33
        cond = _jacobi_cond(st, w)
    entries = (abs(m00) + abs(m01) + abs(m02) + abs(m03) + abs(m11) + abs(m12) + abs(m13)
               + abs(m22) + abs(m23) + abs(m33))
    if not entries < math.inf:
        return False, cond
    # Cholesky M = U^T U (M >= I in exact arithmetic; the checks catch NaN).
    if not m00 > 0.0:
        return False, cond
    u00 = math.sqrt(m00)
    u01 = m01 / u00
    u02 = m02 / u00
    u03 = m03 / u00
    t = m11 - u01 * u01
    if not t > 0.0:
        return False, cond
    u11 = math.sqrt(t)
    u12 = (m12 - u01 * u02) / u11
    u13 = (m13 - u01 * u03) / u11
    t = m22 - u02 * u02 - u12 * u12
    if not t > 0.0:
        return False, cond
    u22 = math.sqrt(t)
    u23 = (m23 - u02 * u03 - u12 * u13) / u22
    t = m33 - u03 * u03 - u13 * u13 - u23 * u23
    if not t > 0.0:
        return False, cond
    u33 = math.sqrt(t)
    ncols = 5 if offset_column else 4
    l00, l01, l02, l03 = _back_substitute(q00 / s0, q10 / s1, q20 / s2, q30 / s3, u00, u01,
                                          u02, u03, u11, u12, u13, u22, u23, u33)
    l10, l11, l12, l13 = _back_substitute(q01 / s0, q11 / s1, q21 / s2, q31 / s3, u00, u01,
                                          u02, u03, u11, u12, u13, u22, u23, u33)
    l00 /= s0
    l01 /= s1
    l02 /= s2
    l03 /= s3
    l10 /= s0
    l11 /= s1
    l12 /= s2
    l13 /= s3
    total = (abs(l00) + abs(l01) + abs(l02) + abs(l03) + abs(l10) + abs(l11) + abs(l12)
             + abs(l13))
    if not total < math.inf:
        return False, cond
    st[lam_base] = l00
    st[lam_base + 1] = l01
    st[lam_base + 2] = l02
    st[lam_base + 3] = l03
    st[lam_base + ncols] = l10
    st[lam_base + ncols + 1] = l11
    st[lam_base + ncols + 2] = l12
    st[lam_base + ncols + 3] = l13
    if offset_column:
        # Intercept of the centred fit: z_bar - Lambda_1 x_bar, x_bar = anchor + d_bar.
        x0 = a0 + e0
        x1 = a1 + e1
        x2 = a2 + e2
        x3 = a3 + e3
        st[lam_base + 4] = z0 - (l00 * x0 + l01 * x1 + l02 * x2 + l03 * x3)
        st[lam_base + 9] = z1 - (l10 * x0 + l11 * x1 + l12 * x2 + l13 * x3)
    return True, cond


@jit.njit(cache=True, error_model='numpy')
def _back_substitute(b0, b1, b2, b3, u00, u01, u02, u03, u11, u12, u13, u22, u23, u33):
    """Solve U^T U theta = b for the upper-triangular Cholesky factor U (4 x 4)."""
    y0 = b0 / u00
    y1 = (b1 - u01 * y0) / u11
    y2 = (b2 - u02 * y0 - u12 * y1) / u22
    y3 = (b3 - u03 * y0 - u13 * y1 - u23 * y2) / u33
    t3 = y3 / u33
    t2 = (y2 - u23 * t3) / u22
    t1 = (y1 - u12 * t2 - u13 * t3) / u11
    t0 = (y0 - u01 * t1 - u02 * t2 - u03 * t3) / u00
    return t0, t1, t2, t3
