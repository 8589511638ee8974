"""Stress field in a layer of thickness ``t`` on a rigid base under a surface pressure, by Fourier modes
(physics.md §9). Frame and signs: :mod:`bem.conventions` (depth ``0 <= z <= t`` into the body, tension
positive, so ``sigma_zz = -p`` on the loaded surface); components ``(xx, yy, zz, xy, yz, zx)`` in the unit
of the pressure. With constant ``nu`` the stresses of the viscoelastic layer equal the elastic ones of the
same pressure (correspondence principle): they depend on ``nu``, not on ``E`` or the creep terms.

One mode ``p^ e^{i k.x}`` is a plane-strain problem in the plane of ``k`` (unit vector ``n = k/|k|``, in-plane
coordinate ``xi``) and ``z``; with ``s = |k| z``, ``X = |k| t``, ``kappa = 3 - 4 nu`` and the Papkovich–Neuber
potentials of :mod:`bem.layer.compliance`, written with the bounded exponentials ``e1 = e^{-s}``,
``e2 = e^{s - X}`` and unknowns ``(A, B, C, D)`` per unit ``p^``:

    ``2G |k| u_z = e1[(kappa + s) C + A] + e2[(kappa - s) D - B]``,
    ``2G |k| u_xi = -i {e1[s C + A] + e2[s D + B]}``,
    ``sigma_zz = -e1[(2 (1 - nu) + s) C + A] + e2[(2 (1 - nu) - s) D - B]``,
    ``tau_xiz = i {e1[(1 - 2 nu + s) C + A] + e2[(1 - 2 nu - s) D - B]}``,
    ``sigma_xixi = e1[(s - 2 nu) C + A] + e2[(s + 2 nu) D + B]``, ``sigma_perp = -2 nu (e1 C - e2 D)``.

The four conditions (``sigma_zz = -1``, ``tau_xiz = 0`` at ``s = 0``; at ``s = X`` ``u_z = 0`` and
``u_xi = 0`` (bonded) or ``tau_xiz = 0`` (frictionless)) are solved per wavenumber (batched 4 x 4, well
scaled for every ``X``: no overflow; conditioning grows like ``X^-3`` for ``X -> 0``, so modes with
``|k| t < 1e-3`` lose about ``9`` digits). The Cartesian stresses follow by rotation:
``sigma_xx = n_x^2 sigma_xixi + n_y^2 sigma_perp``, ``sigma_yy = n_y^2 sigma_xixi + n_x^2 sigma_perp``,
``tau_xy = n_x n_y (sigma_xixi - sigma_perp)``, ``tau_xz = n_x tau_xiz``, ``tau_yz = n_y tau_xiz``.

Grid evaluation (:func:`layer_stress_on_grid`): the pressure is piecewise constant on square cells
(``cells=True``: its transform carries ``sinc(k_x h/2) sinc(k_y h/2)``; the aliases beyond the Nyquist
wavenumber are dropped, an error ``~ e^{-pi z/h}`` of the pressure, so the grid resolves depths
``z >~ h``) or the trigonometric interpolant of the samples (``cells=False``; then ``sigma_zz = -p`` at
``z = 0`` holds at the grid points). The mean (``k = 0``) term carries ``sigma_zz = -p_mean`` and no shear
(equilibrium); its in-plane part is, periodic: uniform pressure on the infinite layer, uniaxial strain
``sigma_xx = sigma_yy = -nu/(1 - nu) p_mean``; zero-padded (isolated load): the direction average of the
mode at ``|k| = pi/L`` (``L`` the padded box), which is the ``k -> 0`` limit that the box resolves (its
error is of the order of the periodic images', ``O(P/L^2)``).
"""

from __future__ import annotations

import numpy as np
import scipy.fft as sfft

from bem.layer.compliance import check_base, check_nu
from bem.stress.derived import von_mises

#: Field order of :func:`_field_rows`.
_FIELDS = ("uxi", "uz", "sxixi", "sperp", "szz", "txiz")


def _field_rows(s: np.ndarray, X: np.ndarray, nu: float) -> dict[str, np.ndarray]:
    """Coefficient rows ``(..., 4)`` on ``(A, B, C, D)`` of the mode fields at ``s`` (module docstring):
    ``uxi`` is ``2G|k| u_xi / (-i)``, ``uz`` is ``2G|k| u_z``, ``txiz`` is ``tau_xiz / i``."""
    kap = 3.0 - 4.0 * nu
    e1 = np.exp(-s)
    e2 = np.exp(s - X)
    zero = np.zeros_like(e1 * e2)
    one = e1 + zero
    two = e2 + zero

    def row(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray) -> np.ndarray:
        return np.stack([a + zero, b + zero, c + zero, d + zero], axis=-1)

    return {
        "uxi": row(one, two, s * one, s * two),
        "uz": row(one, -two, (kap + s) * one, (kap - s) * two),
        "sxixi": row(one, two, (s - 2 * nu) * one, (s + 2 * nu) * two),
        "sperp": row(zero, zero, -2 * nu * one, 2 * nu * two),
        "szz": row(-one, -two, -(2 * (1 - nu) + s) * one, (2 * (1 - nu) - s) * two),
        "txiz": row(one, -two, (1 - 2 * nu + s) * one, (1 - 2 * nu - s) * two),
    }


def mode_coefficients(kt: np.ndarray, nu: float, base: str = "bonded") -> np.ndarray:
    """Papkovich coefficients ``(A, B, C, D)`` (dimensionless, per unit ``p^``), shape ``kt.shape + (4,)``,
    of the mode of wavenumber ``|k|`` on a layer of thickness ``t``; ``kt = |k| t > 0``."""
    check_base(base)
    nu = check_nu(nu)
    X = np.asarray(kt, dtype=float)
    if np.any(~(X > 0.0)) or np.any(~np.isfinite(X)):
        raise ValueError("kt: must be finite and > 0")
    top = _field_rows(np.zeros_like(X), X, nu)
    bot = _field_rows(X, X, nu)
    lhs = np.stack(
        [top["szz"], top["txiz"], bot["uz"], bot["uxi"] if base == "bonded" else bot["txiz"]], axis=-2
    )
    rhs = np.zeros(X.shape + (4, 1))
    rhs[..., 0, 0] = -1.0
    return np.linalg.solve(lhs, rhs)[..., 0]


def layer_mode_fields(
    kt: np.ndarray, zt: np.ndarray, nu: float, base: str = "bonded"
) -> dict[str, np.ndarray]:
    """Plane-strain fields of the unit pressure mode ``e^{i k xi}`` at depth ``z`` in a layer ``0 <= z <= t``.

    Parameters
    ----------
    kt : array_like
        ``|k| t > 0`` (dimensionless).
    zt : array_like
        ``z/t`` in ``[0, 1]`` (broadcast against ``kt``).
    nu : float
        Poisson's ratio in ``[0, 1/2]``.
    base : {"bonded", "frictionless"}
        Condition at the rigid base ``z = t``.

    Returns
    -------
    dict
        Complex amplitudes per unit ``p^``: ``"sxixi", "sperp", "szz", "txiz"`` (stresses along ``n``,
        normal to it in the plane, ``zz`` and ``xi z``; dimensionless), and ``"Euxi", "Euz"``: ``E |k|``
        times the displacements (dimensionless; ``E`` Young's modulus).
    """
    kt_arr = np.asarray(kt, dtype=float)
    zt_arr = np.asarray(zt, dtype=float)
    if np.any(zt_arr < 0.0) or np.any(zt_arr > 1.0):
        raise ValueError("zt: depths must satisfy 0 <= z <= t")
    coef = mode_coefficients(kt_arr, nu, base)
    X, zz = np.broadcast_arrays(kt_arr, zt_arr)
    rows = _field_rows(X * zz, X, nu)
    val = {name: np.einsum("...j,...j->...", rows[name], coef) for name in _FIELDS}
    e_over_2g = 1.0 + nu  # E/(2G)
    return {
        "sxixi": val["sxixi"] + 0j,
        "sperp": val["sperp"] + 0j,
        "szz": val["szz"] + 0j,
        "txiz": 1j * val["txiz"],
        "Euxi": -1j * e_over_2g * val["uxi"],
        "Euz": e_over_2g * val["uz"] + 0j,
    }


def _check_grid(p: np.ndarray, h: float, depths: np.ndarray, thickness: float, pad: int) -> None:
    if p.ndim != 2 or p.size == 0:
        raise ValueError(f"p: must be a non-empty 2-d array, got shape {p.shape}")
    if not (np.isfinite(h) and h > 0.0):
        raise ValueError(f"h = {h!r}: must be finite and > 0")
    if not (np.isfinite(thickness) and thickness > 0.0):
        raise ValueError(f"thickness = {thickness!r}: must be finite and > 0")
    if depths.ndim != 1 or np.any(~(depths >= 0.0)) or np.any(depths > thickness):
        raise ValueError(f"depths: must be a 1-d array in [0, thickness = {thickness}]")
    if int(pad) != pad or pad < 1:
        raise ValueError(f"pad = {pad!r}: must be an integer >= 1")


def layer_stress_on_grid(
    p: np.ndarray,
    h: float,
    depths: np.ndarray,
    thickness: float,
    nu: float,
    base: str = "bonded",
    periodic: bool = False,
    pad: int = 2,
    cells: bool = True,
) -> np.ndarray:
    """Stresses in the layer under the pressure ``p`` on a grid, at the grid points of each depth.

    Parameters
    ----------
    p : numpy.ndarray
        Pressure (force/length^2, compressive positive), shape ``(nx, ny)``, cell ``[i, j]`` centred at
        ``(x0 + i h, y0 + j h)``.
    h : float
        Cell side (length).
    depths : array_like
        Depths ``z`` (length), ``0 <= z <= thickness``.
    thickness : float
        Layer thickness ``t`` (length).
    nu : float
        Poisson's ratio in ``[0, 1/2]``.
    base : {"bonded", "frictionless"}
        Condition at the rigid base.
    periodic : bool
        ``True``: ``p`` is one period of a periodic pressure; ``False``: an isolated load, zero-padded to
        ``pad`` times the grid in each direction.
    pad : int
        Padding factor for the isolated load (>= 1; images at ``pad`` grid widths).
    cells : bool
        Piecewise-constant cells (``True``) or the trigonometric interpolant of the samples.

    Returns
    -------
    numpy.ndarray
        Shape ``(len(depths), nx, ny, 6)``, components ``(xx, yy, zz, xy, yz, zx)`` (unit of ``p``).
    """
    p = np.asarray(p, dtype=float)
    z = np.atleast_1d(np.asarray(depths, dtype=float))
    _check_grid(p, h, z, thickness, 1 if periodic else pad)
    check_base(base)
    nu = check_nu(nu)
    nx, ny = p.shape
    Nx, Ny = (nx, ny) if periodic else (pad * nx, pad * ny)
    P = sfft.fft2(p, s=(Nx, Ny))
    kx = 2.0 * np.pi * sfft.fftfreq(Nx, d=h)[:, None]
    ky = 2.0 * np.pi * sfft.fftfreq(Ny, d=h)[None, :]
    if cells:
        P = P * (np.sinc(kx * h / (2.0 * np.pi)) * np.sinc(ky * h / (2.0 * np.pi)))
    k = np.hypot(kx, ky)
    k[0, 0] = 1.0  # placeholder; the mean term is set below
    nxu = kx / k
    nyu = ky / k
    nxu[0, 0] = nyu[0, 0] = 0.0
    # The odd factors (the shear components) vanish on an even grid's Nyquist line: its mode is real, so
    # an odd multiplier there would break the field's mirror symmetry in x and y.
    oxu, oyu = nxu.copy(), nyu.copy()
    if Nx % 2 == 0:
        oxu[Nx // 2, :] = 0.0
    if Ny % 2 == 0:
        oyu[:, Ny // 2] = 0.0
    kt = k * thickness
    # the mode fields depend on |k| only: solve and evaluate once per distinct wavenumber
    uniq, inverse = np.unique(kt, return_inverse=True)
    inverse = inverse.reshape(kt.shape)
    coef = mode_coefficients(uniq, nu, base)
    if periodic:
        mean_inplane: float | None = -nu / (1.0 - nu)
    else:
        ks = np.pi / (h * max(Nx, Ny))
        mean_inplane = None
        coef0 = mode_coefficients(np.array(ks * thickness), nu, base)
    out = np.empty((z.size, nx, ny, 6))
    for iz, depth in enumerate(z):
        rows = _field_rows(uniq * (depth / thickness), uniq, nu)
        sxx, spp, szz, txz = (
            np.einsum("...j,...j->...", rows[name], coef)[inverse]
            for name in ("sxixi", "sperp", "szz", "txiz")
        )
        comps = [
            nxu**2 * sxx + nyu**2 * spp,
            nyu**2 * sxx + nxu**2 * spp,
            szz,
            oxu * oyu * (sxx - spp),
            oyu * txz,
            oxu * txz,
        ]
        if mean_inplane is None:
            r0 = _field_rows(np.array(ks * depth), np.array(ks * thickness), nu)
            m0 = 0.5 * float(r0["sxixi"] @ coef0 + r0["sperp"] @ coef0)
        else:
            m0 = mean_inplane
        for c, val in enumerate((m0, m0, -1.0, 0.0, 0.0, 0.0)):
            comps[c][0, 0] = val
        # tau_xiz = i * txz: the shear components carry the factor i
        for c in range(6):
            spec = comps[c] * P * (1j if c >= 4 else 1.0)
            out[iz, :, :, c] = sfft.ifft2(spec)[:nx, :ny].real
    return out


def layer_von_mises(stress: np.ndarray) -> np.ndarray:
    """Von Mises (reduced) stress (unit of the stresses) of stresses ``(..., 6)`` (physics.md §5)."""
    return von_mises(stress)
