"""Rigid-body invariance, exact enclosed volume, the stable time step and energy balance."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax.scipy.spatial.transform import Rotation

from jaximplode.shell import (
    PlasticState,
    PressureRamp,
    aluminium_6061_t6,
    init_state,
    make_cylinder,
    make_ring,
    ring_flexural_frequency,
    simulate,
)

R, T, L = 0.02, 0.001, 0.1


def _cyl(**kw):
    return make_cylinder(R, L, T, aluminium_6061_t6(), 24, 9, ovality=0.01, eccentricity=0.05, **kw)


def test_rigid_body_motion_no_strain_no_force():
    m = _cyl()
    h = PlasticState.zeros(m.X.shape[:2] + (4, 5), m.X.dtype)
    rot = Rotation.from_rotvec(jnp.array([0.4, -0.7, 1.1])).as_matrix()
    x = m.X @ rot.T + jnp.array([0.3, -0.2, 0.5])
    em, kap = eqx.filter_jit(m.strains)(x)
    assert float(jnp.max(jnp.abs(em))) < 1e-12
    assert float(jnp.max(jnp.abs(kap)) * T) < 1e-10
    force = eqx.filter_jit(m.internal_force)
    f, _, U, _ = force(x, h)
    # reference force scale: a 1e-4 radial stretch
    f_ref, *_ = force(m.X * jnp.array([1.0001, 1.0001, 1.0]), h)
    assert float(jnp.max(jnp.abs(f))) < 1e-8 * float(jnp.max(jnp.abs(f_ref)))
    assert abs(float(U)) < 1e-20
    r = make_ring(R, T, aluminium_6061_t6(), 32, ovality=0.01)
    rot2 = Rotation.from_rotvec(jnp.array([0.0, 0.0, 0.9])).as_matrix()
    hr = PlasticState.zeros(r.X.shape[:2] + (4, 5), r.X.dtype)
    fr, *_ = eqx.filter_jit(r.internal_force)(r.X @ rot2.T + jnp.array([0.1, 0.2, 0.0]), hr)
    assert float(jnp.max(jnp.abs(fr))) < 1e-6


def test_exact_volume():
    m = make_cylinder(R, L, T, aluminium_6061_t6(), 24, 9)
    n = 24
    prism = 0.5 * n * R**2 * np.sin(2 * np.pi / n) * L
    np.testing.assert_allclose(float(m.volume(m.X)), prism, rtol=1e-12)
    # translation and rotation invariant; uniform scaling by s gives s^3
    rot = Rotation.from_rotvec(jnp.array([0.2, 0.3, 0.1])).as_matrix()
    np.testing.assert_allclose(float(m.volume(m.X @ rot.T + 1.0)), prism, rtol=1e-10)
    np.testing.assert_allclose(float(m.volume(1.1 * m.X)), 1.331 * prism, rtol=1e-12)


def test_stable_dt_bounds_max_frequency():
    for m in (_cyl(contact=False), make_ring(R, T, aluminium_6061_t6(), 48, contact=False)):
        x = m.X
        hv = jax.jit(
            lambda v, m=m, x=x: (
                jax.jvp(jax.grad(m.elastic_energy), (x,), (v,))[1] * m.free / m.mass[..., None]
            )
        )
        v = jax.random.normal(jax.random.PRNGKey(0), x.shape) * m.free
        for _ in range(300):
            w = hv(v)
            lam = jnp.linalg.norm(w) / jnp.linalg.norm(v)
            v = w / jnp.linalg.norm(w)
        dt_true = 2.0 / float(jnp.sqrt(lam))
        dt_est = float(m.stable_dt(1.0))
        assert dt_est <= 1.02 * dt_true
        assert dt_est > 0.6 * dt_true


def _flat_contact(n, d):
    """Nodes of a ring section crushed flat: two walls `d` (m) apart, nodes facing."""
    h, half = 2 * np.pi * R / n, n // 2
    X = np.zeros((n, 1, 3))
    for j in range(half):
        X[j, 0] = [(j - (half - 1) / 2) * h, d / 2, 0.0]
        X[half + j, 0] = [((half - 1) / 2 - j) * h, -d / 2, 0.0]
    return jnp.asarray(X)


def test_stable_dt_bounds_the_contact_springs_of_walls_lying_flat():
    """Two walls pressed flat on each other (the end of a collapse): the penalty springs'
    highest frequency, from the contact energy's Hessian, against the contact term of the
    step's bound, ``(2 / dt)^2`` with contact less without. Each node is in four
    node-segment pairs, so it is 8 k / m, not the one spring's k / m that the earlier
    bound counted (1.1 k / m here, a factor 7 short; a crush in vacuum then gained
    spurious energy in a slam). Measured on 32 nodes: 8.03 k / m at a tenth of a wall
    thickness of overlap and 8.10 at half (the penalty's tangential terms)."""
    n = 32  # 48 nodes give 8.08 and 8.22 k / m as well
    r = make_ring(R, T, aluminium_6061_t6(), n, contact=True)
    w2_bound = (2.0 / float(r.stable_dt(1.0))) ** 2 - (
        2.0 / float(make_ring(R, T, aluminium_6061_t6(), n, contact=False).stable_dt(1.0))
    ) ** 2
    M = np.repeat(np.asarray(r.mass).reshape(-1), 3)
    free = np.asarray(r.free).reshape(-1) > 0
    hess = jax.jit(jax.hessian(r.contact_energy))
    for overlap in (0.1, 0.5):
        x = _flat_contact(n, (1.0 - overlap) * T)
        assert float(r.min_wall_gap(x)) < 0  # the walls do overlap
        H = np.asarray(hess(x)).reshape(3 * n, 3 * n)
        lam = np.linalg.eigvalsh((H / np.sqrt(np.outer(M, M)))[free][:, free]).max()
        print(f"overlap {overlap} t: omega^2 {lam:.3e}, bound {w2_bound:.3e}")
        assert lam <= 1.04 * w2_bound  # the bound's step within 2 %, as above
        assert lam > 0.9 * w2_bound


def test_free_vibration_energy_conserved_10_periods():
    mat = aluminium_6061_t6(elastic=True)
    r = make_ring(R, T, mat, 48, contact=False)
    th = jnp.arange(48) * 2 * np.pi / 48
    w = 0.05 * jnp.cos(2 * th)
    v0 = jnp.zeros_like(r.X).at[:, 0, 0].set(w * jnp.cos(th)).at[:, 0, 1].set(w * jnp.sin(th))
    load = PressureRamp()
    s0 = init_state(r, load, v0=v0)
    period = 2 * np.pi / ring_flexural_frequency(68.9e9, 0.33, 2700.0, R, T, 2)
    dt = float(r.stable_dt())
    n_save = 200
    every = int(np.ceil(10 * period / dt / n_save))
    _, h = simulate(r, s0, load, dt=dt, n_save=n_save, save_every=every)
    E = np.asarray(h["U"] + h["K"])
    print(
        f"energy drift over {float(h['t'][-1]) / period:.1f} periods: "
        f"{(E.max() - E.min()) / E[0]:.2e}"
    )
    assert float(h["t"][-1]) >= 10 * period
    assert (E.max() - E.min()) / E[0] < 5e-3
    assert float(np.max(h["U"])) > 0.3 * E[0]  # energy really sloshes into strain


def test_pressure_field_matches_uniform_and_gas_is_adiabatic():
    m = make_cylinder(R, L, T, aluminium_6061_t6(), 24, 9, ovality=0.01, gas_pressure=1e5)
    x = m.X * jnp.array([0.99, 1.01, 0.98])
    f_uniform = m.pressure_force(x, 2e6)
    f_field = m.pressure_force(x, jnp.full((24, 9), 2e6))
    scale = float(jnp.max(jnp.abs(f_uniform)))
    # face-by-face application of a uniform field is the exact -p dV/dx up to the cap fans'
    # in-plane part, which the held end rings do not feel
    diff = (f_uniform - f_field) * m.free
    assert float(jnp.max(jnp.abs(diff))) < 1e-10 * scale
    V = m.volume(x)
    dE = jax.grad(m.gas_energy)(V)
    np.testing.assert_allclose(float(dE), -float(m.gas_pressure_at(V)), rtol=1e-10)
    np.testing.assert_allclose(float(m.gas_pressure_at(0.5 * m.volume0)), 1e5 * 2**1.4, rtol=1e-10)


def _hairpin(gap):
    """A 16-node ring section folded flat (mode 2): two walls `gap` apart joined by one-node
    hinges at x = +-a."""
    n, a = 16, 0.03
    s = np.linspace(0.0, 1.0, n // 2 + 1)
    top = np.stack([a * (1 - 2 * s), np.full_like(s, 0.5 * gap), 0 * s], -1)
    top[0, 1] = top[-1, 1] = 0.0
    bot = top[1:-1][::-1] * np.array([1.0, -1.0, 1.0])
    return jnp.asarray(np.concatenate([top[:-1], top[-1:], bot]))


def test_section_normal_smooth_through_a_hairpin_fold():
    """The section normal at a fold tip turns by O(motion / segment length), not
    O(motion / |x_+ - x_-|): a 1 um motion of a neighbour of the tip of a hairpin closed to
    5 um (as measured in the coupled collapse) turns the old central-tangent normal by about
    ten degrees."""
    from jaximplode.shell.model import section_normal
    from jaximplode.shell.vectors import cross, safe_norm

    x = _hairpin(5e-6)
    tz = jnp.zeros_like(x).at[:, 2].set(1.0)
    dx = jnp.zeros_like(x).at[1, 0].set(1e-6)

    def normals(y):
        yp, ym = jnp.roll(y, -1, 0), jnp.roll(y, 1, 0)
        old = cross(yp - ym, tz)
        return section_normal(y, yp, ym, tz)[0], (old / safe_norm(old)[:, None])[0]

    (n0, o0), (n1, o1) = normals(x), normals(x + dx)
    turn_new = float(jnp.arccos(jnp.clip(jnp.dot(n0, n1), -1, 1)))
    turn_old = float(jnp.arccos(jnp.clip(jnp.dot(o0, o1), -1, 1)))
    print(f"\ntip normal turn for 1 um: new {turn_new:.2e} rad, central tangent {turn_old:.2e}")
    assert abs(float(n0[0]) - 1.0) < 1e-6  # the tip's normal points out of the fold
    assert turn_new < 1e-3
    assert turn_old > 0.1


def test_fold_closure_contact():
    """A hinge's two walls may not pass closer than a wall thickness. A V-shaped fold whose
    only close pair is the hinge node's two neighbours (the pairs the wall contact excludes):
    the contact energy is zero at a gap of 1.2 t and grows as (t - d)^2 below, d the
    distance from a neighbour to the hinge's other segment."""
    m = make_ring(0.019, 0.0009, aluminium_6061_t6(), 16, contact=True)
    t = 0.0009

    def vfold(gap):
        x = _hairpin(gap)
        k = np.arange(16)
        open_ = np.where((k >= 2) & (k <= 14), 2e-3 * (np.minimum(k, 16 - k) - 1), 0.0)
        open_[8] = 0.0
        return x.at[:, 1].add(jnp.sign(x[:, 1]) * jnp.asarray(open_))

    E = [float(m.contact_energy(vfold(g)[:, None, :])) for g in (1.2 * t, 0.9 * t, 0.8 * t)]
    gaps = [float(jnp.linalg.norm(vfold(0.9 * t)[1] - vfold(0.9 * t)[15])) / t]
    print(f"\nfold contact energy at gaps 1.2, 0.9, 0.8 t: {E}; neighbours {gaps[0]:.3f} t")
    assert E[0] == 0.0 and E[1] > 0.0

    def gap(g):  # a neighbour's distance to the hinge's other segment (numpy, independent)
        x = np.asarray(vfold(g))
        q, a, b = x[1], x[0], x[15]
        u = np.clip(np.dot(q - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0)
        return np.linalg.norm(q - a - u * (b - a))

    ratio = ((t - gap(0.8 * t)) / (t - gap(0.9 * t))) ** 2
    assert abs(E[2] / E[1] - ratio) < 1e-6  # quadratic in the penetration


def test_fold_contact_stops_a_hinge_folding_back_onto_its_wall():
    """A one-node hinge folded past a hairpin: the tip's neighbour lies on the tip's other
    segment (the walls overlap, the turning angle is pi, where the section normal flips),
    while the two neighbours stay far more than a wall thickness apart. The fold contact
    measures the neighbour's distance to that segment, not to the other neighbour, so it
    resists with its full penalty ``k/2 t^2``; a point-point gap saw nothing here."""
    t = 0.0009
    m = make_ring(0.019, t, aluminium_6061_t6(), 16, contact=True)
    x = _hairpin(1.5 * t)
    x_back = x.at[1].set(0.5 * (x[0] + x[15]))  # on the segment [x_0, x_15]
    neighbours = float(jnp.linalg.norm(x_back[1] - x_back[15]))
    E_flat = float(m.contact_energy(x[:, None, :]))
    E_back = float(m.contact_energy(x_back[:, None, :]))
    area = float(jnp.sum(m.w_corner[1]))
    h = float(m.radius) * 2.0 * np.pi / 16
    k = float(m.contact_stiffness * m.material.E) * t * area / h**2
    print(f"\nneighbours {neighbours / t:.2f} t apart; E {E_flat:.3g} -> {E_back:.4g} J")
    assert neighbours > 3.0 * t
    assert E_flat == 0.0
    np.testing.assert_allclose(E_back, 0.5 * k * t**2, rtol=1e-6)


def test_axial_fold_contact_stops_a_generator_hinge_closing_through_itself():
    """The fold guard along the generator: one column's node ``j + 1`` folded back onto the
    segment ``[x_j, x_{j-1}]``, `d` from it (node ``j + 2`` turned away from it). The axial
    hinge's two segments lie on each other, where the central axial tangent of the bending
    strains vanishes. The contact energy is zero in the reference and at ``d = 1.2 t``, and
    ``k/2 (t - d)^2`` below (``k`` the hinge node's penalty stiffness). Without the guard
    the in-row contact sees nothing here; on the ``Al_150_2`` shell crushed with rigid caps
    (the tube folds axially) the fold passed 170 degrees and 1.7 kJ of spurious plastic
    work appeared (``tests/shell/test_collapse.py``)."""
    m = make_cylinder(R, L, T, aluminium_6061_t6(), 24, 9, contact=True)
    i, j = 5, 4
    X = np.asarray(m.X)
    radial = X[i, j] * np.array([1.0, 1.0, 0.0])
    radial = radial / np.linalg.norm(radial)

    def folded(d):
        # node j + 1 on the hinge's other segment, node j + 2 turned out radially from it,
        # so that no other hinge of the column comes within a wall thickness
        p = 0.5 * (X[i, j] + X[i, j - 1]) + d * radial
        x = jnp.asarray(X).at[i, j + 1].set(jnp.asarray(p))
        return x.at[i, j + 2].set(jnp.asarray(p + 3.0 * T * radial))

    energy = eqx.filter_jit(m.contact_energy)
    assert float(energy(m.X)) == 0.0
    E = {f: float(energy(folded(f * T))) for f in (1.2, 0.7, 0.4)}
    area = float(jnp.sum(m.w_corner[i, j]))
    h = float(m.radius) * 2.0 * np.pi / 24
    k = float(m.contact_stiffness * m.material.E) * T * area / h**2
    print(f"\naxial fold contact energy at d = 1.2, 0.7, 0.4 t: {E}")
    assert E[1.2] == 0.0
    for f in (0.7, 0.4):
        np.testing.assert_allclose(E[f], 0.5 * k * ((1.0 - f) * T) ** 2, rtol=1e-6)
    # the force pushes the folded node away from the segment it lies on
    g = jax.grad(m.contact_energy)(folded(0.4 * T))
    assert float(jnp.dot(-g[i, j + 1], jnp.asarray(radial))) > 0.0


def _flattened(m, gap, shift):
    """The cylinder's mid-section flattened to two walls `gap` apart (nodes at the same x on
    both walls), the upper wall's nodes shifted axially by `shift` (m)."""
    X = np.asarray(m.X).copy()
    th = np.arange(m.n_theta) * 2 * np.pi / m.n_theta
    X[..., 0] = R * np.cos(th)[:, None]
    X[..., 1] = np.sign(np.sin(th))[:, None] * 0.5 * gap
    X[np.sin(th) > 0, :, 2] += shift
    return jnp.asarray(X)


def test_between_rows_contact_sees_walls_offset_across_rows():
    """Two flattened walls 0.6 t apart whose node rows are offset by half a row: the section
    contact (node against its own row's segments) measures the distance to a segment half a
    row away and sees nothing; the between-rows contact sees the wall, with the penalty
    ``k/2 (t - d)^2`` on the node's distance to the facing quads. With the rows aligned the
    between-rows term adds exactly nothing to the section contact (no double count)."""
    kw = dict(contact=True, dtype=jnp.float64)
    m0 = make_cylinder(R, L, T, aluminium_6061_t6(), 24, 9, **kw)
    m1 = make_cylinder(R, L, T, aluminium_6061_t6(), 24, 9, contact_rows=True, **kw)
    dz = float(m0.dz)
    aligned = _flattened(m0, 0.6 * T, 0.0)
    offset = _flattened(m0, 0.6 * T, 0.5 * dz)
    e0, e1 = eqx.filter_jit(m0.contact_energy), eqx.filter_jit(m1.contact_energy)
    E0a, E1a = float(e0(aligned)), float(e1(aligned))
    E0o, E1o = float(e0(offset)), float(e1(offset))
    print(f"\naligned: section {E0a:.4g} J, with rows {E1a:.4g} J; offset: {E0o:.4g}, {E1o:.4g} J")
    assert E0a > 0.0 and E1a == E0a
    # aligned, each node faces a vertex and sits in two node-segment pairs; offset, the
    # between-rows term takes the one nearest facet per node, about half of that
    assert E0o < 0.1 * E0a and 0.3 * E0a < E1o - E0o < 0.7 * E0a
    g = jax.grad(m1.contact_energy)(offset)
    # the walls are pushed apart: the upper wall up, the lower wall down
    th = np.arange(24) * 2 * np.pi / 24
    up, lo = np.sin(th) > 0.3, np.sin(th) < -0.3
    assert float(jnp.sum(-g[up][..., 1])) > 0.0 and float(jnp.sum(-g[lo][..., 1])) < 0.0
