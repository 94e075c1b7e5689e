"""The reduced linear model shared by the compiled and the interconnect linearizations.

:func:`plugin_compiled_loop` says whether a plug-in design can be linearized through its
compiled loop; :func:`declared_removals` lists the states the reduced model removes by
declaration (state roles of the paper's designs, the
:class:`~fahv_analysis.system.interface.DesignInterface` of a plug-in design);
:func:`reduced_model` reduces the Jacobians of a (broken) loop, whichever way they were
taken (:mod:`fahv_analysis.linear.linearize`, :mod:`fahv_analysis.linear.generic`).
"""

from __future__ import annotations

import numpy as np

from fahv_analysis.linear.types import LinearModel
from fahv_analysis.system.block import (
    ROLE_ADAPTIVE,
    ROLE_REFERENCE,
    ROLE_ROBUST,
    interconnect_states,
    spec_of,
)
from fahv_analysis.system.closed_loop import ClosedLoop
from fahv_analysis.system.compiled import CompiledLoop, FastPathUnavailable, compile_closed_loop
from fahv_analysis.system.interface import matches

#: roles of the states held constant when the adaptation is frozen
FROZEN_ROLES = frozenset({ROLE_ADAPTIVE, ROLE_ROBUST})


def plugin_compiled_loop(cl: ClosedLoop, breaks: tuple[str, ...] = ()) -> CompiledLoop | None:
    """The compiled loop of a plug-in design, or None when it cannot be compiled.

    A plug-in design (``cl.interface`` given) is linearized through its compiled loop
    (complex step, exact) when every block is declared by a
    :class:`~fahv_analysis.system.block.BlockSpec` with kernels and the plant block the
    interface names is the loop's block of kind ``"plant"`` (where the compiled loop breaks);
    otherwise (:class:`~fahv_analysis.system.compiled.FastPathUnavailable`) the interconnect
    linearization of :mod:`fahv_analysis.linear.generic` is the fallback.

    Parameters
    ----------
    cl : ClosedLoop
        A plug-in design's closed loop.
    breaks : tuple of str
        Plant inputs at which the loop is opened.

    Returns
    -------
    CompiledLoop or None
    """
    iface = cl.interface
    for b in breaks:
        if b not in iface.loop_inputs:
            raise ValueError(f"unknown loop break {b!r}; the design breaks {iface.loop_inputs}")
    plants = [s.name for s in cl.system.syslist if getattr(spec_of(s), "kind", None) == "plant"]
    if plants != [iface.plant_block]:
        return None
    try:
        return compile_closed_loop(cl, breaks)
    except FastPathUnavailable:
        return None


def declared_removals(cl: ClosedLoop, freeze_adaptation: bool = True) -> list[str | None]:
    """Per state of the closed loop, why the reduced model removes it by declaration
    (None: kept unless its linearized dynamics vanish identically).

    The paper's designs declare roles on their states (:data:`FROZEN_ROLES`, ``reference``);
    a plug-in design declares prefixes in its
    :class:`~fahv_analysis.system.interface.DesignInterface` (``frozen_states``,
    ``vanishing_states``; the states of its ``references`` blocks are references).

    Parameters
    ----------
    cl : ClosedLoop
        The closed loop.
    freeze_adaptation : bool
        Remove the frozen (adaptive, robust) states.

    Returns
    -------
    list of str or None
        One entry per state, in interconnect order.
    """
    iface = cl.interface
    out: list[str | None] = []
    if iface is None:
        for e in interconnect_states(cl.system):
            roles = e.spec.roles
            if freeze_adaptation and roles & FROZEN_ROLES:
                out.append("adaptation frozen")
            elif ROLE_REFERENCE in roles:
                out.append("reference")
            else:
                out.append(None)
        return out
    ref_states = {
        f"{b.name}_{s}" for b in cl.blocks if b.group == "references" for s in b.system.state_labels
    }
    for name in cl.state_names:
        if freeze_adaptation and matches(name, iface.frozen_states):
            out.append("adaptation frozen")
        elif name in ref_states:
            out.append("reference")
        elif matches(name, iface.vanishing_states):
            out.append("vanishing dynamics (declared by the design)")
        else:
            out.append(None)
    return out


def reduced_model(
    cl: ClosedLoop,
    jacobians: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    signal_names: tuple[str, ...],
    breaks: tuple[str, ...],
    outputs: tuple[str, ...] | None,
    freeze_adaptation: bool,
    vanishing: str = "vanishing dynamics (frozen in its band)",
) -> LinearModel:
    """The reduced model (module docstring) from the Jacobians of the (broken) loop.

    Parameters
    ----------
    cl : ClosedLoop
        The closed loop (``reference="external"``).
    jacobians : tuple of ndarray
        ``A, B, C, D``: the inputs are the interconnect's, then one per break; the rows
        of ``C, D`` are named by ``signal_names``.
    signal_names : tuple of str
        Names of the rows of ``C, D``.
    breaks : tuple of str
        The broken plant inputs, in the order of the break inputs.
    outputs : tuple of str, optional
        Signals to output (default: the broken signals, or ``z_V, S_gamma``).
    freeze_adaptation : bool
        Remove the frozen states.
    vanishing : str
        Reason recorded for a state whose rows of ``A`` and ``B`` are identically zero.
    """
    A, B, C, D = jacobians
    names = list(cl.state_names)
    removed: dict[str, str] = {}
    keep = []
    for i, (name, why) in enumerate(zip(names, declared_removals(cl, freeze_adaptation),
                                        strict=True)):  # fmt: skip
        if why is None and not np.any(A[i] != 0.0) and not np.any(B[i] != 0.0):
            why = vanishing
        if why is None:
            keep.append(i)
        else:
            removed[name] = why
    n_ext = len(cl.system.input_labels)
    if breaks:
        in_cols = list(range(n_ext, n_ext + len(breaks)))
        in_names = tuple(f"{b}_in" for b in breaks)
        outputs = tuple(breaks) if outputs is None else outputs
    else:
        in_cols = list(range(n_ext))
        in_names = tuple(cl.system.input_labels)
        outputs = ("z_V", "S_gamma") if outputs is None else outputs
    labels = list(signal_names)
    try:
        rows = [labels.index(o) for o in outputs]
    except ValueError:
        missing = [o for o in outputs if o not in labels]
        raise KeyError(f"no signal {missing[0]!r} in the closed loop") from None
    k = np.array(keep, dtype=np.int64)
    return LinearModel(
        A[np.ix_(k, k)],
        B[np.ix_(k, in_cols)],
        C[np.ix_(rows, k)],
        D[np.ix_(rows, in_cols)],
        tuple(names[i] for i in keep),
        in_names,
        tuple(outputs),
        removed,
    )
