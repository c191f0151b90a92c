"""The fast linear path of a campaign: many gust cases of the modal model stepped together.

Each flight condition (speed, density, patch angle, controller) gives one aeroelastic
modal state space (:func:`aeroelastic_root_state_space`: quasi-steady or unsteady strip
theory of :mod:`avc_mj.modal.aero`, root loads by force summation including the
aerodynamic loads' own root moments); its exact zero-order-hold discretisation at
``dt_s`` steps every case of that condition at once, and all conditions at once through a
batched matrix product (:func:`batch_envelope`). A static state-feedback controller (LQR on
the modal-filter or
full state, piezo damping on q̇, their sum: ``V = −F x_design``) is closed at its own
period with the voltage clip, as the MuJoCo loop does; x_design is the mass-weighted
projection of the model's coordinates on the design modes (the continuous analogue of
:class:`avc_mj.bridge.modal_filter.ModalMeasurement`).

The result is the envelope of each case: peak and minimum of the root moment, torque and
shear, tip deflection and twist, and patch voltages, and the correlated loads (torque at
the moment's extremes and the converse), the perturbation about the undeformed state.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from avc_mj.config.aero import AeroParams
from avc_mj.controllers import signals as sig
from avc_mj.modal.aero import aeroelastic_state_space, unsteady_modal_aero
from avc_mj.modal.model import ROOT_SHEAR, ModalModel
from avc_mj.physics.aero import strip_loads_linear, strip_loads_steady
from avc_mj.physics.gusts import SpanwiseDistribution

#: Output order of the linear envelope (record signal names of the MuJoCo side, plus shear).
LINEAR_OUTPUTS = ("tip_w_m", "tip_theta_rad", "root_bending_nm", "root_torque_nm", "root_shear_n")


def aero_root_rows(
    model: ModalModel, params: AeroParams, spanwise: SpanwiseDistribution | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Root loads (shear, moment, torque) of the strip-theory loads: (R_q, R_qdot, r_gust)
    with root_aero = R_q q + R_qdot q̇ + r_gust w_g, the rigid-shape virtual work of the
    lift and moment derivatives of :func:`avc_mj.physics.aero.strip_loads_linear`."""
    s = model.quad.s_m
    props = model.section_arrays(s)
    der = strip_loads_linear(params, props["chord_m"], props["elastic_axis_chord"])
    phi, psi = model.bending_shapes(s), model.torsion_shapes(s)
    lift, pitch = model.root_rows.lift, model.root_rows.pitch
    nb = model.nb
    rq = np.zeros((3, model.n))
    rd = np.zeros((3, model.n))
    rq[:, nb:] = (lift * der.dlift_dtwist) @ psi.T + (pitch * der.dmoment_dtwist) @ psi.T
    rd[:, :nb] = (lift * der.dlift_dplunge_rate) @ phi.T + (
        pitch * der.dmoment_dplunge_rate
    ) @ phi.T
    rd[:, nb:] = (lift * der.dlift_dtwist_rate) @ psi.T + (pitch * der.dmoment_dtwist_rate) @ psi.T
    f = (spanwise or SpanwiseDistribution("uniform")).factor(s / model.span_m)
    rg = lift @ (der.dlift_dgust * f) + pitch @ (der.dmoment_dgust * f)
    return rq + drag_root_rows(model, params), rd, rg


def drag_root_rows(model: ModalModel, params: AeroParams) -> np.ndarray:
    """(3, n) root loads on q of the steady drag on the bent wing: the drag d(s) acting at
    the height w(s) twists the root nose up by ∫ d w ds (torque row; the shear and flap
    moment rows are zero). The geometrically exact MuJoCo chain has it by construction; on
    the thesis UAV wing at 25 m/s it is 9 % of the root torque's static gust response."""
    s, w = model.quad.s_m, model.quad.weight_m
    props = model.section_arrays(s)
    drag = strip_loads_steady(params, props["chord_m"], props["elastic_axis_chord"]).drag_n_per_m
    rows = np.zeros((3, model.n))
    rows[2, : model.nb] = model.bending_shapes(s) @ (w * drag)
    return rows


def aeroelastic_root_state_space(
    model: ModalModel, params: AeroParams, spanwise: SpanwiseDistribution | None = None
) -> control.StateSpace:
    """:func:`avc_mj.modal.aero.aeroelastic_state_space` with the root moment and torque by
    force summation (aerodynamic loads included) and a ``root_S`` (shear, N) output.

    Both theories: for ``params.theory = "unsteady"`` the root rows also carry the lag and
    gust states' circulatory lift, the non-circulatory loads and the apparent mass's
    inertia (:func:`unsteady_root_rows`).
    """
    base = aeroelastic_state_space(model, params, spanwise)
    A, B = np.asarray(base.A), np.asarray(base.B)
    if params.unsteady:
        rows_x, rows_u = unsteady_root_rows(model, params, base, spanwise)
    else:
        rq, rd, rg = aero_root_rows(model, params, spanwise)
        rows_x, rows_u = model.root_rows_on_state(A, B, (-rq, -rd), input_root_rows=rg[:, None])
    C, D = np.asarray(base.C).copy(), np.asarray(base.D).copy()
    outs = list(base.output_labels)
    i_m, i_t = outs.index(sig.ROOT_MOMENT), outs.index(sig.ROOT_TORQUE)
    C[i_m], C[i_t], D[i_m], D[i_t] = rows_x[1], rows_x[2], rows_u[1], rows_u[2]
    return control.ss(
        A,
        B,
        np.vstack([C, rows_x[0]]),
        np.vstack([D, rows_u[0]]),
        states=base.state_labels,
        inputs=base.input_labels,
        outputs=outs + [ROOT_SHEAR],
        name=base.name,
    )


def unsteady_root_rows(
    model: ModalModel,
    params: AeroParams,
    ss: control.StateSpace,
    spanwise: SpanwiseDistribution | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Root (shear, moment, torque) rows on the states and inputs of the unsteady modal
    state space ``ss`` (:func:`avc_mj.modal.aero.unsteady_state_space`).

    The same strip loads as its generalized forces, weighted by the rigid plunge, rotation
    and twist instead of the shapes: the circulatory lift lc (A0 Q + Σ A_i β_i x_i +
    Σ B_j γ_j x_gj) with its moment about the elastic axis, the non-circulatory loads on
    θ̇, and the inertia of the structure and of the apparent mass on q̈ (the rows of
    :meth:`ModalModel.root_load_rows` with the added body's mass, offset and inertia).
    """
    aero = unsteady_modal_aero(model, params)
    strips, circ = aero.strips, aero.circulatory
    s = model.quad.s_m
    n, nb = model.n, model.nb
    A, B = np.asarray(ss.A), np.asarray(ss.B)
    states = list(ss.state_labels)
    lift, pitch = model.root_rows.lift, model.root_rows.pitch  # (3, n_st) rigid weights
    lc = strips.lift_per_downwash
    left = lift * lc + pitch * (lc * strips.moment_arm_m)  # root rows of a unit downwash
    w_map, t_map = model.displacement_maps(s)
    phi, psi = model.bending_shapes(s), model.torsion_shapes(s)
    w = model.quad.weight_m
    body = strips.added_body()
    rigid_w = lift / w  # [1, s, 0] at the stations
    rigid_t = pitch / w  # [0, 0, 1]
    added = np.zeros((3, n))
    added[:, :nb] = (rigid_w * (w * body.mass_kg_m)) @ phi.T + (
        rigid_t * (w * body.mass_kg_m * body.offset_m)
    ) @ phi.T
    added[:, nb:] = (rigid_t * (w * body.inertia_about_ea_kg_m)) @ psi.T + (
        rigid_w * (w * body.mass_kg_m * body.offset_m)
    ) @ psi.T
    inertia = model.root_rows.inertia - added  # root loads per q̈ (structure + apparent mass)
    rows_x = inertia @ A[n : 2 * n]
    rows_u = inertia @ B[n : 2 * n]
    r = model.root_rows
    rows_u[:, : model.n_patches + 2] += np.column_stack([r.voltage, r.tip_force, r.tip_torque])
    a0 = strips.direct_fraction
    rows_x[:, :n] += a0 * left @ circ.q_of_q + drag_root_rows(model, params)
    nc = (lift * strips.nc_lift_per_twist_rate + pitch * strips.nc_moment_per_twist_rate) @ t_map
    rows_x[:, n : 2 * n] += a0 * left @ circ.q_of_qdot + nc
    by_station = any(name.startswith("x_w1[s") for name in states)
    lag_basis = np.eye(s.size) if by_station else w_map + t_map  # x(s_k) from the states
    f = (spanwise or SpanwiseDistribution("uniform")).factor(s / model.span_m)
    gust_basis = np.eye(s.size) if by_station else f[:, None]
    col = 2 * n
    for i in range(strips.n_lag):
        width = lag_basis.shape[1]
        amp, beta = strips.lag_amplitude[i], strips.lag_rate[i]
        rows_x[:, col : col + width] += amp * beta * left @ lag_basis
        col += width
    for j in range(strips.n_gust):
        width = gust_basis.shape[1]
        amp, gamma = strips.gust_amplitude[j], strips.gust_rate[j]
        rows_x[:, col : col + width] += amp * gamma * left @ gust_basis
        col += width
    if col != A.shape[0]:
        raise ValueError(f"unsteady state space with {A.shape[0]} states, rows for {col}")
    return rows_x, rows_u


def design_projection(model: ModalModel, design_bending: int, design_torsion: int) -> np.ndarray:
    """(n_d, n) mass-weighted projection of the model's coordinates on its first
    ``design_bending`` bending and ``design_torsion`` torsion shapes (the design model's)."""
    keep = list(range(design_bending)) + [model.nb + j for j in range(design_torsion)]
    M = model.M
    return np.linalg.solve(M[np.ix_(keep, keep)], M[keep])


@dataclass
class Estimator:
    """A Kalman filter in the loop (the sampled law of :class:`avc_mj.controllers.LQR` with
    ``estimator = "kalman"``), on the design model's states x̂ at the control period:
    y = Cs x + Ds V⁻ (the screen plant's patch sensors, V⁻ the voltages held over the last
    period), x̂⁻ = A x̂ + B V⁻, x̂ = x̂⁻ + L (y − C x̂⁻ − D V⁻), V = −K x̂ (+ the condition's
    static −F x), clipped."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    L: np.ndarray
    K: np.ndarray
    Cs: np.ndarray
    Ds: np.ndarray


@dataclass
class LinearCondition:
    """One flight condition's discrete system, ready for batch stepping.

    x⁺ = Ad x + Bv V + Bg w_g,  y = C x + Dv V + Dg w_g (y in :data:`LINEAR_OUTPUTS` order);
    V = clip(−F x − K x̂, ±v_max) every ``control_every`` steps (F None and no estimator:
    open loop; x̂ from ``estimator``).
    """

    Ad: np.ndarray
    Bv: np.ndarray
    Bg: np.ndarray
    C: np.ndarray
    Dv: np.ndarray
    Dg: np.ndarray
    F: np.ndarray | None
    v_max_v: np.ndarray
    control_every: int
    estimator: Estimator | None = None

    @property
    def controlled(self) -> bool:
        return self.F is not None or self.estimator is not None


def linear_condition(
    ss: control.StateSpace,
    dt_s: float,
    *,
    feedback: np.ndarray | None = None,
    v_max_v: np.ndarray | None = None,
    control_period_s: float | None = None,
    estimator: Estimator | None = None,
) -> LinearCondition:
    """Discretise (exact ZOH) a state space from :func:`aeroelastic_root_state_space`.

    ``feedback``: (np, nx) gain F of V = −F x on this state space's states; ``estimator``:
    a Kalman filter whose sensor rows ``Cs``, ``Ds`` are this state space's.
    """
    inputs, outputs = list(ss.input_labels), list(ss.output_labels)
    v_cols = sig.positions(inputs, sig.VOLTAGE)
    i_g = inputs.index(sig.GUST)
    rows = [
        outputs.index(n)
        for n in (sig.TIP_W, sig.TIP_THETA, sig.ROOT_MOMENT, sig.ROOT_TORQUE, ROOT_SHEAR)
    ]
    sysd = control.c2d(ss, dt_s, method="zoh")
    Ad, Bd = np.asarray(sysd.A), np.asarray(sysd.B)
    C, D = np.asarray(ss.C)[rows], np.asarray(ss.D)[rows]
    every = 1
    if feedback is not None or estimator is not None:
        ratio = (control_period_s or dt_s) / dt_s
        every = int(round(ratio))
        if every < 1 or abs(ratio - every) > 1e-9 * ratio:
            raise ValueError(f"control period {control_period_s} s is not a multiple of {dt_s} s")
    nv = len(v_cols)
    return LinearCondition(
        Ad,
        Bd[:, v_cols],
        Bd[:, i_g],
        C,
        D[:, v_cols],
        D[:, i_g],
        None if feedback is None else np.asarray(feedback, dtype=float),
        np.full(nv, np.inf) if v_max_v is None else np.asarray(v_max_v, dtype=float),
        every,
        estimator,
    )


def sensor_rows(ss: control.StateSpace) -> tuple[np.ndarray, np.ndarray]:
    """(Cs, Ds on the voltages) of the patch-sensor outputs ``s[*]`` of ``ss``."""
    outputs, inputs = list(ss.output_labels), list(ss.input_labels)
    rows = sig.positions(outputs, sig.SENSOR)
    v_cols = sig.positions(inputs, sig.VOLTAGE)
    return np.asarray(ss.C)[rows], np.asarray(ss.D)[np.ix_(rows, v_cols)]


#: Assumed modes per family of the model whose static patch-sensor compliance corrects a
#: truncated screen model's (the collocated V → s gain converges slowly: 4 + 4 modes give
#: 42 % of the 24 + 24-mode value on the thesis UAV wing).
RESIDUAL_MODES = 24


def sensor_residual(model: ModalModel) -> np.ndarray:
    """(np, np) static residual flexibility V → s of the modes ``model`` leaves out: the
    converged structural compliance (:data:`RESIDUAL_MODES` modes) less ``model``'s. Added
    to the screen's sensor feedthrough (the left-out modes respond quasi-statically within
    a control period), it gives the Kalman loop the collocated gain MuJoCo's chain has."""
    fine = ModalModel(model.wing, RESIDUAL_MODES, RESIDUAL_MODES)

    def compliance(m: ModalModel) -> np.ndarray:
        return m.sensor_rows @ np.linalg.solve(m.K, m.Eu)

    return compliance(fine) - compliance(model)


def _pad(a: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    out = np.zeros(shape)
    out[: a.shape[0], : a.shape[1]] = a
    return out


def batch_envelope(
    conditions: list[LinearCondition], gusts: list[np.ndarray]
) -> list[dict[str, np.ndarray]]:
    """Step every case of every condition together; return each condition's envelope.

    Parameters
    ----------
    conditions : list of LinearCondition
        All with the same state, voltage and output sizes and the same ``dt``.
    gusts : list of arrays
        Per condition, (n_steps + 1, n_cases) gust velocity (m/s) at each step's start.

    Returns
    -------
    list of dict
        Per condition: ``<output>_max``/``_min`` (n_cases,) for :data:`LINEAR_OUTPUTS` and
        ``voltage_v``, and the correlated loads ``root_torque_at_moment_max_nm`` etc.
    """
    g_count = len(conditions)
    n_steps = gusts[0].shape[0]
    width = max(g.shape[1] for g in gusts)
    Gs = np.zeros((g_count, n_steps, width))
    for k, g in enumerate(gusts):
        if g.shape[0] != n_steps:
            raise ValueError("every condition needs the same number of steps")
        Gs[k, :, : g.shape[1]] = g
    A = np.stack([c.Ad for c in conditions])
    Bv = np.stack([c.Bv for c in conditions])
    Bg = np.stack([c.Bg for c in conditions])[:, :, None]
    C = np.stack([c.C for c in conditions])
    Dv = np.stack([c.Dv for c in conditions])
    Dg = np.stack([c.Dg for c in conditions])[:, :, None]
    nx, nv, ny = A.shape[1], Bv.shape[2], C.shape[1]
    has_fb = [c.controlled for c in conditions]
    F = np.stack([c.F if c.F is not None else np.zeros((nv, nx)) for c in conditions])
    vmax = np.stack([c.v_max_v for c in conditions])[:, :, None]
    every = {c.control_every for c in conditions if c.controlled} or {1}
    if len(every) > 1:
        raise ValueError("every controlled condition needs the same control period")
    ctrl_every = every.pop()
    any_fb = any(has_fb)
    ests = [c.estimator for c in conditions]
    any_est = any(e is not None for e in ests)
    if any_est:  # Kalman filters, zero-padded to the largest design state and sensor count
        ne = max(e.A.shape[0] for e in ests if e is not None)
        ns = max(e.C.shape[0] for e in ests if e is not None)
        zero = Estimator(*(np.zeros((0, 0)) for _ in range(8)))
        es = [e if e is not None else zero for e in ests]
        eA = np.stack([_pad(e.A, (ne, ne)) for e in es])
        eB = np.stack([_pad(e.B, (ne, nv)) for e in es])
        eC = np.stack([_pad(e.C, (ns, ne)) for e in es])
        eD = np.stack([_pad(e.D, (ns, nv)) for e in es])
        eL = np.stack([_pad(e.L, (ne, ns)) for e in es])
        eK = np.stack([_pad(e.K, (nv, ne)) for e in es])
        eCs = np.stack([_pad(e.Cs, (ns, nx)) for e in es])
        eDs = np.stack([_pad(e.Ds, (ns, nv)) for e in es])
        Xh = np.zeros((g_count, ne, width))
    X = np.zeros((g_count, nx, width))
    V = np.zeros((g_count, nv, width))
    y_max = np.full((g_count, ny, width), -np.inf)
    y_min = np.full((g_count, ny, width), np.inf)
    v_max = np.full((g_count, width), -np.inf) if nv else None
    v_min = np.full((g_count, width), np.inf) if nv else None
    im, it = 2, 3
    t_at_mmax = np.zeros((g_count, width))
    t_at_mmin = np.zeros((g_count, width))
    m_at_tmax = np.zeros((g_count, width))
    m_at_tmin = np.zeros((g_count, width))
    for k in range(n_steps):
        g = Gs[:, k, None, :]
        if any_fb and k % ctrl_every == 0:
            command = -(F @ X)
            if any_est:  # predict with the held voltages, correct with the sensors
                y_s = eCs @ X + eDs @ V
                x_pred = eA @ Xh + eB @ V
                Xh = x_pred + eL @ (y_s - eC @ x_pred - eD @ V)
                command -= eK @ Xh
            V = np.clip(command, -vmax, vmax)
        Y = C @ X + Dg * g
        if nv:
            Y += Dv @ V
            v_max = np.maximum(v_max, V.max(axis=1))
            v_min = np.minimum(v_min, V.min(axis=1))
        up, dn = Y[:, im] > y_max[:, im], Y[:, im] < y_min[:, im]
        t_at_mmax = np.where(up, Y[:, it], t_at_mmax)
        t_at_mmin = np.where(dn, Y[:, it], t_at_mmin)
        up, dn = Y[:, it] > y_max[:, it], Y[:, it] < y_min[:, it]
        m_at_tmax = np.where(up, Y[:, im], m_at_tmax)
        m_at_tmin = np.where(dn, Y[:, im], m_at_tmin)
        np.maximum(y_max, Y, out=y_max)
        np.minimum(y_min, Y, out=y_min)
        X = A @ X + Bg * g
        if nv:
            X += Bv @ V
    out = []
    for k, gust in enumerate(gusts):
        n = gust.shape[1]
        env = {}
        for j, name in enumerate(LINEAR_OUTPUTS):
            env[f"{name}_max"] = y_max[k, j, :n].copy()
            env[f"{name}_min"] = y_min[k, j, :n].copy()
        if nv:
            env["voltage_v_max"] = v_max[k, :n].copy()
            env["voltage_v_min"] = v_min[k, :n].copy()
        env["root_torque_at_moment_max_nm"] = t_at_mmax[k, :n].copy()
        env["root_torque_at_moment_min_nm"] = t_at_mmin[k, :n].copy()
        env["root_bending_at_torque_max_nm"] = m_at_tmax[k, :n].copy()
        env["root_bending_at_torque_min_nm"] = m_at_tmin[k, :n].copy()
        out.append(env)
    return out
