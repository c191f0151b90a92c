"""The closed loop of a plant and a static state-feedback law, as a python-control system.

``closed_loop(plant, controller)`` interconnects (``control.interconnect``) the named plant,
given full-state outputs, with the law's gain ``V = -F x`` (continuous time, no sampling,
no saturation): the linear analysis a user does by hand, with every signal still named.
The result's inputs are the plant's disturbance inputs (tip loads, gust...), its outputs
the plant's outputs; its eigenvalues are those of ``A - B_V F``.
"""

from __future__ import annotations

import control
import numpy as np

from .base import ControllerDesignError, SampledController, parse_modal_plant


def closed_loop(
    plant: control.StateSpace, controller: SampledController, name: str | None = None
) -> control.StateSpace:
    """Interconnect ``plant`` and the static gain of ``controller`` (see the module docstring).

    Raises
    ------
    ControllerDesignError
        The law is dynamic (PPF, Kalman-filter LQR): it has no static state gain.
    """
    parts = parse_modal_plant(plant)
    gain = controller.state_feedback(parts.n_states)
    if gain is None:
        raise ControllerDesignError(
            "controller",
            type(controller).__name__,
            "a static state-feedback law (LQR on measured states, modal-rate piezo damping, "
            "their sum); a filter or estimator in the loop adds states of its own",
        )
    states = list(plant.state_labels)
    order = parts.state_order
    x_names = [states[i] for i in order]
    inputs = list(plant.input_labels)
    v_names = [inputs[i] for i in parts.v_columns]
    # the plant with its (reordered) states as extra outputs, and the gain as a static system
    A = parts.A
    B = np.asarray(plant.B, dtype=float)[order, :]
    C = np.vstack([parts.C, np.eye(parts.n_states)])
    D = np.vstack([parts.D, np.zeros((parts.n_states, len(inputs)))])
    x_out = [f"x:{s}" for s in x_names]
    open_plant = control.ss(
        A, B, C, D, states=x_names, inputs=inputs, outputs=parts.output_names + x_out,
        name="plant",
    )  # fmt: skip
    law = control.ss(
        np.zeros((0, 0)), np.zeros((0, len(x_out))), np.zeros((len(v_names), 0)), -gain,
        inputs=x_out, outputs=v_names, name="law",
    )  # fmt: skip
    return control.interconnect(
        [open_plant, law],
        inplist=parts.disturbance_names,
        inputs=parts.disturbance_names,
        outlist=parts.output_names,
        outputs=parts.output_names,
        name=name or f"{plant.name}_closed_loop",
    )


def sampled_loop_matrix(
    plant: control.StateSpace, controller: SampledController
) -> np.ndarray | None:
    """One-period map of ``plant`` under a law with a Kalman filter in the loop, sampled as
    it runs: ZOH at the law's period, the filter's measurement update
    (``x̂ = x̂⁻ + L (y − C x̂⁻ − D u)``), ``u = −K x̂ − G x`` with ``G`` the static gains of
    the other members of a :class:`~.combine.Sum` (piezo damping on exact modal rates).

    The loop's state is ``z = [x, x̂⁻]`` (plant, in the order of
    :func:`~.base.parse_modal_plant`, and the filter's prediction), ``z⁺ = Φ z``. None when
    no member has a filter (use ``A − B_V F`` then) or a member is dynamic in another way
    (PPF).
    """
    from .combine import Sum
    from .lqr import LQR

    parts = parse_modal_plant(plant)
    n = parts.n_states
    members = controller.members if isinstance(controller, Sum) else [controller]
    filtered = [c for c in members if isinstance(c, LQR) and c.kalman is not None]
    if len(filtered) != 1:
        return None
    lqr = filtered[0]
    gain = np.zeros((parts.n_patches, n))
    for c in members:
        if c is lqr:
            continue
        f = c.state_feedback(n)
        if f is None:
            return None
        gain += f
    kf = lqr.kalman
    a_d, b_d, c_s, l_c, k = kf.A_d, kf.B_d, kf.C, kf.L_current, lqr.K
    lc = l_c @ c_s
    # x̂ = (I − L C) x̂⁻ + L C x;  u = −K x̂ − G x;  x⁺ = A x + B u;  x̂⁻⁺ = A x̂ + B u
    u_x = -(k @ lc + gain)
    u_p = -k @ (np.eye(n) - lc)
    top = np.hstack([a_d + b_d @ u_x, b_d @ u_p])
    bottom = np.hstack([a_d @ lc + b_d @ u_x, a_d @ (np.eye(n) - lc) + b_d @ u_p])
    return np.vstack([top, bottom])


def sampled_loop_eigenvalues(
    plant: control.StateSpace, controller: SampledController
) -> np.ndarray | None:
    """Eigenvalues z of :func:`sampled_loop_matrix` as ``λ = ln z / period_s``
    (continuous-time equivalents, comparable with the open loop's); None as there."""
    phi = sampled_loop_matrix(plant, controller)
    if phi is None:
        return None
    return np.log(np.linalg.eigvals(phi).astype(complex)) / controller.period_s
