"""Stress in the half-space due to a uniform pressure on one rectangular surface cell (closed form).

Frame and signs: :mod:`bem.conventions` (depth ``z >= 0`` into the body, tension positive, so
``sigma_zz = -p`` under a loaded cell at the surface). Components are ordered ``(xx, yy, zz, xy, yz, zx)``.
The Boussinesq stresses do not depend on the elastic modulus, only on Poisson's ratio ``nu``.

Love (1929) / Johnson (*Contact Mechanics* §3.2): with ``psi = iint p/rho`` and ``psi1 = iint p ln(rho + z)``,

    sigma_xx = [2 nu psi_z - z psi_xx - (1 - 2 nu) psi1_xx] / (2 pi),   sigma_yy likewise (x <-> y),
    sigma_zz = [psi_z - z psi_zz] / (2 pi),
    tau_xy = -[(1 - 2 nu) psi1_xy + z psi_xy] / (2 pi),
    tau_yz = -z psi_yz / (2 pi),  tau_zx = -z psi_xz / (2 pi).

For a uniform unit pressure on ``xi1 < xi < xi2, eta1 < eta < eta2`` every derivative is a corner sum
``S[f] = f(Xu, Yu) - f(Xl, Yu) - f(Xu, Yl) + f(Xl, Yl)`` with ``X = x - xi``, ``Y = y - eta``
(``Xu = x - xi1``, ``Xl = x - xi2``). The corner functions used here (``rho^2 = X^2 + Y^2 + z^2``) are

    psi_z   : -atan2(X Y, z rho)                      psi_xy  : 1/rho
    psi_xx  : -X Y / (rho (X^2 + z^2))                psi_yy  : -X Y / (rho (Y^2 + z^2))
    psi_xz  : -z Y / (rho (X^2 + z^2))                psi_yz  : -z X / (rho (Y^2 + z^2))
    psi1_xx : atan2(X Y (X^2 + Y^2), (rho + z)(X^2 rho + z Y^2))   psi1_yy : atan2(X Y, z rho) - psi1_xx
    psi1_xy : ln(rho + z),                 psi_zz = -psi_xx - psi_yy (harmonic),

each correct up to terms depending on one corner coordinate only (which cancel in ``S``). They are chosen
free of cancellation: no ``rho - z`` (written ``(X^2 + Y^2)/(rho + z)``), no ``atan(a) - atan(b)``, no
``ln(Y + rho)`` with ``Y < 0``; every factor that is singular on a cell-edge line at ``z = 0`` is multiplied
by ``z`` and is set to its ``z -> 0`` value 0 there. Field points exactly on a cell corner at ``z = 0`` are
genuinely singular (``tau_xy`` is log-infinite there) and are not supported.

Far from the cell the corner sum loses about ``(d/h)^2`` ulps (``d`` = distance to the cell centre); beyond
``d > FAR h`` the cell stress is instead the 3 x 3 Gauss-Legendre integral of the point-load (Boussinesq)
kernel over the cell, whose truncation error is about ``1e-2 (h/d)^6`` relative.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from bem._runtime.parallel import run_blocks

#: Cell-centre distance (in cell sides) beyond which a single cell uses the Gauss point-load expansion.
FAR = 50.0

_INV2PI = 1.0 / (2.0 * math.pi)
_G3 = math.sqrt(0.6)

# Cephes atan rational approximation on |t| <= tan(pi/8) (relative error < 2 ulp with the reduction below)
_P0, _P1, _P2, _P3, _P4 = (-8.750608600031904122785e-1, -1.615753718733365076637e1,
                           -7.500855792314704667340e1, -1.228866684490136173410e2, -6.485021904942025371773e1)
_Q0, _Q1, _Q2, _Q3, _Q4 = (2.485846490142306297962e1, 1.650270098316988542046e2, 4.328810604912902668951e2,
                           4.853903996359136964868e2, 1.945506571482613964425e2)
_MOREBITS = 6.123233995736765886130e-17  # pi/2 - fl(pi/2)


@nb.njit(cache=True, inline="always", error_model="numpy")
def atan2p(y: float, x: float) -> float:
    """``atan2(y, x)`` for ``x >= 0`` (``atan2(0, 0) = 0``), branch-free so that loops over it vectorise
    (libm ``atan2`` is an opaque call); relative error <= 2 ulp (Cephes reduction and rational form)."""
    ay = abs(y)
    swap = ay > x
    num = min(ay, x)
    den = max(ay, x)
    den = den if den > 0.0 else 1.0
    a = num / den
    big = a > 0.41421356237309504880
    t = (a - 1.0) / (a + 1.0) if big else a
    t2 = t * t
    p = (((_P0 * t2 + _P1) * t2 + _P2) * t2 + _P3) * t2 + _P4
    q = ((((t2 + _Q0) * t2 + _Q1) * t2 + _Q2) * t2 + _Q3) * t2 + _Q4
    r = t + t * t2 * p / q
    r = r + (0.78539816339744830962 + 0.5 * _MOREBITS) if big else r
    r = (1.57079632679489661923 + _MOREBITS) - r if swap else r
    return math.copysign(r, y)


@nb.njit(cache=True, inline="always", error_model="numpy")
def corner6(X: float, Y: float, z: float, nu: float, lnref: float, out: np.ndarray) -> None:
    """Corner values of the six stresses (order xx, yy, zz, xy, yz, zx) for unit pressure, written into
    ``out[0:6]``; ``S[out]`` over the four corners of a cell is the cell's stress. ``lnref`` is subtracted
    from ``ln(rho + z)`` (any constant: it cancels in ``S``; used to keep the log term small)."""
    z = z + 0.0  # -0.0 -> +0.0 so that atan2(., z rho) takes the z > 0 branch
    X2 = X * X
    Y2 = Y * Y
    R2 = X2 + Y2
    z2 = z * z
    rho = math.sqrt(R2 + z2)
    rpz = rho + z
    XY = X * Y
    f0 = atan2p(XY, z * rho)
    # psi1_xx corner; psi1_yy corner = f0 - f6 exactly (psi1 is harmonic and psi1_z = psi)
    f6 = atan2p(XY * R2, rpz * (X2 * rho + z * Y2))
    f8 = math.log(rpz) - lnref
    zf1 = 0.0
    zf2 = 0.0
    zf3 = 0.0
    zf4 = 0.0
    zf5 = 0.0
    if z > 0.0:
        ir = 1.0 / rho
        gx = z * ir / (X2 + z2)
        gy = z * ir / (Y2 + z2)
        zf1 = -XY * gx
        zf2 = -XY * gy
        zf3 = z * ir
        zf4 = -z * Y * gx
        zf5 = -z * X * gy
    c = 1.0 - 2.0 * nu
    out[0] = _INV2PI * (-2.0 * nu * f0 - zf1 - c * f6)
    out[1] = _INV2PI * (-2.0 * nu * f0 - zf2 - c * (f0 - f6))
    out[2] = _INV2PI * (-f0 + zf1 + zf2)
    out[3] = -_INV2PI * (c * f8 + zf3)
    out[4] = -_INV2PI * zf5
    out[5] = -_INV2PI * zf4


#: Components evaluated by :func:`corner_row` with ``six=False``: those even in ``Y`` (xx, yy, zz, zx), the
#: only non-zero ones on a line about which the pressure is symmetric.
EVEN_Y = np.array([0, 1, 2, 5])


@nb.njit(cache=True, inline="always", error_model="numpy")
def _corner_parts(x: float, Y: float, Y2: float, z: float, z2: float, zpos: bool
                  ) -> tuple[float, float, float, float, float, float]:
    """``(f0, f6, z/rho, z gx, z gy, rho + z)`` of :func:`corner6` at ``(x, Y, z)`` (branch-free)."""
    X2 = x * x
    R2 = X2 + Y2
    rho = math.sqrt(R2 + z2)
    rpz = rho + z
    XY = x * Y
    f0 = atan2p(XY, z * rho)
    f6 = atan2p(XY * R2, rpz * (X2 * rho + z * Y2))
    # z = 0: the z-multiplied terms vanish (guarded divisors: rho = 0 or X2 + z2 = 0 only at z = 0)
    zir = z / (rho if zpos else 1.0)
    gx = zir / ((X2 + z2) if zpos else 1.0)
    gy = zir / ((Y2 + z2) if zpos else 1.0)
    return f0, f6, zir, gx, gy, rpz


@nb.njit(cache=True, error_model="numpy")
def corner_row(X: np.ndarray, Y: float, z: float, nu: float, lnref: float, six: bool,
               out: np.ndarray) -> None:
    """Corner values (as :func:`corner6`) at the offsets ``(X[i], Y)``, into ``out[c, i]``: all six
    components with ``six``, else only ``EVEN_Y`` (no logarithm: the loop vectorises)."""
    z = z + 0.0
    n = X.shape[0]
    Y2 = Y * Y
    z2 = z * z
    c = 1.0 - 2.0 * nu
    zpos = z > 0.0
    o0, o1, o2, o3 = out[0], out[1], out[2], out[3]
    if six:
        o4, o5 = out[4], out[5]
        for i in range(n):
            x = X[i]
            f0, f6, zir, gx, gy, rpz = _corner_parts(x, Y, Y2, z, z2, zpos)
            XY = x * Y
            zf1 = -XY * gx
            zf2 = -XY * gy
            o0[i] = _INV2PI * (-2.0 * nu * f0 - zf1 - c * f6)
            o1[i] = _INV2PI * (-2.0 * nu * f0 - zf2 - c * (f0 - f6))
            o2[i] = _INV2PI * (-f0 + zf1 + zf2)
            o3[i] = -_INV2PI * (c * (math.log(rpz) - lnref) + zir)
            o4[i] = _INV2PI * z * x * gy
            o5[i] = _INV2PI * z * Y * gx
    else:
        for i in range(n):
            x = X[i]
            f0, f6, zir, gx, gy, rpz = _corner_parts(x, Y, Y2, z, z2, zpos)
            XY = x * Y
            zf1 = -XY * gx
            zf2 = -XY * gy
            o0[i] = _INV2PI * (-2.0 * nu * f0 - zf1 - c * f6)
            o1[i] = _INV2PI * (-2.0 * nu * f0 - zf2 - c * (f0 - f6))
            o2[i] = _INV2PI * (-f0 + zf1 + zf2)
            o3[i] = _INV2PI * z * Y * gx


@nb.njit(cache=True, inline="always", error_model="numpy")
def point6(X: float, Y: float, z: float, nu: float, out: np.ndarray) -> None:
    """Boussinesq stresses per unit normal force at offset ``(X, Y)`` and depth ``z > 0`` (1/length^2),
    added into ``out[0:6]``. Written through ``ln(rho + z)`` derivatives: no ``1/r^2`` on the axis."""
    rho2 = X * X + Y * Y + z * z
    rho = math.sqrt(rho2)
    ir3 = 1.0 / (rho2 * rho)
    ir5 = ir3 / rho2
    rpz = rho + z
    q = (2.0 * rho + z) * ir3 / (rpz * rpz)
    l0 = 1.0 / (rho * rpz)
    p_z = -z * ir3
    p_xx = 3.0 * X * X * ir5 - ir3
    p_yy = 3.0 * Y * Y * ir5 - ir3
    p_zz = 3.0 * z * z * ir5 - ir3
    c = 1.0 - 2.0 * nu
    out[0] += _INV2PI * (2.0 * nu * p_z - z * p_xx - c * (l0 - X * X * q))
    out[1] += _INV2PI * (2.0 * nu * p_z - z * p_yy - c * (l0 - Y * Y * q))
    out[2] += _INV2PI * (p_z - z * p_zz)
    out[3] += -_INV2PI * (-c * X * Y * q + 3.0 * z * X * Y * ir5)
    out[4] += -_INV2PI * 3.0 * z * z * Y * ir5
    out[5] += -_INV2PI * 3.0 * z * z * X * ir5


@nb.njit(cache=True, error_model="numpy")
def _cell_stress_kernel(dx: np.ndarray, dy: np.ndarray, z: np.ndarray, hx: float, hy: float, nu: float,
                        far: float) -> np.ndarray:
    n = dx.shape[0]
    res = np.zeros((n, 6))
    tmp = np.empty(6)
    gx = np.array([-_G3, 0.0, _G3])
    gw = np.array([5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0])
    hmax = max(hx, hy)
    for k in range(n):
        d = math.sqrt(dx[k] ** 2 + dy[k] ** 2 + z[k] ** 2)
        if d > far * hmax:
            for a in range(3):
                for b in range(3):
                    w = gw[a] * gw[b] * 0.25 * hx * hy
                    for c in range(6):
                        tmp[c] = 0.0
                    point6(dx[k] - 0.5 * hx * gx[a], dy[k] - 0.5 * hy * gx[b], z[k], nu, tmp)
                    for c in range(6):
                        res[k, c] += w * tmp[c]
        else:
            lnref = math.log(d + z[k]) if d > 0.0 else 0.0
            for sx in range(2):
                for sy in range(2):
                    X = dx[k] + (0.5 - sx) * hx
                    Y = dy[k] + (0.5 - sy) * hy
                    corner6(X, Y, z[k], nu, lnref, tmp)
                    sg = 1.0 if sx == sy else -1.0
                    for c in range(6):
                        res[k, c] += sg * tmp[c]
    return res


def cell_stress(dx: np.ndarray, dy: np.ndarray, z: np.ndarray, h: float, nu: float) -> np.ndarray:
    """Stress ``(..., 6)`` (per unit pressure: dimensionless) at offset ``(dx, dy)`` from the centre of a
    square cell of side ``h`` (length) and depth ``z >= 0`` (length).

    Closed form (Love's corner sums) within ``FAR`` cell sides of the cell, 3 x 3 Gauss point-load
    expansion beyond; arrays broadcast.
    """
    dx, dy, z = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (dx, dy, z)))
    if np.any(z < 0.0):
        raise ValueError("depth z must be >= 0")
    shape = dx.shape
    res = _cell_stress_kernel(dx.ravel().copy(), dy.ravel().copy(), z.ravel().copy(), float(h), float(h),
                              float(nu), FAR)
    return res.reshape(shape + (6,))


def corner_table(X: np.ndarray, Y: np.ndarray, z: float, nu: float) -> np.ndarray:
    """Corner values ``(6, len(X), len(Y))`` of the six unit-pressure stresses at depth ``z`` on the
    tensor grid of corner offsets ``X x Y`` (length); ``ln(rho + z)`` is referred to ``ln(rho_max + z)``."""
    X = np.ascontiguousarray(X, dtype=float)
    Y = np.ascontiguousarray(Y, dtype=float)
    out = np.empty((6, X.shape[0], Y.shape[0]))
    big = float(np.abs(X).max(initial=0.0))
    bigy = float(np.abs(Y).max(initial=0.0))
    lnref = math.log(math.sqrt(big * big + bigy * bigy + z * z) + z + 1e-300)
    run_blocks(_corner_table_rows, Y.shape[0], X, Y, float(z), float(nu), lnref, out)
    return out


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _corner_table_rows(lo: int, hi: int, X: np.ndarray, Y: np.ndarray, z: float, nu: float, lnref: float,
                       out: np.ndarray) -> None:
    """Columns ``j = lo .. hi - 1`` of :func:`corner_table` into ``out``."""
    nx = X.shape[0]
    tmp = np.empty((6, nx))
    for j in range(lo, hi):
        corner_row(X, Y[j], z, nu, lnref, True, tmp)
        for c in range(6):
            for i in range(nx):
                out[c, i, j] = tmp[c, i]
