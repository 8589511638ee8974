"""The one place for the frame, sign conventions and units used throughout :mod:`bem`.

Frame
    Attached to the asperities. ``x`` is the sliding direction: the asperities move in ``+x`` at speed
    ``V``, so the material flows through the contact in ``-x`` and the **leading edge is at +x**.
    ``y`` is transverse; depth ``z >= 0`` points into the material (the paper's z <= 0 is reported
    as a positive depth).

Signs
    Pressure ``p >= 0`` is compressive contact pressure. Surface displacement ``w`` is positive into the
    body. Stresses are tension-positive (so ``sigma_zz = -p`` on the loaded surface). The rigid approach
    ``D`` is positive when the asperities push into the body; the gap of a cell is
    ``g = w + f - D >= 0`` with ``f`` the asperity height above its lowest point.

Constitutive law
    ``e(t) = (1/E) [s(t) + int_{-inf}^t K(t - tau) s(tau) dtau]``, ``K(t) = sum_j k_j exp(-t/lambda_j)``.
    ``E`` (and ``G``) are the *instantaneous* moduli; ``k_j`` has units 1/time, ``lambda_j`` (retardation
    time) has units of time. Poisson's ratio ``nu`` is constant.

Units
    Any consistent system. The presets use the paper's units: asperity radius ``r = 1`` and long-term
    shear modulus ``G_long = 1``; the time unit is the one the ``lambda_j`` are given in.

Grid
    Pressure is piecewise constant on square cells of side ``h``; collocation at cell centres. All regions
    of a problem share one global lattice ``x = x0 + i h``, so inter-region offsets are whole cells.
"""

#: Truncation of exponential tails: terms smaller than ``exp(-EXP_TAIL)`` are dropped.
EXP_TAIL = 40.0
