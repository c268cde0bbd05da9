"""Newton kernels of the static, volume-controlled path following: the bordered tangent
system, one Newton iteration with its stability test, and the direct-differentiation step.

Each increment solves the bordered system

    [ K   -g ] [du]   = - [ F            ]      F = f_int(x; h_n) + (p_gas(V) - p) g,
    [ g^T  0 ] [dp]       [ V - V0 + lam ]      g = dV/dx,

by Newton's method, with the plastic history return-mapped from the last converged increment
(backward Euler in the strain increment). The tangent ``K`` is the exact derivative of the
discrete internal force (consistent tangent of the return map, by forward-mode autodiff),
assembled from coloured Jacobian-vector products (:mod:`~jaximplode.shell.colouring`). The
gas term's dense rank-one part ``p_gas'(V) g g^T`` is added exactly. Rigid-body modes allowed
by the supports (axial translation of a tube with free ends; translations and rotation of a
ring) are removed by a penalty on their amplitude, which does not change the equilibrium
because internal and pressure forces are exactly self-equilibrated. Rigid caps make each end
ring's axial DOFs one unknown (``T^T K T``), and a cap's residual is its ring's total axial
force.

Stability under volume control is positive definiteness of ``K`` on the constant-volume
subspace, tested by a Cholesky factorisation of ``K + beta g g^T`` (Finsler's lemma).

**Sensitivities** by direct differentiation along the path (Kleiber, Antúnez, Hien &
Kowalczyk 1997, *Parameter Sensitivity in Nonlinear Mechanics*, ch. 6): at every converged
increment ``A [du'; dp'] = -[dF/dtheta + dF/dh_n h_n'; dC/dtheta]`` with the same bordered
matrix ``A``, then the history's tangent by forward mode through the return map.

All lengths m, pressures Pa, volumes m^3, forces N.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from jaximplode.shell.colouring import JacobianPattern
from jaximplode.shell.model import ShellModel

__all__ = [
    "bordered_matrix",
    "newton_iteration",
    "out_of_balance",
    "residual",
    "rigid_modes",
    "tangent_step",
]


def out_of_balance(model: ShellModel, x, p, p_gas, hist):
    """Nodal out-of-balance force (N) at fixed scalar pressures, and the new history."""
    g = jax.grad(model.volume)(x)
    f_int, new, U, Wp = model.internal_force(x, hist)
    return (f_int + (p_gas - p) * g) * model.free, (new, U, Wp)


def residual(model: ShellModel, x, p, hist):
    """``(F, V)``: the out-of-balance force (N) at pressure `p` (Pa), and the volume (m^3)."""
    V = model.volume(x)
    F, _ = out_of_balance(model, x, p, model.gas_pressure_at(V), hist)
    return F, V


def rigid_modes(x, kinds, free_idx, dtype):
    """Unit rigid-body modes on the free DOFs ``(n_kinds, n_free)`` (-): e_x, e_y, e_z, rot_z."""
    ms = []
    for k in kinds:
        m = jnp.zeros_like(x)
        if k < 3:
            m = m.at[..., k].set(1.0)
        else:
            m = m.at[..., 0].set(-x[..., 1]).at[..., 1].set(x[..., 0])
        v = m.reshape(-1)[free_idx]
        ms.append(v / jnp.linalg.norm(v))
    if not ms:
        return jnp.zeros((0, free_idx.size), dtype)
    return jnp.stack(ms)


def bordered_matrix(model: ShellModel, pat: JacobianPattern, x, p, hist):
    """The bordered Newton matrix ``(n_red + 1)^2``, the residual (N), V (m^3), the history."""
    V, g = jax.value_and_grad(model.volume)(x)
    pg = model.gas_pressure_at(V)

    def fun(y):
        return out_of_balance(model, y, p, pg, hist)

    F, lin, (new, U, Wp) = jax.linearize(fun, x, has_aux=True)
    T = jnp.asarray(pat.tangents, x.dtype)
    vals = jax.vmap(lin)(T).reshape(-1)[pat.src]
    n = pat.n_red
    gf = pat.reduce(g.reshape(-1)[pat.free_idx])
    dpg = jax.grad(model.gas_pressure_at)(V)
    # the rigid modes are uniform on a tied ring: their value there is the group's mean
    M = rigid_modes(x, pat.rigid, pat.free_idx, x.dtype)
    if pat.n_red != pat.n_free:
        M = pat.reduce(M) / jnp.asarray(pat.counts, x.dtype)
        M = M / jnp.maximum(jnp.linalg.norm(M, axis=-1, keepdims=True), jnp.finfo(x.dtype).tiny)
    # K = T^T (dF/dx) T + p_gas' g g^T - alpha M^T M, K negative definite where stable; the
    # sparse part and the border are scattered straight into the reduced bordered matrix
    # (a tied ring's entries summed by the scatter), the dense low-rank parts added in one
    # product, so the dense matrix is written twice
    diag = jax.ops.segment_sum(jnp.where(pat.rows == pat.cols, vals, 0.0), pat.rows, n)
    alpha = jnp.mean(jnp.abs(diag + dpg * gf * gf))
    rows = np.concatenate([pat.rows, np.arange(n), np.full(n, n)])
    cols = np.concatenate([pat.cols, np.full(n, n), np.arange(n)])
    A = jnp.zeros((n + 1, n + 1), x.dtype).at[rows, cols].add(jnp.concatenate([vals, -gf, gf]))
    Ub = jnp.concatenate([gf[None], M], axis=0)  # (1 + n_rigid, n)
    c = jnp.concatenate([dpg[None], jnp.full((M.shape[0],), -alpha, x.dtype)])
    A = A.at[:n, :n].add((Ub.T * c) @ Ub)
    return A, pat.reduce(F.reshape(-1)[pat.free_idx]), V, new, U, Wp


@eqx.filter_jit
def newton_iteration(model, pat, x, p, hist, V_target, tols):
    """Newton update ``(x, p)`` (m, Pa), residual norms (N, m^3), stability, the history."""
    A, F, V, new, U, Wp = bordered_matrix(model, pat, x, p, hist)
    norms = jnp.stack([jnp.max(jnp.abs(F)), jnp.abs(V - V_target)])
    converged = (norms[0] <= tols[0]) & (norms[1] <= tols[1])
    # stability under volume control: K positive definite on the constant-volume subspace,
    # i.e. K + beta g g^T positive definite for a large beta (Finsler's lemma); a Cholesky
    # factorisation fails (NaN) exactly when it is not. det A cannot tell: the n-lobe modes
    # come in nearly equal pairs (cos n theta, sin n theta) whose sign changes cancel.
    n = A.shape[0] - 1
    pd = lambda B: jnp.all(jnp.isfinite(jnp.linalg.cholesky(B))).astype(x.dtype)

    def stability(_):
        # 2: stable under pressure and volume control; 1: volume control only; 0: neither.
        # Only the converged point's stability is used, and it needs no Newton update.
        K, gf = A[:n, :n], A[n, :n]
        beta = 1e3 * jnp.max(jnp.abs(jnp.diagonal(K))) / jnp.sum(gf * gf)
        Ks = -0.5 * (K + K.T)
        return pd(Ks + beta * jnp.outer(gf, gf)) + pd(Ks), jnp.zeros(n + 1, x.dtype)

    def update(_):
        rhs = -jnp.concatenate([F, (V - V_target)[None]])
        lu, piv = jax.scipy.linalg.lu_factor(A)
        return jnp.asarray(-1.0, x.dtype), jax.scipy.linalg.lu_solve((lu, piv), rhs)

    sign, d = jax.lax.cond(converged, stability, update, None)
    du = jnp.zeros(x.size, x.dtype).at[pat.free_idx].set(pat.expand(d[:-1])).reshape(x.shape)
    return x + du, p + d[-1], norms, sign, new, U, Wp


@eqx.filter_jit
def tangent_step(model, model_dot, pat, x, p, hist, hist_dot, x_held_dot, lam):
    """Direct differentiation of one converged increment: returns ``(x', p', h_n')``."""
    A, _, _, _, _, _ = bordered_matrix(model, pat, x, p, hist)

    def res(m, y, h):
        F, V = residual(m, y, p, h)
        Fr = pat.reduce(F.reshape(-1)[pat.free_idx])
        return jnp.concatenate([Fr, (V - m.volume0 + lam)[None]])

    _, r_dot = jax.jvp(res, (model, x, hist), (model_dot, x_held_dot, hist_dot))
    d = jnp.linalg.solve(A, -r_dot)
    x_dot = x_held_dot.reshape(-1).at[pat.free_idx].set(pat.expand(d[:-1])).reshape(x.shape)

    def new_hist(m, y, h):
        return m.internal_force(y, h)[1]

    _, h_dot = jax.jvp(new_hist, (model, x, hist), (model_dot, x_dot, hist_dot))
    return x_dot, d[-1], h_dot
