"""Dielectric materials near 60 GHz and their reflection (ITU-R P.2040 §3, docs/references.md).

Conventions
-----------
* Complex relative permittivity ``ε_c = ε' (1 - j tanδ) = ε' - j σ / (ω ε0)``: the ITU-R P.2040 /
  engineering convention, time dependence ``e^{+jωt}``, a wave travelling a distance z picks up
  ``e^{-j k z}``.
* :func:`half_space_reflection`, :func:`slab_reflection` and :func:`slab_transmission` return the
  reflection/transmission coefficients **in that convention**. The radar's beat signal has the
  opposite sign (a delay τ gives ``e^{+j 2π f τ}``, docs/design.md §3), so the forward model
  (:mod:`fusegrasp_sim.sim.signal`) uses their complex conjugates. Magnitudes are unaffected.

Materials
---------
Values from docs/references.md; entries marked ``[U]`` there (or chosen here) carry ``unconfirmed=True`` and a
note. Soda-lime glass and the table materials use the ITU-R P.2040-3 Table 3 conductivity model
``σ = c · f_GHz^d`` S/m (valid 0.1–100 GHz for glass), so their loss tangent depends on frequency.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fusegrasp.constants import C

#: vacuum permittivity (F/m)
EPS0 = 8.8541878128e-12

__all__ = [
    "C", "EPS0", "MATERIALS", "Material", "get_material", "half_space_reflection", "slab_reflection",
    "slab_transmission", "first_null_thickness_m", "db",
]


@dataclass(frozen=True)
class Material:
    """A homogeneous dielectric (or a perfect conductor).

    Parameters
    ----------
    name : str
        Key in :data:`MATERIALS`.
    eps_r : float
        Real relative permittivity ε' (dimensionless).
    tan_delta : float
        Loss tangent, used when ``sigma_c`` is None (frequency independent).
    sigma_c, sigma_d : float or None
        ITU-R P.2040 conductivity model ``σ = sigma_c · f_GHz ** sigma_d`` (S/m); overrides
        ``tan_delta`` when given.
    conductor : bool
        Perfect electric conductor: reflection −1 (ITU convention), no transmission.
    unconfirmed : bool
        True when a value is not confirmed by a primary source ([U] in docs/references.md or chosen here).
    note : str
        Source / caveat.
    """
    name: str
    eps_r: float
    tan_delta: float = 0.0
    sigma_c: float | None = None
    sigma_d: float | None = None
    conductor: bool = False
    unconfirmed: bool = False
    note: str = ""

    def sigma_s_per_m(self, freqs_hz: np.ndarray | float) -> np.ndarray:
        """Conductivity σ(f) in S/m (from the ITU model or from tanδ: σ = ω ε0 ε' tanδ)."""
        f = np.asarray(freqs_hz, float)
        if self.sigma_c is not None:
            return self.sigma_c * (f / 1e9) ** (self.sigma_d or 0.0)
        return 2 * np.pi * f * EPS0 * self.eps_r * self.tan_delta

    def loss_tangent(self, freqs_hz: np.ndarray | float) -> np.ndarray:
        """tanδ(f) = σ / (ω ε0 ε') (dimensionless)."""
        f = np.asarray(freqs_hz, float)
        if self.sigma_c is None:
            return np.full(f.shape, self.tan_delta)
        return self.sigma_s_per_m(f) / (2 * np.pi * f * EPS0 * self.eps_r)

    def eps_c(self, freqs_hz: np.ndarray | float) -> np.ndarray:
        """Complex relative permittivity ε_c(f) = ε' (1 − j tanδ(f)) (ITU convention)."""
        if self.conductor:
            raise ValueError(f"{self.name} is a perfect conductor: it has no finite permittivity")
        return self.eps_r * (1.0 - 1j * self.loss_tangent(freqs_hz))

    def reflection(self, freqs_hz: np.ndarray | float, thickness_m: float | None = None,
                   theta_rad: float = 0.0) -> np.ndarray:
        """Reflection coefficient of a half-space (``thickness_m`` None) or a slab in air (ITU convention)."""
        f = np.atleast_1d(np.asarray(freqs_hz, float))
        if self.conductor:
            return np.full(f.shape, -1.0 + 0j)
        if thickness_m is None:
            return half_space_reflection(self.eps_c(f), theta_rad=theta_rad)
        return slab_reflection(self.eps_c(f), thickness_m, f, theta_rad=theta_rad)

    def transmission(self, freqs_hz: np.ndarray | float, thickness_m: float, theta_rad: float = 0.0) -> np.ndarray:
        """One-way transmission coefficient of a slab in air (ITU convention, relative to no slab)."""
        f = np.atleast_1d(np.asarray(freqs_hz, float))
        if self.conductor:
            return np.zeros(f.shape, complex)
        return slab_transmission(self.eps_c(f), thickness_m, f, theta_rad=theta_rad)


def _fresnel(eps_c: np.ndarray, theta_rad: float, pol: str) -> tuple[np.ndarray, np.ndarray]:
    """Air → dielectric Fresnel reflection r and the root sqrt(ε_c − sin²θ) (ITU-R P.2040 eq. 31/32)."""
    eps_c = np.asarray(eps_c, complex)
    s2 = np.sin(theta_rad) ** 2
    ct = np.cos(theta_rad)
    root = np.sqrt(eps_c - s2)
    if pol == "TE":
        r = (ct - root) / (ct + root)
    elif pol == "TM":
        r = (eps_c * ct - root) / (eps_c * ct + root)
    else:
        raise ValueError(f"pol must be 'TE' or 'TM', got {pol!r}")
    return r, root


def half_space_reflection(eps_c: np.ndarray | complex, theta_rad: float = 0.0, pol: str = "TE") -> np.ndarray:
    """Reflection coefficient of a dielectric half-space seen from air.

    At normal incidence ``r = (1 − √ε_c) / (1 + √ε_c)`` (ITU-R P.2040 §3; docs/references.md).

    Parameters
    ----------
    eps_c : complex or ndarray
        Complex relative permittivity (ITU convention, negative imaginary part for loss).
    theta_rad : float
        Angle of incidence from the normal (rad).
    pol : {'TE', 'TM'}
        Polarisation (identical at normal incidence).

    Returns
    -------
    ndarray of complex
        Reflection coefficient (field ratio), same shape as ``eps_c``.
    """
    r, _ = _fresnel(eps_c, theta_rad, pol)
    return r


def slab_reflection(eps_c: np.ndarray | complex, thickness_m: float, freqs_hz: np.ndarray | float,
                    theta_rad: float = 0.0, pol: str = "TE") -> np.ndarray:
    """Reflection coefficient of a single dielectric slab in air (ITU-R P.2040 §3, single layer).

    ``Γ = r (1 − e^{−j2δ}) / (1 − r² e^{−j2δ})``, ``δ = k0 d √(ε_c − sin²θ)``, ``k0 = 2π f / c``,
    with ``r`` the air→slab Fresnel coefficient. Nulls fall at ``d = m λ0 / (2 √ε')`` (normal
    incidence, low loss).

    Parameters
    ----------
    eps_c : complex or ndarray
        Complex relative permittivity, scalar or broadcastable against ``freqs_hz`` (ITU convention).
    thickness_m : float
        Slab thickness d (m).
    freqs_hz : float or ndarray
        Frequencies (Hz).
    theta_rad : float
        Angle of incidence (rad) from the normal.
    pol : {'TE', 'TM'}
        Polarisation.

    Returns
    -------
    ndarray of complex
        Γ(f), broadcast shape of ``eps_c`` and ``freqs_hz`` (ITU convention: conjugate it for the
        radar's ``e^{+j2πfτ}`` beat-signal model).
    """
    f = np.asarray(freqs_hz, float)
    r, root = _fresnel(eps_c, theta_rad, pol)
    k0 = 2 * np.pi * f / C
    e2 = np.exp(-2j * k0 * thickness_m * root)
    return r * (1 - e2) / (1 - r ** 2 * e2)


def slab_transmission(eps_c: np.ndarray | complex, thickness_m: float, freqs_hz: np.ndarray | float,
                      theta_rad: float = 0.0, pol: str = "TE") -> np.ndarray:
    """One-way transmission coefficient of a single slab in air (ITU-R P.2040 §3).

    ``T = (1 − r²) e^{−jδ} / (1 − r² e^{−j2δ})`` relative to the field at the slab's front face; the
    phase of the air path the slab replaces is *not* removed (multiply by ``e^{+j k0 d cosθ}`` to get
    the excess over free space).

    Parameters and returns as :func:`slab_reflection`.
    """
    f = np.asarray(freqs_hz, float)
    r, root = _fresnel(eps_c, theta_rad, pol)
    k0 = 2 * np.pi * f / C
    d = k0 * thickness_m * root
    return (1 - r ** 2) * np.exp(-1j * d) / (1 - r ** 2 * np.exp(-2j * d))


def first_null_thickness_m(eps_r: float, freq_hz: float, m: int = 1) -> float:
    """Slab thickness of the m-th reflection null, ``m λ0 / (2 √ε')`` (m)."""
    return m * C / freq_hz / (2 * np.sqrt(eps_r))


def db(x: np.ndarray | complex) -> np.ndarray:
    """20 log10 |x| (dB)."""
    return 20 * np.log10(np.abs(x))


# --------------------------------------------------------------------------------------- the table
MATERIALS: dict[str, Material] = {m.name: m for m in [
    Material("soda_lime_glass", 6.31, sigma_c=0.0036, sigma_d=1.3394,
             note="ITU-R P.2040-3 Table 3 (0.1-100 GHz): eps'=6.31, sigma=0.0036 f_GHz^1.3394 S/m "
                  "(tan delta ~0.041 at 62 GHz); docs/references.md"),
    Material("borosilicate_glass", 4.6, tan_delta=0.0075, unconfirmed=True,
             note="docs/references.md: eps' ~4.6 [U], tan delta 0.005-0.01 [U] (mid value used)"),
    Material("pmma", 2.6, tan_delta=0.01, note="docs/references.md: Riddle 2003, eps' 2.59-2.61, tan delta ~0.01"),
    Material("polycarbonate", 2.76, tan_delta=0.005, unconfirmed=True,
             note="docs/references.md: eps' 2.76 (Riddle 2003); tan delta 'low' [U]: 0.005 chosen here"),
    Material("polypropylene", 2.27, tan_delta=1e-4, note="docs/references.md: Riddle 2003 (9.4 GHz)"),
    Material("polystyrene", 2.505, tan_delta=2.5e-4, note="docs/references.md: 26-40 GHz measurement"),
    Material("pet", 3.0, tan_delta=0.01, unconfirmed=True,
             note="docs/references.md: eps' ~3.0 (compilation tables); tan delta [U]: 0.01 chosen here"),
    Material("metal", 1.0, conductor=True, note="perfect electric conductor, reflection -1"),
    Material("table_chipboard", 2.58, sigma_c=0.0217, sigma_d=0.78, unconfirmed=True,
             note="[U] ITU-R P.2040-3 Table 3 'chipboard' (eps' 2.58, sigma 0.0217 f^0.78) as recalled, "
                  "not in docs/references.md; a laminated chipboard table top; tan delta ~0.06 at 62 GHz"),
    Material("table_wood", 1.99, sigma_c=0.0047, sigma_d=1.0718, unconfirmed=True,
             note="[U] ITU-R P.2040-3 Table 3 'wood' (eps' 1.99, sigma 0.0047 f^1.0718) as recalled, "
                  "not in docs/references.md"),
]}

#: aliases accepted by :func:`get_material`
_ALIASES = {"glass": "soda_lime_glass", "soda_lime": "soda_lime_glass", "borosilicate": "borosilicate_glass",
            "pyrex": "borosilicate_glass", "acrylic": "pmma", "pc": "polycarbonate", "pp": "polypropylene",
            "ps": "polystyrene", "pec": "metal", "table": "table_chipboard", "wood": "table_wood"}


def get_material(name: str | Material) -> Material:
    """Look a material up by name or alias (``'glass'``, ``'pp'``, ``'table'`` …); a Material passes through."""
    if isinstance(name, Material):
        return name
    key = _ALIASES.get(name.lower(), name.lower())
    try:
        return MATERIALS[key]
    except KeyError:
        raise KeyError(f"unknown material {name!r} (known: {', '.join(sorted(MATERIALS))}; "
                       f"aliases: {', '.join(sorted(_ALIASES))})") from None
