"""Linear buckling and free-vibration eigenvalue estimates, and the classical formulas.

Both eigenproblems use the exact tangent stiffness of the discrete shell, taken by automatic
differentiation (Hessian-vector products of the strain energy, ``jax.jvp`` of ``jax.grad``).
For a perfect cylinder the stiffness is block-circulant in theta, so the modes separate into
Fourier harmonics; we project onto the harmonic ``n`` basis (``w ~ cos n theta``,
``v ~ sin n theta``, ``u ~ cos n theta``, free in every axial row), which is an invariant
subspace, and solve a ``3 n_z`` eigenproblem per ``n`` (exact for the discrete model).

*Linear buckling* (classical, e.g. Brush & Almroth, *Buckling of Bars, Plates and Shells*,
1975, ch. 5): the linear prebuckling state ``u1`` under unit hydrostatic pressure solves
``K0 u1 = -dV/dx`` in the axisymmetric subspace; the load-geometric stiffness is
``Ks = d/dp Hess[U + p V](X + p u1)`` at ``p = 0`` (follower pressure and prestress), and the
critical pressure is the smallest positive ``p`` with ``det(K0 + p Ks) = 0``. The result is
differentiable (``jnp.linalg.eigh``) with respect to every leaf (thickness, modulus, ...).

*Free vibration*: ``K0 phi = omega^2 M phi`` with the lumped mass.

The closed forms are von Mises' (Windenburg & Trilling 1934, "Collapse by instability of thin
cylindrical shells under external pressure", Trans. ASME 56, the hydrostatic "lateral plus end
load" form) and the ring results of Timoshenko & Gere (1961, section 7.5) and of Love.
"""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from jaximplode.shell.model import ShellModel

__all__ = [
    "von_mises_pressure",
    "von_mises_minimum",
    "ring_buckling_pressure",
    "ring_flexural_frequency",
    "cylinder_breathing_frequency",
    "fourier_basis",
    "modal_frequencies",
    "linear_buckling_pressure",
    "linear_buckling",
    "buckling_mode",
]


# ------------------------------------------------------------------ closed forms
def von_mises_pressure(E, nu, R, t, L, n):
    """von Mises critical hydrostatic pressure (Pa), simply supported, lateral + end load,
    for ``n`` circumferential waves and one axial half-wave. R is the mid-surface radius."""
    a = math.pi * R / L
    f1 = 1.0 / ((n**2 / a**2 + 1.0) ** 2)
    f2 = t**2 / (12.0 * R**2 * (1.0 - nu**2)) * (n**2 - 1.0 + a**2) ** 2
    return E * t / R / (n**2 - 1.0 + 0.5 * a**2) * (f1 + f2)


def von_mises_minimum(E, nu, R, t, L, n_max=30):
    """``(p_cr, n)`` minimised over ``n >= 2``."""
    ps = [von_mises_pressure(E, nu, R, t, L, n) for n in range(2, n_max + 1)]
    k = int(np.argmin(ps))
    return float(ps[k]), k + 2


def ring_buckling_pressure(E, nu, R, t):
    """Plane-strain ring under hydrostatic pressure: ``E t^3 / (4 R^3 (1 - nu^2))`` (Pa)."""
    return E * t**3 / (4.0 * R**3 * (1.0 - nu**2))


def ring_flexural_frequency(E, nu, rho, R, t, n):
    """Inextensional flexural frequency (rad/s) of a plane-strain ring:
    ``omega^2 = D n^2 (n^2-1)^2 / (rho t R^4 (n^2+1))``, ``D = E t^3 / (12 (1-nu^2))``."""
    D = E * t**3 / (12.0 * (1.0 - nu**2))
    return math.sqrt(D / (rho * t * R**4) * n**2 * (n**2 - 1.0) ** 2 / (n**2 + 1.0))


def cylinder_breathing_frequency(E, nu, rho, R, t, L, m=1):
    """Axisymmetric breathing frequency (rad/s) of a simply supported (N_x = 0) cylinder,
    the upper root of the coupled (u, w) membrane-bending system with ``lambda = m pi / L``."""
    lam = m * math.pi / L
    C = E * t / (1.0 - nu**2)
    D = E * t**3 / (12.0 * (1.0 - nu**2))
    K = np.array([[C * lam**2, -C * nu * lam / R], [-C * nu * lam / R, C / R**2 + D * lam**4]])
    return math.sqrt(np.linalg.eigvalsh(K)[-1] / (rho * t))


# ------------------------------------------------------------ discrete eigenproblems
def _basis_slots(model: ShellModel, zero: bool, rigid_axial: bool):
    """Static list of ``(row j, component k)`` (k: 0 radial, 1 circumferential, 2 axial)."""
    nz = model.n_z
    slots = []
    for j in range(nz):
        end = nz > 1 and j in (0, nz - 1)
        for k in range(3):
            if model.ring and (k == 2 or (zero and k == 1)):
                continue
            if end and k < 2:
                continue
            if k == 2 and end and model.end_axial == "held":
                continue
            # a rigid cap's ring translates as one: no axial motion of harmonic n >= 1
            if k == 2 and end and model.end_axial == "rigid" and not zero:
                continue
            if k == 2 and rigid_axial and zero and j == 0:
                continue
            slots.append((j, k))
    return slots


def fourier_basis(model: ShellModel, n, *, rigid_axial: bool = False):
    """Orthonormal basis ``(nb, nt, nz, 3)`` of harmonic `n` over the free DOFs. The
    structure is static (``n = 0`` or not, a Python int or a traced integer ``>= 1``).
    ``rigid_axial`` removes the axial rigid-body translation for n = 0 (first row held)."""
    zero = isinstance(n, int) and n == 0
    nt, nz = model.n_theta, model.n_z
    dtype = model.X.dtype
    th = jnp.asarray(np.arange(nt) * 2.0 * np.pi / nt, dtype)
    c, s = jnp.cos(n * th), jnp.sin(n * th)
    o = jnp.zeros_like(th)
    er = jnp.stack([jnp.cos(th), jnp.sin(th), o], -1)
    et = jnp.stack([-jnp.sin(th), jnp.cos(th), o], -1)
    ez = jnp.stack([o, o, o + 1.0], -1)
    comps = [er * c[:, None], et * (jnp.ones_like(th) if zero else s)[:, None], ez * c[:, None]]
    vecs = []
    for j, k in _basis_slots(model, zero, rigid_axial):
        f = comps[k] / jnp.linalg.norm(comps[k])
        vecs.append(jnp.zeros((nt, nz, 3), dtype).at[:, j].set(f))
    return jnp.stack(vecs)


def _hvp(fun, x, v):
    return jax.jvp(jax.grad(fun), (x,), (v,))[1]


def _reduced(fun, x, B):
    HB = jax.vmap(lambda b: _hvp(fun, x, b))(B)
    K = jnp.einsum("aijk,bijk->ab", B, HB)
    return 0.5 * (K + K.T)


@eqx.filter_jit
def modal_frequencies(model: ShellModel, n: int, return_modes: bool = False):
    """Free-vibration circular frequencies (rad/s) of harmonic `n`, ascending; with
    `return_modes` also the mode shapes ``(n_modes, nt, nz, 3)`` (displacements)."""
    B = fourier_basis(model, n)
    K = _reduced(model.elastic_energy, model.X, B)
    Md = jnp.einsum("aijk,ij->a", B**2, model.mass)
    s = 1.0 / jnp.sqrt(Md)
    w2, vec = jnp.linalg.eigh(K * s[:, None] * s[None, :])
    w = jnp.sqrt(jnp.maximum(w2, 0.0))
    if not return_modes:
        return w
    return w, jnp.einsum("am,aijk->mijk", vec * s[:, None], B)


def _potential(model: ShellModel, p):
    return lambda x: model.elastic_energy(x) + p * model.volume(x)


def prebuckling_state(model: ShellModel):
    """Linear axisymmetric displacement ``(nt, nz, 3)`` per unit external pressure (m/Pa)."""
    B0 = fourier_basis(model, 0, rigid_axial=model.end_axial in ("free", "rigid"))
    K0 = _reduced(model.elastic_energy, model.X, B0)
    g = jnp.einsum("aijk,ijk->a", B0, jax.grad(model.volume)(model.X))
    return jnp.einsum("a,aijk->ijk", jnp.linalg.solve(K0, -g), B0)


def _buckling_n(model: ShellModel, u1, n: int):
    B = fourier_basis(model, n)

    def Kp(p):
        return _reduced(_potential(model, p), model.X + p * u1, B)

    K0, Ks = jax.jvp(Kp, (jnp.zeros((), model.X.dtype),), (jnp.ones((), model.X.dtype),))
    L = jnp.linalg.cholesky(K0)
    Li = jax.scipy.linalg.solve_triangular(L, jnp.eye(K0.shape[0], dtype=K0.dtype), lower=True)
    A = -Li @ Ks @ Li.T
    lam, vec = jnp.linalg.eigh(0.5 * (A + A.T))
    phi = jax.scipy.linalg.solve_triangular(L.T, vec[:, -1], lower=False)
    return 1.0 / lam[-1], jnp.einsum("a,aijk->ijk", phi, B)


@eqx.filter_jit
def linear_buckling_pressure(model: ShellModel, n: int):
    """Linear critical hydrostatic pressure (Pa) of harmonic `n` (differentiable)."""
    return _buckling_n(model, prebuckling_state(model), n)[0]


@eqx.filter_jit
def _buckling_all(model: ShellModel, n_values: tuple):
    u1 = prebuckling_state(model)
    ns = jnp.asarray(n_values, model.X.dtype)
    return jax.vmap(lambda n: _buckling_n(model, u1, n)[0])(ns)


def linear_buckling(model: ShellModel, n_values=None):
    """Linear buckling over harmonics: returns ``(p_min (Pa), n_min, {n: p_n})``.
    Host-side loop over the static wave numbers."""
    if n_values is None:
        n_values = range(2, max(3, min(model.n_theta // 6, 16)) + 1)
    if min(n_values) < 1:
        raise ValueError("linear_buckling needs harmonics n >= 1")
    n_values = tuple(int(n) for n in n_values)
    ps = dict(zip(n_values, (float(v) for v in _buckling_all(model, n_values)), strict=True))
    n_min = min(ps, key=ps.get)
    return ps[n_min], n_min, ps


@eqx.filter_jit
def buckling_mode(model: ShellModel, n: int, amplitude):
    """Buckling mode of harmonic `n` scaled to a largest radial displacement `amplitude` (m):
    a displacement field ``(nt, nz, 3)`` usable as ``imperfection_field``."""
    _, phi = _buckling_n(model, prebuckling_state(model), n)
    X = model.X
    r = X[..., :2] / jnp.linalg.norm(X[..., :2], axis=-1, keepdims=True)
    w = jnp.sum(phi[..., :2] * r, -1)
    return phi * (amplitude / jnp.max(jnp.abs(w)))
