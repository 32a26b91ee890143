"""The rotating-blade finite element (after Magari, Shultz & Murthy 1988).

Degrees of freedom: axial stretching u, lag bending v (in the plane of rotation, positive
in the direction of rotation), flap bending w (out of plane) and elastic twist φ of the
elastic axis. Energies per unit length (x from the rotation axis, β = twist + collective,
c = cos β, s = sin β, e the mass offset ahead of the elastic axis, k_m the polar and k_m1
the chord-line mass radius of gyration, k_m2² = k_m² − k_m1²):

* strain (Magari et al. eq. 5)::

      2U' = EI_flap (w'' c − v'' s)² + EI_lag (v'' c + w'' s)² + GJ φ'² + EA u'²
            + T(x) (v'² + w'²),        T(x) = Ω² ∫_x^R m r dr

  (flap and lag coupled through the pretwist and pitch; the tension integral is the
  centrifugal stiffening);
* kinetic, relative to the rotating frame (their eq. 15 without the Coriolis terms)::

      2T' = m (u̇² + v̇² + ẇ²) − 2 m e s v̇ φ̇ + 2 m e c ẇ φ̇ + m k_m² φ̇²

* centrifugal potential, the quadratic part of −½ Ω² ∫ ρ (x_1² + y_1²) dA (their eq. 19)::

      2P' = −Ω² [ m u² + m v² − 2 m e s v φ + 2 m e x φ (s v' − c w')
                  − m (k_m2² − k_m1²) cos 2β φ² ]

  (−m Ω² v²: the lag softening; the φ² term: the propeller moment). A precone β_p
  (no mass offset) scales T, the u² and φ² terms by cos²β_p and adds
  −Ω² (sin²β_p m w² − 2 sin β_p cos β_p m u w) (the quadratic part of the centrifugal
  potential about the tilted axis).

All four fields use cubic Hermite shape functions (Magari et al. interpolate u and φ
linearly; the cubics make axial and torsion converge as fast as bending, h⁶ against h²,
and need no extra nodes: EA u' and GJ φ' are continuous with the properties). The
matrices are integrated by 6-point Gauss quadrature per element, exact for the
polynomial parts; element ends include every station, so the integrands are smooth in
each element. Mass is consistent. Stiffness is ``K0 + Ω² K2``: one assembly serves a
whole speed sweep. Frequencies are those of the undamped problem ``K q = ω² M q``
(Coriolis terms, which couple lag and axial motion, left out as in the paper's natural
frequencies).
"""

from __future__ import annotations

import functools
import itertools
from dataclasses import dataclass

import numpy as np
import scipy.sparse

from rotorstab.blade.properties import Blade
from rotorstab.errors import ConfigError

__all__ = ["DEFAULT_ELEMENTS", "FIELDS", "BladeModel", "build_model"]

#: Default number of elements over the span (more where stations demand it): the first
#: six frequencies of the bundled blades converge to better than 2e-5 relative
#: (docs/blade.md, convergence table).
DEFAULT_ELEMENTS = 64

#: The fields, in their order among a node's degrees of freedom (value, slope each).
FIELDS = ("axial", "lag", "flap", "torsion")
_U, _V, _W, _PHI = 0, 2, 4, 6
_PER_NODE = 8
#: Largest number of unknowns solved with dense matrices; more go sparse (ARPACK).
DENSE_LIMIT = 1500
#: Elements of the coarse model that bounds a sparse model's ω² (:attr:`BladeModel.coarse`).
COARSE_ELEMENTS = 16
_GAUSS = np.polynomial.legendre.leggauss(6)


@dataclass(frozen=True)
class BladeModel:
    """Assembled matrices of one blade, root condition applied.

    Attributes
    ----------
    blade : Blade
    nodes : ndarray, shape (n_nodes,)
        Node radii (m).
    mass : ndarray or scipy.sparse.csc_matrix, shape (n, n)
        Consistent mass matrix M over the free degrees of freedom (sparse when
        n > :data:`DENSE_LIMIT`, as are all the matrices).
    k0, k2 : ndarray or sparse, shape (n, n)
        Stiffness ``K(Ω) = k0 + Ω² k2`` (Ω in rad/s).
    field : ndarray of int, shape (n,)
        Index into :data:`FIELDS` of each free degree of freedom.
    dof : ndarray of int, shape (n,)
        Each free degree of freedom's index among all ``8 n_nodes``.
    index : ndarray of int, shape (n_el, 16)
        Each element's degrees of freedom among all ``8 n_nodes``.
    terms : tuple
        The strain and centrifugal energy terms behind k0 and k2 (:meth:`energy`).
    kinetic : tuple of 4 ndarray, shape (n, n)
        Kinetic energy matrices of axial, lag (in-plane), flap (out-of-plane) and
        torsional motion, mass offset couplings left out: with :meth:`field_energy`
        they name the modes.
    """

    blade: Blade
    nodes: np.ndarray
    mass: np.ndarray
    k0: np.ndarray
    k2: np.ndarray
    field: np.ndarray
    dof: np.ndarray
    index: np.ndarray
    terms: tuple
    kinetic: tuple

    def stiffness(self, omega: float) -> np.ndarray:
        """K at rotor speed ``omega`` (rad/s), shape (n, n)."""
        return self.k0 + omega**2 * self.k2

    @functools.cached_property
    def coarse(self) -> BladeModel:
        """A :data:`COARSE_ELEMENTS`-element model of the same blade, built once.

        Its ω² bound this model's from above: a sparse model's shift and its check
        are taken from them (:mod:`rotorstab.blade.modes`), at every speed of a fan.
        """
        return build_model(self.blade, COARSE_ELEMENTS)

    def _term_energies(self, shapes: np.ndarray, omega: float):
        full = np.zeros((self.index.max() + 1, shapes.shape[1]))
        full[self.dof] = shapes
        q = full[self.index]  # (n_el, 16, k)
        for group, field, weight, a, b in self.terms:
            qa = np.einsum("egi,eik->egk", a, q)
            qb = qa if b is None else np.einsum("egi,eik->egk", b, q)
            scale = (1.0 if b is None else 2.0) * (omega**2 if group == 2 else 1.0)
            yield field, scale * np.einsum("eg,egk,egk->k", weight, qa, qb)

    def energy(self, shapes: np.ndarray, omega: float) -> np.ndarray:
        """qᵀ K(Ω) q of each column of ``shapes`` (n, k), summed term by term: shape (k,).

        Equal to ``einsum('ik,ij,jk->k', shapes, K, shapes)`` in exact arithmetic, but
        without its cancellation for modes that barely strain stiff elements.
        """
        return sum(value for _, value in self._term_energies(shapes, omega))

    def field_energy(self, shapes: np.ndarray, omega: float, lam: np.ndarray) -> np.ndarray:
        """Each mode's energy by field of :data:`FIELDS`: shape (k, 4), rows summing to 1.

        Kinetic (ω² qᵀ M_f q) plus potential (the field's strain, tension and
        centrifugal terms, clipped at 0); couplings are left out. Kinetic energy alone
        cannot tell a twisted blade's edgewise mode (its displacement turns with the
        twist) and strain alone a hinged blade's rigid modes (none): the sum tells both.
        """
        kinetic = np.stack([np.sum(shapes * (part @ shapes), axis=0) for part in self.kinetic],
                           axis=1)  # fmt: skip
        potential = np.zeros_like(kinetic)
        for field, value in self._term_energies(shapes, omega):
            if field is not None:
                potential[:, field] += value
        # Both as fractions of the mode's energy ω²/2; a rigid-body mode (ω = 0, a lag
        # hinge on the axis) has only kinetic energy to go by.
        strained = lam > 1e-9 * max(float(np.max(lam, initial=0.0)), omega**2, 1e-300)
        scale = np.where(strained, 1.0 / np.where(strained, lam, 1.0), 0.0)
        out = kinetic + np.maximum(potential, 0.0) * scale[:, None]
        total = out.sum(axis=1, keepdims=True)
        return out / np.where(total > 0, total, 1.0)


def mesh(blade: Blade, elements: int) -> np.ndarray:
    """Node radii: every station inside the blade, each interval cut evenly.

    Parameters
    ----------
    blade : Blade
    elements : int
        Target element count over the span; each station interval gets
        ``ceil(elements · length / span)`` elements, so the count may exceed it.

    Returns
    -------
    ndarray, shape (n_nodes,)
    """
    if not (isinstance(elements, int) and 1 <= elements <= 2000):
        raise ConfigError(f"elements: {elements!r}; allowed: an integer 1…2000")
    r = blade.stations["r"]
    span = blade.radius - blade.root
    inner = r[(r > blade.root + 1e-12 * span) & (r < blade.radius - 1e-12 * span)]
    cuts = np.concatenate([[blade.root], inner, [blade.radius]])
    pieces = []
    for a, b in itertools.pairwise(cuts):
        count = max(1, int(np.ceil(elements * (b - a) / span - 1e-9)))
        pieces.append(np.linspace(a, b, count + 1)[:-1])
    return np.concatenate([*pieces, [blade.radius]])


def _tension_per_omega2(blade: Blade, nodes: np.ndarray, x: np.ndarray) -> np.ndarray:
    """T(x)/Ω² = ∫_x^R m r dr at points ``x`` of shape (n_el, n_gauss) (exact: m linear)."""
    g3, w3 = np.polynomial.legendre.leggauss(3)

    def integral(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        s = 0.5 * (a + b)[..., None] + 0.5 * (b - a)[..., None] * g3
        return 0.5 * (b - a) * np.sum(w3 * blade.table("mass", s) * s, axis=-1)

    a, b = nodes[:-1], nodes[1:]
    per_element = integral(a, b)
    beyond = np.concatenate([np.cumsum(per_element[::-1])[::-1][1:], [0.0]])
    return integral(x, np.broadcast_to(b[:, None], x.shape)) + beyond[:, None]


def _shape(length: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Hermite cubics and their x-derivatives at s ∈ [0, 1], shape (n_el, n_gauss, 4)."""
    h = length[:, None, None]
    s = s[None, :, None] * np.ones_like(h)
    n = np.concatenate([1 - 3 * s**2 + 2 * s**3, h * (s - 2 * s**2 + s**3),
                        3 * s**2 - 2 * s**3, h * (s**3 - s**2)], axis=-1)  # fmt: skip
    d1 = np.concatenate([(-6 * s + 6 * s**2) / h, 1 - 4 * s + 3 * s**2,
                         (6 * s - 6 * s**2) / h, 3 * s**2 - 2 * s], axis=-1)  # fmt: skip
    d2 = np.concatenate([(-6 + 12 * s) / h**2, (-4 + 6 * s) / h,
                         (6 - 12 * s) / h**2, (6 * s - 2) / h], axis=-1)  # fmt: skip
    return n, d1, d2


def _place(values: np.ndarray, offset: int) -> np.ndarray:
    """One field's 4 shape values spread into an element's 16 degrees of freedom."""
    out = np.zeros((*values.shape[:-1], 2 * _PER_NODE))
    out[..., [offset, offset + 1, _PER_NODE + offset, _PER_NODE + offset + 1]] = values
    return out


def _outer(weight: np.ndarray, a: np.ndarray, b: np.ndarray | None = None) -> np.ndarray:
    """Σ_g weight a bᵀ (symmetrized when b is given) per element: (n_el, 16, 16)."""
    if b is None:
        return np.einsum("eg,egi,egj->eij", weight, a, a)
    ab = np.einsum("eg,egi,egj->eij", weight, a, b)
    return ab + ab.transpose(0, 2, 1)


def build_model(blade: Blade, elements: int = DEFAULT_ELEMENTS) -> BladeModel:
    """Assemble M, K0 and K2 of a blade and apply its root condition.

    Parameters
    ----------
    blade : Blade
    elements : int
        Target number of elements (:func:`mesh`).

    Returns
    -------
    BladeModel
    """
    nodes = mesh(blade, elements)
    h = np.diff(nodes)
    gs, gw = _GAUSS
    s = 0.5 * (gs + 1.0)
    x = nodes[:-1, None] + h[:, None] * s  # (n_el, n_gauss)
    w = 0.5 * gw[None, :] * h[:, None]  # quadrature weights in x

    n, d1, d2 = _shape(h, s)
    u, du = _place(n, _U), _place(d1, _U)
    v, dv, ddv = _place(n, _V), _place(d1, _V), _place(d2, _V)
    wf, dw, ddw = _place(n, _W), _place(d1, _W), _place(d2, _W)
    phi, dphi = _place(n, _PHI), _place(d1, _PHI)

    t = blade.table
    m = t("mass", x)
    beta = blade.pitch(x)
    c, sn = np.cos(beta)[..., None], np.sin(beta)[..., None]
    e = t("mass_offset", x)
    k_polar2 = t("inertia_radius", x) ** 2
    k_chord2 = t("inertia_radius_flap", x) ** 2
    # Precone β_p (x along the coned blade): the centrifugal force's component along
    # the blade is cos²β_p of the flat rotor's, the flap direction feels the softening
    # sin²β_p m Ω² w², and axial and flap motion couple by sin β_p cos β_p m Ω² u w.
    cp2, sp2 = np.cos(blade.precone) ** 2, np.sin(blade.precone) ** 2
    spcp = np.sin(blade.precone) * np.cos(blade.precone)
    tension = cp2 * _tension_per_omega2(blade, nodes, x)

    # Stiffness as energy terms (group, field, weight, a, b): 2U = Σ weight (a·q)(b·q),
    # b = a when None; group 0 in k0, 2 in k2 (times Ω²). Kept besides the matrices: the
    # Rayleigh quotient of a near-rigid mode (a hinged blade's flapping under EI ≫ m Ω² R⁴)
    # summed from these has no cancellation, where qᵀ K q loses digits to K's stiff entries.
    ax, lag, flap, tor, both = 0, 1, 2, 3, None  # fields of FIELDS; both: a coupling
    terms = (
        (0, flap, w * t("ei_flap", x), c * ddw - sn * ddv, None),
        (0, lag, w * t("ei_lag", x), c * ddv + sn * ddw, None),
        (0, tor, w * t("gj", x), dphi, None),
        (0, ax, w * t("ea", x), du, None),
        (2, lag, w * tension, dv, None),
        (2, flap, w * tension, dw, None),
        (2, ax, -cp2 * w * m, u, None),
        (2, lag, -w * m, v, None),
        (2, flap, -sp2 * w * m, wf, None),
        (2, both, spcp * w * m, u, wf),
        (2, both, w * m * e * np.sin(beta), v, phi),
        (2, both, -w * m * e * x, phi, sn * dv - c * dw),
        (2, tor, cp2 * w * m * (k_polar2 - 2 * k_chord2) * np.cos(2 * beta), phi, None),
    )
    k0 = sum(_outer(wt, a, b) for g, _, wt, a, b in terms if g == 0)
    k2 = sum(_outer(wt, a, b) for g, _, wt, a, b in terms if g == 2)

    # Kinetic energy by field (rotor plane: lag v, flap w), for naming modes.
    parts = (_outer(w * m, u), _outer(w * m, v), _outer(w * m, wf), _outer(w * m * k_polar2, phi))
    mass = _outer(w * m, u) + _outer(w * m, v) + _outer(w * m, wf)
    mass -= _outer(w * m * e * np.sin(beta), v, phi)
    mass += _outer(w * m * e * np.cos(beta), wf, phi)
    mass += _outer(w * m * k_polar2, phi)

    total = _PER_NODE * len(nodes)
    index = (_PER_NODE * np.arange(len(h)))[:, None] + np.arange(2 * _PER_NODE)
    rows = np.broadcast_to(index[:, :, None], mass.shape)
    cols = np.broadcast_to(index[:, None, :], mass.shape)

    def assemble(blocks: np.ndarray):
        out = scipy.sparse.coo_matrix(
            (blocks.ravel(), (rows.ravel(), cols.ravel())), shape=(total, total)
        ).tocsr()[dof][:, dof]
        # Dense up to DENSE_LIMIT unknowns (LAPACK, all at once); sparse beyond (a blade
        # file with thousands of stations must not need gigabytes).
        return out.toarray() if len(dof) <= DENSE_LIMIT else out.tocsc()

    field = np.tile(np.repeat(np.arange(4), 2), len(nodes))
    keep = np.ones(total, dtype=bool)
    if not blade.has_axial:
        keep &= field != 0
    if not blade.has_torsion:
        keep &= field != 3  # rigid (no GJ) or massless and uncoupled (no inertia)
    held = {"cantilever": (_U, _V, _V + 1, _W, _W + 1, _PHI),
            "flap-hinge": (_U, _V, _V + 1, _W, _PHI),
            "hinged": (_U, _V, _W, _PHI)}[blade.root_condition]  # fmt: skip
    keep[list(held)] = False
    dof = np.flatnonzero(keep)
    return BladeModel(
        blade=blade,
        nodes=nodes,
        mass=assemble(mass),
        k0=assemble(k0),
        k2=assemble(k2),
        field=field[dof],
        dof=dof,
        index=index,
        terms=terms,
        kinetic=tuple(assemble(part) for part in parts),
    )
