"""Closed-form subsurface stress field of Hertz contact, and the Hertz pressure sampled on a cell lattice.

Field of the pressure ``p0 sqrt(1 - r^2/a^2)`` on an elastic half-space (Huber 1904; Hamilton & Goodman
1966; Johnson, *Contact Mechanics*, eqs 3.44-3.45; physics.md §5). Frame and signs: :mod:`bem.conventions`
(depth ``z >= 0`` into the body, tension positive, so ``sigma_zz = -p`` on the loaded surface). Stress
components are returned in the order ``(xx, yy, zz, xy, yz, zx)``.

The textbook formulas lose all precision near the axis (``1 - (z/sqrt(u))^3`` over ``r^2``) and in the
surface layer (``z/sqrt(u)`` with ``u -> 0``). Here they are rewritten exactly in terms of

* ``t = z/sqrt(u)`` from ``t^2 = (Q_A - A)/(2 a^2)`` inside the sphere ``r^2 + z^2 < a^2``;
* ``(1 - t^2)/r^2 = (Q_A - A)/(a^2 (Q_B - B))`` (no ``0/0`` on the axis, no cancellation at the surface),
  with ``A = r^2 + z^2 - a^2``, ``B = r^2 - z^2 - a^2``, ``Q_A = sqrt(A^2 + 4 a^2 z^2)``,
  ``Q_B = sqrt(B^2 + 4 z^2 r^2)`` (``u - z^2 = (B + Q_B)/2``);
* ``g = 1 - (sqrt(u)/a) atan(a/sqrt(u))`` by its series far away (the brackets of σ_r, σ_θ tend to 0
  like ``a^2/u``).
"""

from __future__ import annotations

import numpy as np

from bem.grid import PressurePatch


def _one_minus_atan_ratio(q: np.ndarray) -> np.ndarray:
    """``1 - atan(q)/q`` for ``q >= 0`` without cancellation (series for ``q < 0.1``; 0 at ``q = 0``)."""
    q = np.asarray(q, dtype=float)
    out = np.empty_like(q)
    small = q < 0.1
    qs = q[small] ** 2
    # q^2/3 - q^4/5 + q^6/7 - ... in Horner form; 8 terms leave < 1e-18 relative for q < 0.1
    acc = np.zeros_like(qs)
    for k in range(8, 0, -1):
        acc = 1.0 / (2 * k + 1) - qs * acc
    out[small] = qs * acc
    big = ~small
    out[big] = 1.0 - np.arctan(q[big]) / q[big]
    return out


def hertz_cylindrical(r: np.ndarray, z: np.ndarray, a: float, p0: float, nu: float) -> np.ndarray:
    """Hertz stresses ``(sigma_r, sigma_theta, sigma_z, tau_rz)`` (stress, same unit as ``p0``), shape
    ``(..., 4)``, at radius ``r >= 0`` and depth ``z >= 0`` (length, same unit as the contact radius ``a``).

    Stable everywhere including the axis, the surface and the contact edge ``r = a, z = 0``.
    """
    r, z = np.broadcast_arrays(np.abs(np.asarray(r, dtype=float)), np.asarray(z, dtype=float))
    if np.any(z < 0.0):
        raise ValueError("depth z must be >= 0")
    a2 = a * a
    r2, z2 = r * r, z * z
    A = r2 + z2 - a2
    B = r2 - z2 - a2
    QA = np.sqrt(A * A + 4.0 * a2 * z2)
    QB = np.sqrt(B * B + 4.0 * z2 * r2)
    inside = A < 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        u = np.where(inside, 2.0 * a2 * z2 / (QA - A), 0.5 * (A + QA))
        t2 = np.where(inside, (QA - A) / (2.0 * a2), np.where(u > 0.0, z2 / u, 0.0))
        t = np.sqrt(t2)
        # a^2/r^2 (1 - t^3): through (1 - t^2)/r^2 where B < 0 (covers the axis), directly where B >= 0
        m_in = (QA - A) / (a2 * (QB - B))
        m_out = 2.0 * z2 / ((QB - B) * u)
        m = np.where(inside, m_in, m_out)
        lam_axis = a2 * m * (1.0 + t + t2) / (1.0 + t)
        lam_far = np.where(r2 > 0.0, a2 / r2 * (1.0 - t2 * t), 0.0)
        lam = np.where(B < 0.0, lam_axis, lam_far)
        # t^3 a^2 u / (u^2 + a^2 z^2) = t * [a^2 t^2 / (u + a^2 t^2)]; the bracket is 0 where t = 0
        den = u + a2 * t2
        w = np.where(den > 0.0, a2 * t2 / den, 0.0)
        s = np.sqrt(u)
        g = _one_minus_atan_ratio(np.where(s > 0.0, a / s, np.inf))  # s = 0: g = 1
    relax = a2 / (a2 + u)
    c1 = (1.0 - 2.0 * nu) / 3.0
    sig_r = c1 * lam + t * w - t * ((1.0 - nu) * relax + (1.0 + nu) * g)
    sig_t = -c1 * lam + t * ((1.0 - nu) * relax - (1.0 + nu) * g)
    sig_z = -t * w
    with np.errstate(divide="ignore", invalid="ignore"):
        tau = np.where(den > 0.0, -r * t2 * a2 * s / (den * (a2 + u)), 0.0)
    return p0 * np.stack([sig_r, sig_t, sig_z, tau], axis=-1)


def hertz_stress(points: np.ndarray, a: float, p0: float, nu: float) -> np.ndarray:
    """Hertz stress tensor ``(xx, yy, zz, xy, yz, zx)`` (unit of ``p0``), shape ``(M, 6)``, at ``points``
    ``(M, 3)`` = ``(x, y, z)`` (length, unit of ``a``; contact centred at the origin, ``z >= 0``)."""
    pts = np.atleast_2d(np.asarray(points, dtype=float))
    x, y, z = pts[:, 0], pts[:, 1], pts[:, 2]
    r = np.hypot(x, y)
    sr, st, sz, trz = np.moveaxis(hertz_cylindrical(r, z, a, p0, nu), -1, 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        c = np.where(r > 0.0, x / r, 1.0)
        s = np.where(r > 0.0, y / r, 0.0)
    return np.stack(
        [sr * c * c + st * s * s, sr * s * s + st * c * c, sz, (sr - st) * c * s, trz * s, trz * c], axis=-1
    )


def _gauss_cos(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Nodes/weights on [0, 1] of Gauss-Legendre in ``theta`` after ``x = (1 - cos(pi theta))/2``: exact
    enough for integrands with square-root behaviour at both ends."""
    g, w = np.polynomial.legendre.leggauss(n)
    th = 0.5 * (g + 1.0)
    return 0.5 * (1.0 - np.cos(np.pi * th)), 0.5 * w * 0.5 * np.pi * np.sin(np.pi * th)


def _strip_primitive(x: np.ndarray, y: np.ndarray, a: float) -> np.ndarray:
    """``int_{-a}^{y} sqrt(a^2 - x^2 - s^2)_+ ds`` (length^2) in closed form (broadcast over x, y)."""
    c2 = np.clip(a * a - x * x, 0.0, None)
    c = np.sqrt(c2)
    yc = np.clip(y, -c, c)
    with np.errstate(divide="ignore", invalid="ignore"):
        ang = np.where(c > 0.0, np.arcsin(np.where(c > 0.0, yc / c, 0.0)), 0.0)
    # sqrt((c - y)(c + y)), not sqrt(c^2 - y^2): exact zero at y = +-c (no sqrt of a rounding error)
    return 0.5 * (yc * np.sqrt(np.clip((c - yc) * (c + yc), 0.0, None)) + c2 * (ang + 0.5 * np.pi))


def hertz_patch(a: float, p0: float, cells: int, half_width: float = 1.2,
                average: bool = True) -> PressurePatch:
    """Hertz pressure on ``cells x cells`` square cells covering ``[-half_width a, half_width a]^2``.

    ``average=True``: the exact cell averages of ``p0 sqrt(1 - r^2/a^2)`` (the discrete load equals
    ``2 pi a^2 p0 / 3`` to quadrature accuracy, ~1e-14); ``False``: the values at the cell centres.
    Lengths in the unit of ``a``, pressure in the unit of ``p0``.
    """
    h = 2.0 * half_width * a / cells
    centres = -half_width * a + h * (np.arange(cells) + 0.5)
    if not average:
        X, Y = np.meshgrid(centres, centres, indexing="ij")
        p = p0 * np.sqrt(np.clip(1.0 - (X * X + Y * Y) / a**2, 0.0, None))
        return PressurePatch(x0=float(centres[0]), y0=float(centres[0]), h=h, p=p)
    nodes, weights = _gauss_cos(24)
    p = np.zeros((cells, cells))
    edges = -half_width * a + h * np.arange(cells + 1)
    inner = edges[np.abs(edges) < a]
    for i in range(cells):
        x1, x2 = edges[i], edges[i + 1]
        if x1 >= a or x2 <= -a:
            continue
        # breakpoints of every cell of the column: where the circle crosses a y edge, and x = 0 (where
        # the circle's y extent is largest); the integrand is smooth between them
        xc = np.sqrt(a * a - inner * inner)
        brk = np.unique(np.clip(np.concatenate(([x1, x2, 0.0, a, -a], xc, -xc)), x1, x2))
        xs = (brk[:-1, None] + np.diff(brk)[:, None] * nodes[None, :]).ravel()
        wx = (np.diff(brk)[:, None] * weights[None, :]).ravel()
        prim = _strip_primitive(xs[:, None], edges[None, :], a)
        p[i] = p0 * (wx @ np.diff(prim, axis=1)) / (a * h * h)
    return PressurePatch(x0=float(centres[0]), y0=float(centres[0]), h=h, p=p)
