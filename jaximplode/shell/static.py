"""Static collapse-pressure predictor: volume-controlled Newton path following.

The tube is loaded by external pressure ``p`` and its equilibrium path is followed in the
withdrawn volume ``lambda = V0 - V`` (volume control), the static counterpart of the
liquid-filled test vessel. Volume control passes the limit point of pressure loading without an
arc-length constraint, as long as ``V`` itself decreases monotonically along the path, which it
does for tubes and rings under external pressure (Riks 1979; Crisfield 1981, "A fast
incremental/iterative solution procedure that handles snap-through", Comput. Struct. 13 —
displacement/volume control as the simplest continuation). Each increment is solved by
Newton's method on the bordered system of :mod:`~jaximplode.shell.newton`, with the exact
tangent assembled by the colouring of :mod:`~jaximplode.shell.colouring`; a secant
predictor starts each increment, the increment grows after easy solves and shrinks after
failed ones, and a loss of stability is located by bisection.

Why static as well as the dynamic-relaxation predictor (:mod:`~jaximplode.shell.collapse`):
with small imperfections the buckling mode grows slowly near the bifurcation (the relaxation
time diverges as the tangent stiffness goes to zero), so any finite ramp overshoots the limit
pressure (the specimen: 2.27 MPa dynamic against about 2.1 MPa theory). A static path has no
rate and no damping to choose.

**Collapse pressure** is the vertex of the parabola through the three increments around the
largest pressure, a smooth function of the increments' pressures at fixed control values.

**Sensitivities** (design gradients along `tangents`) by direct differentiation along the
path (Kleiber, Antúnez, Hien & Kowalczyk 1997, *Parameter Sensitivity in Nonlinear Mechanics*,
ch. 6; :func:`~jaximplode.shell.newton.tangent_step` at every converged increment), then
through the parabola's vertex: the exact derivative of the discrete predictor, for any number
of directions at the cost of one extra solve per increment each.

All lengths m, pressures Pa, volumes m^3.
"""

from __future__ import annotations

import dataclasses
import math
import time

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from jaximplode.shell.collapse import (
    CollapseResult,
    collapse_result,
    lobe_count,
    reference_pressure,
)
from jaximplode.shell.colouring import jacobian_pattern
from jaximplode.shell.dynamics import PressureRamp, init_state
from jaximplode.shell.material import PlasticState
from jaximplode.shell.model import ShellModel
from jaximplode.shell.newton import newton_iteration, tangent_step

__all__ = ["StaticSettings", "predict_collapse_static"]


@dataclasses.dataclass(frozen=True)
class StaticSettings:
    """Host-side numbers of the path following.

    - `increments`: the first volume increment is ``lambda_ref / increments``, with
      ``lambda_ref`` the volume the tube gives up at the reference pressure on its linear
      (breathing) path.
    - `grow`, `shrink`: increment factors after an easy (<= `easy_iterations`) or a failed
      Newton solve; `min_fraction`: give up below this fraction of the first increment.
    - `max_increment`: cap on an increment, as a multiple of the first.
    - `tol`: convergence, ``max |F| <= tol * p_ref * A_node`` and ``|V - V_target| <= tol *
      lambda_ref``; `max_iterations` per increment.
    - `drop`: stop once the pressure has fallen below ``drop`` times its peak;
      `deflection`: or once the mid-length section has moved inwards by this fraction of R;
      `max_lambda`: or after this many ``lambda_ref`` of withdrawn volume.
    - `peak_refine`: once the peak is bracketed, restart from the increment before it with
      increments this many times smaller (0 switches off), so the parabola sees the top.
    - `bisections`: halvings of the increment that locate a loss of stability (a
      bifurcation of the volume-controlled path: the stiffness on the constant-volume subspace
      is no longer positive definite).
    - `continue_dynamic`: past such a point, continue with the dynamic-relaxation predictor
      (:func:`~jaximplode.shell.predict_collapse`, slow ramp) from the last stable state; its
      dynamics choose the stable branch. Otherwise stop there (status ``bifurcation``).
    """

    increments: int = 12
    grow: float = 1.5
    shrink: float = 0.25
    easy_iterations: int = 4
    min_fraction: float = 1e-5
    max_increment: float = 2.0
    tol: float = 1e-9
    max_iterations: int = 12
    drop: float = 0.97
    deflection: float = 0.1
    max_lambda: float = 40.0
    peak_refine: int = 4
    max_increments: int = 400
    bisections: int = 6
    continue_dynamic: bool = True


def _vertex(lams, ps):
    """Vertex of the parabola through three points (differentiable in `ps`)."""
    (l0, l1, l2), (p0, p1, p2) = lams, ps
    d1 = (p1 - p0) / (l1 - l0)
    d2 = (p2 - p1) / (l2 - l1)
    c = (d2 - d1) / (l2 - l0)
    b = d1 - c * (l0 + l1)
    ok = c < 0
    lv = jnp.where(ok, -b / (2 * jnp.where(ok, c, -1.0)), l1)
    pv = jnp.where(ok, p0 + (lv - l0) * (d1 + c * (lv - l1)), p1)
    return jnp.maximum(pv, jnp.maximum(jnp.maximum(p0, p1), p2))


def predict_collapse_static(
    model: ShellModel,
    *,
    p_ref=None,
    settings: StaticSettings | None = None,
    linear=True,
    n_values=None,
    tangents=(),
    ramp: dict | None = None,
    lam_ref=None,
    log=None,
) -> CollapseResult:
    """Quasi-static collapse pressure, lobe count and pre-collapse state of `model` by
    volume-controlled Newton path following (see the module docstring).

    **Arguments:**

    - `p_ref`: expected collapse pressure (Pa), sizes the first increment (default: the
      smaller of von Mises / ring buckling and hoop yield ``sigma_y t / R``).
    - `settings`: a :class:`StaticSettings`.
    - `linear`: also compute the linear eigenvalue estimate (cylinders).
    - `tangents`: model tangents (pytrees like `model`, e.g. from
      ``jax.jvp(build, (theta,), (e,))``); the result's ``history["dp_dtheta"]`` then holds
      the derivative of the collapse pressure along each (Pa per unit of the direction),
      defined where the peak is a smooth maximum bracketed by the static path, NaN otherwise
      (a bifurcation, or a path that ends at its largest pressure). Matches central
      differences of the whole predictor to < 1e-6 on the elastic-plastic ring
      (tests/shell/test_static.py); use `lam_ref` to keep the increments fixed for such a
      comparison.
    - `lam_ref`: the withdrawn-volume scale (m^3) that sizes the increments (default: from
      `p_ref` and the breathing stiffness). Fix it to compare runs on the same increments,
      e.g. for finite differences.
    - `ramp`: keyword arguments of :func:`~jaximplode.shell.ramp_settings` for the dynamic
      continuation past a bifurcation (its slow rate is used).
    - `log`: ``None``, or a callable given one line of text per event (the Newton
      iteration's compile and its wall time, each converged increment ``"increment K:
      ..."``, the dynamic continuation), host side; it changes no result.

    Contact is not part of the static problem (the path stops at the limit point, before the
    walls meet); ``model.contact`` is ignored. Material rate effects are ignored (static).
    """
    t0 = time.perf_counter()
    st = settings or StaticSettings()
    if model.contact:
        model = dataclasses.replace(model, contact=False)
    tangents = [dataclasses.replace(m, contact=False) if m.contact else m for m in tangents]
    pat = jacobian_pattern(model)
    dtype = model.X.dtype
    mat = model.material
    E, nu = float(mat.E), float(mat.nu)
    R, t = float(model.radius), float(jnp.mean(model.thickness))
    p_ref = reference_pressure(model) if p_ref is None else float(p_ref)
    V0 = float(model.volume0)
    Kb = E * t / (2.0 * R * V0 * (1.0 - nu**2))
    lam_ref = p_ref / Kb if lam_ref is None else float(lam_ref)
    n_nodes = model.n_theta * model.n_z
    f_tol = st.tol * p_ref * float(model.length) * 2.0 * math.pi * R / n_nodes
    v_tol = st.tol * lam_ref
    p_gas0 = float(model.gas_pressure)

    x = model.X
    hist = PlasticState.zeros(model.X.shape[:2] + (4, model.zeta.shape[0]), dtype)
    # converged increments; for each tangent direction its (x', h', p') per increment
    path = dict(lam=[0.0], p=[p_gas0], x=[x], hist=[hist], U=[0.0], Wp=[0.0])
    held = (1.0 - model.free).astype(dtype)
    tan = [dict(x=[m.X], h=[jax.tree.map(jnp.zeros_like, hist)], p=[0.0]) for m in tangents]

    dlam0 = lam_ref / st.increments
    n_iter = [0]

    tols = jnp.asarray([f_tol, v_tol], dtype)

    def solve(lam_t, xi, pi, h_prev):
        """Newton at withdrawn volume `lam_t` from the guess; ``None`` if it fails."""
        V_t = jnp.asarray(V0 - lam_t, dtype)
        pi = jnp.asarray(pi, dtype)
        for it in range(st.max_iterations + 1):
            x_n, p_n, norms, sign, new, U, Wp = newton_iteration(
                model, pat, xi, pi, h_prev, V_t, tols
            )
            n_iter[0] += 1
            fr, vr = (float(v) for v in norms)
            if not (math.isfinite(fr) and math.isfinite(vr)):
                return None
            if fr <= f_tol and vr <= v_tol:
                return dict(
                    x=xi,
                    p=float(pi),
                    hist=new,
                    U=float(U),
                    Wp=float(Wp),
                    stable=float(sign) >= 1.0,
                    stable_p=float(sign) >= 2.0,
                    its=it,
                )
            xi, pi = x_n, p_n
        return None

    def accept(lam_t, sol, h_prev):
        for k, m_dot in enumerate(tangents):
            xd, pd, hd = tangent_step(
                model,
                m_dot,
                pat,
                sol["x"],
                jnp.asarray(sol["p"], dtype),
                h_prev,
                tan[k]["h"][-1],
                m_dot.X * held,
                jnp.asarray(lam_t, dtype),  # an array: a Python float would be jit-static
            )
            tan[k]["x"].append(xd)
            tan[k]["h"].append(hd)
            tan[k]["p"].append(float(pd))
        path["lam"].append(lam_t)
        for key in ("p", "x", "hist", "U", "Wp"):
            path[key].append(sol[key])
        if log:
            log(
                f"increment {len(path['p']) - 1}: withdrawn {lam_t:.4e} m^3, "
                f"p {sol['p']:.6e} Pa, {sol['its']} iterations"
                + ("" if sol["stable"] else ", unstable")
            )

    def locate(lam_hi, key):
        """Bisect between the last point stable in the sense `key` and an unstable one,
        accepting the stable midpoints."""
        lo_lam, hi_lam = path["lam"][-1], lam_hi
        for _ in range(st.bisections):
            mid = 0.5 * (lo_lam + hi_lam)
            sol = solve(mid, path["x"][-1], path["p"][-1], path["hist"][-1])
            if sol is None:
                break
            if sol[key]:
                accept(mid, sol, path["hist"][-1])
                lo_lam = mid
            else:
                hi_lam = mid

    if log:
        # the Newton iteration's compile as a line of its own, timed ahead of the first
        # solve (which reuses the executable: the same arguments' types as its first call)
        t_c = time.perf_counter()
        log("compiling the Newton iteration ...")
        V_1, p_1 = jnp.asarray(V0 - dlam0, dtype), jnp.asarray(p_gas0, dtype)
        newton_iteration.lower(model, pat, x, p_1, hist, V_1, tols).compile()
        log(f"compiling the Newton iteration: done in {time.perf_counter() - t_c:.1f} s")

    bif: list = []
    k_crit = None
    dlam = dlam0
    lam = 0.0
    collapsed = False
    refined = False
    status = "max-increments"
    secant = False
    for _inc in range(st.max_increments):
        lam_try = lam + dlam
        xi, pi = path["x"][-1], path["p"][-1]
        if secant:  # predictor from the last two converged points
            sc = dlam / (path["lam"][-1] - path["lam"][-2])
            xi = xi + sc * (path["x"][-1] - path["x"][-2])
            pi = pi + sc * (path["p"][-1] - path["p"][-2])
        sol = solve(lam_try, xi, pi, path["hist"][-1])
        if sol is None:
            dlam *= st.shrink
            secant = False
            if dlam < st.min_fraction * dlam0:
                status = "no-convergence"
                break
            continue
        if not sol["stable"]:
            # a bifurcation of the volume-controlled path (e.g. the n-lobe pattern turning
            # towards the thin side): locate it, then let the dynamics pick the stable branch
            locate(lam_try, "stable")
            bif.append(len(path["p"]) - 1)
            status = "bifurcation"
            break
        if not sol["stable_p"] and k_crit is None:
            # the first loss of stability under pressure control (a hydrostatic test): at a
            # smooth limit point this is the pressure maximum; at a bifurcation it comes
            # before any maximum of the volume-controlled path
            locate(lam_try, "stable_p")
            k_crit = len(path["p"]) - 1
            # the bisection moved the last converged state: solve again from it, so the
            # history (and the sensitivities) stay one return map per increment
            sol = solve(lam_try, path["x"][-1], path["p"][-1], path["hist"][-1])
            if sol is None or not sol["stable"]:
                dlam = lam_try - path["lam"][-1]
                lam, secant = path["lam"][-1], False
                continue
        accept(lam_try, sol, path["hist"][-1])
        lam = lam_try
        secant = True
        ps = np.asarray(path["p"])
        kmax = int(np.argmax(ps))
        smooth = kmax not in bif and kmax + 1 not in bif
        if st.peak_refine and not refined and smooth and 1 <= kmax < len(ps) - 1:
            # the peak is bracketed: go back to the point before it, with smaller increments
            refined = True
            if k_crit is not None and k_crit >= kmax:
                k_crit = None
            for key in path:
                path[key] = path[key][:kmax]
            for tk in tan:
                for key in tk:
                    tk[key] = tk[key][:kmax]
            lam = path["lam"][-1]
            dlam = (lam_try - lam) / (2 * st.peak_refine)
            secant = len(path["lam"]) > 1
            continue
        r = np.hypot(*np.asarray(model.cross_section(sol["x"]))[:, :2].T)
        deflected = np.min(r) < (1.0 - st.deflection) * R
        dropped = ps[-1] - p_gas0 < st.drop * (ps[kmax] - p_gas0)
        if dropped or deflected:
            collapsed = True
            status = "collapsed"
            break
        if lam > st.max_lambda * lam_ref:
            status = "max-lambda"
            break
        # the refined increments are for the parabola's three points about the peak; past
        # them the path may stride again (a smooth limit point's slowly falling branch
        # otherwise takes hundreds of refined increments to reach the drop criterion)
        past_peak = refined and len(ps) - 1 > kmax + 1
        if sol["its"] <= st.easy_iterations and (not refined or past_peak):
            dlam = min(dlam * st.grow, st.max_increment * dlam0)
    n_iter_total = n_iter[0]
    pdots = [tk["p"] for tk in tan]

    ps = np.asarray(path["p"])
    lams = np.asarray(path["lam"])
    kmax = int(np.argmax(ps))
    if 1 <= kmax < len(ps) - 1 and kmax not in bif and kmax + 1 not in bif:
        sl = slice(kmax - 1, kmax + 2)
        p_star = float(_vertex(tuple(lams[sl]), tuple(jnp.asarray(ps[sl]))))
        grads = []
        for k in range(len(tangents)):
            pt = np.asarray(pdots[k])
            _, d = jax.jvp(
                lambda q: _vertex(tuple(lams[sl]), (q[0], q[1], q[2])),
                (jnp.asarray(ps[sl]),),
                (jnp.asarray(pt[sl]),),
            )
            grads.append(float(d))
    else:
        p_star = float(ps[kmax])
        # the static path ends at its largest pressure (a loss of stability located by
        # bisection, or the volume limit): not a smooth maximum, no derivative
        grads = [float("nan")] * len(tangents)
    p_volume_control = p_star
    bifurcation = k_crit is not None and ps[k_crit] < p_star - 1e-4 * (p_star - p_gas0)
    if bifurcation:
        # stability under pressure control is lost before the pressure peaks: that is the
        # collapse of a hydrostatic test; its derivative is not that of a smooth maximum
        kmax = k_crit
        p_star = float(ps[k_crit])
        grads = [float("nan")] * len(tangents)
    x_pk, h_pk = path["x"][kmax], path["hist"][kmax]
    load = PressureRamp(p0=ps[kmax])
    peak = init_state(model, load, x0=x_pk, hist0=h_pk)
    peak = eqx.tree_at(lambda q: q.p, peak, jnp.asarray(ps[kmax], dtype))
    x_last = path["x"][-1]
    final = init_state(model, PressureRamp(p0=ps[-1]), x0=x_last, hist0=path["hist"][-1])
    lobes = lobe_count(model, x_last) if collapsed else lobe_count(model, x_pk)
    dyn = None
    if status == "bifurcation" and st.continue_dynamic:
        from jaximplode.shell.collapse import predict_collapse

        if log:
            log("bifurcation: continuing with the dynamic-relaxation predictor ...")

        dyn = predict_collapse(
            model,
            p_ref=p_ref,
            ramp=ramp,
            linear=False,
            start=(x_last, path["hist"][-1], ps[-1]),
            drop=st.drop,
            deflection=st.deflection,
            log=log,
        )
        collapsed = dyn.collapsed
        final = dyn.final_state
        lobes = dyn.lobes
        status = "collapsed (dynamic continuation)" if collapsed else "bifurcation"
    r_mid = [np.hypot(*np.asarray(model.cross_section(xx))[:, :2].T) for xx in path["x"]]
    z = np.zeros(len(ps))
    history = dict(
        t=lams,  # the control, withdrawn volume (m^3)
        p=ps,
        V=V0 - lams,
        U=np.asarray(path["U"]),
        Wp=np.asarray(path["Wp"]),
        K=z,
        Ec=z,
        Wext=np.concatenate(
            [[0.0], np.cumsum(0.5 * (ps[1:] + ps[:-1] - 2 * p_gas0) * np.diff(lams))]
        ),
        Wd=z,
        r_min=np.asarray([r.min() for r in r_mid]),
        r_max=np.asarray([r.max() for r in r_mid]),
        status=status,
        iterations=n_iter_total,
        bifurcations=np.asarray(bif, dtype=np.int64),
        dp_dtheta=np.asarray(grads),
        dp_dtheta_path=np.asarray(pdots) if tangents else np.zeros((0, len(ps))),
        pressure_control_instability=None if k_crit is None else float(ps[k_crit]),
        peak_volume_control=p_volume_control,
        bifurcation=bool(bifurcation),
        dynamic=None if dyn is None else dyn.history,
        dynamic_steps=0 if dyn is None else dyn.steps,
    )
    return collapse_result(
        model,
        p_star,
        lobes=lobes,
        collapsed=collapsed,
        linear=linear,
        n_values=n_values,
        state_at_peak=peak,
        final_state=final,
        history=history,
        settings=st,
        t0=t0,
        steps=len(ps) - 1,
    )
