"""The kernel catalogue of docs/ir.md: groups, functions, ports."""

from __future__ import annotations

import casadi as ca

from . import models, network
from .catalogue_types import Group
from .ir import Kernel, OutPort, jacobian_kernel
from .models import Machine
from .symbols import SX


def _machine_group(
    m: Machine, doc: str, rhs_doc: str, rhs_eqs: list[str], y_eqs: list[str]
) -> Group:
    ins_rhs = [m.x] + ([m.u] if m.u is not None else []) + [m.net, m.p]
    rhs = Kernel(
        "rhs",
        rhs_doc,
        rhs_eqs,
        ins_rhs,
        [OutPort("dx", "State derivative.", _vc(m.dx), m.dx_names)],
        ranges=m.ranges,
    )
    outputs = Kernel(
        "outputs",
        "Electrical outputs from state and network currents.",
        y_eqs,
        [m.x, m.net, m.p],
        [OutPort("y", "Outputs.", _vc(m.y), m.y_names)],
        ranges=m.ranges,
    )
    wrt_rhs = ["x"] + (["u"] if m.u is not None else []) + ["net"]
    ks = [
        rhs,
        outputs,
        jacobian_kernel(rhs, "dx", wrt_rhs),
        jacobian_kernel(outputs, "y", ["x", "net"]),
    ]
    if m.init is not None:
        st = m.init
        ks.append(
            Kernel(
                "steady_state",
                "Steady state at the terminal voltage v_t and current i_t of a load flow: "
                "each state's initial value (x0, written beside its equation in "
                "models.py) and the steady-state quantities (aux).",
                [],
                [st.v_t, st.i_t, st.p],
                [
                    OutPort("x0", "Initial state.", _vc([st.x0[n] for n in m.x.names]), m.x.names),
                    OutPort(
                        "aux",
                        "Steady-state quantities.",
                        _vc(list(st.aux.values())),
                        list(st.aux),
                    ),
                ],
                ranges=m.ranges,
            )
        )
    if m.newton is not None:
        nw = m.newton
        res = Kernel(
            "steady_state_residual",
            "Steady-state residual in z = (states, e_f) at the terminal voltage v_t and "
            "current i_t: every state derivative but the speed's, and the stator's V_d, "
            "V_q minus the load flow's (the model's own equations at net = i_t in the "
            "machine frame). The generated steady state refines the closed form by "
            "Newton's method on it.",
            [],
            [nw.z, nw.v_t, nw.i_t, nw.p],
            [OutPort("r", "Residual.", _vc(nw.r), nw.r_names)],
            ranges=m.ranges,
        )
        ks += [
            res,
            jacobian_kernel(res, "r", ["z"]),
            Kernel(
                "steady_state_quantities",
                "The steady-state quantities at z = (states, e_f).",
                [],
                [nw.z, nw.v_t, nw.i_t, nw.p],
                [
                    OutPort(
                        "aux", "Steady-state quantities.", _vc(list(nw.aux.values())), list(nw.aux)
                    )
                ],
                ranges=m.ranges,
            ),
        ]
    for src in m.source:
        if src.startswith("s."):
            # Evaluated by the plant from the states with its constant Jacobian row: it
            # must be affine in the states, free of the currents, and read few states.
            e = m.ex(src[2:])
            jx = ca.jacobian(e, m.x.sx)
            if ca.depends_on(e, m.net.sx) or ca.depends_on(jx, m.x.sx):
                raise ValueError(f"{m.kind}: source {src} is not affine in the states alone")
            if sum(ca.depends_on(e, s) for s in ca.vertsplit(m.x.sx)) > 4:
                raise ValueError(f"{m.kind}: source {src} reads more than 4 states")
        if src.startswith("y."):
            # The plant differentiates an output source along the dynamics with its
            # (constant) output Jacobian: it must be affine in the states and currents.
            e = m.ex(src[2:])
            xn = ca.vertcat(m.x.sx, m.net.sx)
            if ca.depends_on(ca.jacobian(e, xn), xn):
                raise ValueError(f"{m.kind}: source {src} is not affine in the states and currents")
    descriptor = {
        "trait": "machine_model",
        "type_name": "".join(w.capitalize() for w in m.kind.split("_")),
        "source": list(m.source),
        "source_reactance": m.source_reactance,
    }
    return Group(m.kind, doc, ks, descriptor)


def _vc(xs: list[SX]) -> SX:
    return ca.vertcat(*xs)


def classical_group() -> Group:
    m = models.classical()
    return _machine_group(
        m,
        "Classical machine model: constant E'_q behind x'_d, swing equations (4.1), (4.2).",
        "Rotor-angle and speed dynamics (4.1), (4.2), damping on the speed deviation (erratum 1).",
        ["4.1", "4.2"],
        ["4.5", "4.6"],
    )


def flux_decay_group() -> Group:
    m = models.flux_decay()
    return _machine_group(
        m,
        "One-axis flux-decay machine model, eqs. (4.1)-(4.4), (4.8).",
        "Rotor-angle, speed and flux-decay dynamics (4.1)-(4.3), damping on the speed "
        "deviation (erratum 1).",
        ["4.1", "4.2", "4.3", "4.4"],
        ["4.4", "4.5", "4.6"],
    )


def two_axis_group() -> Group:
    m = models.two_axis()
    return _machine_group(
        m,
        "Two-axis machine model (chapter 3 form, x_q, x'_q, T'_qo added; docs/physics.md). "
        "The network sees E'_q and e_d_source = E'_d + (x'_q - x'_d) I_q behind x'_d. "
        "q_e = E'_q I_d - e_d_source I_q is the reactive power at that source.",
        "Two-axis dynamics: swing (4.1), (4.2), d- and q-axis transient EMFs.",
        ["4.1", "4.2", "4.3", "4.4"],
        ["4.4"],
    )


def genrou_group() -> Group:
    m = models.genrou()
    return _machine_group(
        m,
        "GENROU: round-rotor subtransient machine with quadratic saturation of |psi''| "
        "(PSS/E, ANDES 2.0 equations, x''_q = x''_d). The network sees [psi''_d, psi''_q] "
        "behind r_a + j x''_d.",
        "GENROU dynamics: swing (4.1), (4.2), E'_q, E'_d and the damper fluxes.",
        ["4.1", "4.2"],
        [],
    )


def gensal_group() -> Group:
    m = models.gensal()
    return _machine_group(
        m,
        "GENSAL: salient-pole subtransient machine, quadratic saturation of E'_q (d axis "
        "only; PSS/E, OpenIPSL equations, x''_q = x''_d). The network sees "
        "[psi''_d, psi''_q] behind r_a + j x''_d.",
        "GENSAL dynamics: swing (4.1), (4.2), E'_q, psi_kd and psi''_q.",
        ["4.1", "4.2"],
        [],
    )


def network_group() -> Group:
    pr = network.pair()
    pc = Kernel(
        "pair_currents",
        "Contribution of node j to machine i's d-q currents: "
        "I_d + j I_q = j Y_ij (e_q,j - j e_d,j) e^{-j delta_ij}.",
        ["4.7", "4.8"],
        [pr.src, pr.angle, pr.y],
        [OutPort("i", "Pair current contribution.", _vc(pr.i), ["i_d", "i_q"])],
    )
    rates = Kernel(
        "pair_current_rates",
        "Time derivative of the pair contribution along the dynamics (chain rule).",
        [],
        [pr.src, pr.src_rate, pr.angle, pr.angle_rate, pr.y],
        [OutPort("j", "Pair current-rate contribution.", _vc(pr.j), ["j_d", "j_q"])],
    )
    pt = network.pair_trig()
    pc_trig = Kernel(
        "pair_currents_trig",
        "pair_currents with trig = [sin delta_ij, cos delta_ij] as input (computed once per "
        "pair by the caller); the angle derivative is d/d delta_i = cos d/d sin - sin d/d cos "
        "= -d/d delta_j.",
        ["4.7", "4.8"],
        [pt.src, pt.trig, pt.y],
        [OutPort("i", "Pair current contribution.", _vc(pt.i), ["i_d", "i_q"])],
    )
    rates_trig = Kernel(
        "pair_current_rates_trig",
        "pair_current_rates with trig = [sin delta_ij, cos delta_ij] as input.",
        [],
        [pt.src, pt.src_rate, pt.trig, pt.angle_rate, pt.y],
        [OutPort("j", "Pair current-rate contribution.", _vc(pt.j), ["j_d", "j_q"])],
    )
    ph = network.phasor()
    source = Kernel(
        "source_phasor",
        "Network-frame source of node j: E_j = (e_q,j - j e_d,j) e^{j delta_j}; with "
        "I_i = sum_j Y_ij E_j (a matrix-vector product) and machine_frame_currents, the "
        "sum of pair_currents over j.",
        ["4.7", "4.8"],
        [ph.src, ph.trig_j],
        [OutPort("e", "Network-frame source phasor.", _vc(ph.e), ["e_re", "e_im"])],
    )
    frame = Kernel(
        "machine_frame_currents",
        "Machine i's d-q currents from its network-frame current: "
        "I_d + j I_q = j I_i e^{-j delta_i}.",
        ["4.7", "4.8"],
        [ph.i_net, ph.trig_i],
        [OutPort("i", "Machine-frame currents.", _vc(ph.i), ["i_d", "i_q"])],
    )
    return Group(
        "network",
        "Reduced network Y = G + jB between internal nodes; pair contributions to the "
        "d-q currents (physics-notes convention) and their time derivatives.",
        [
            pc,
            jacobian_kernel(pc, "i", ["src", "angle"]),
            rates,
            jacobian_kernel(rates, "j", ["src", "src_rate", "angle", "angle_rate"]),
            pc_trig,
            jacobian_kernel(pc_trig, "i", ["src", "trig"]),
            rates_trig,
            jacobian_kernel(rates_trig, "j", ["src", "src_rate", "trig", "angle_rate"]),
            source,
            frame,
        ],
    )


def groups() -> list[Group]:
    gs = [
        classical_group(),
        flux_decay_group(),
        two_axis_group(),
        genrou_group(),
        gensal_group(),
        network_group(),
    ]
    from . import controls, laws, lq, synthesis

    return gs + laws.groups() + synthesis.groups() + [lq.group()] + controls.groups()
