"""Generate the fused closed-loop module from an interconnect.

:func:`loop_layout` reads a ``control.InterconnectedSystem``: its blocks (each with a
:class:`~fahv_analysis.system.block.BlockSpec`) and its connection and input maps. Every
signal gets a slot in one signal vector ``sig`` (the external inputs first, then every
block output); every block input is gathered from its sources into a work vector; states,
packed parameters, mode entries and switching surfaces are the blocks' in the
interconnect's order. The block outputs are evaluated in dependency order (a block with
direct feedthrough after the blocks that feed it; a cycle is an algebraic loop and is
reported), then every block's update.

:func:`generate_source` writes that as the Python source of one module whose numba
functions implement :mod:`fahv_analysis.system.loop_interface`; nothing in it is specific
to this vehicle: each line is a block kernel call or a signal copy taken from the maps.
"""

from __future__ import annotations

import hashlib
import sys as _sys
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import control
import numpy as np

from fahv_analysis.system.block import AUTO, BlockSpec, spec_of


class FastPathUnavailable(ValueError):
    """A block of the interconnect has no compiled kernel (message names the block)."""


class AlgebraicLoopError(ValueError):
    """The block outputs depend on each other instantaneously (message names the blocks)."""


@dataclass(frozen=True)
class BlockSlot:
    """Where one block's arrays sit in the loop's vectors (``(start, stop)`` ranges).

    ``sources[j]`` lists the terms ``(gain, "sig" | "u", index)`` summed into input j.
    """

    name: str
    spec: BlockSpec
    x: tuple[int, int]
    uw: tuple[int, int]
    y: tuple[int, int]
    p: tuple[int, int]
    m: tuple[int, int]
    w: tuple[int, int]
    sources: tuple[tuple[tuple[float, str, int], ...], ...]


@dataclass(frozen=True)
class LoopLayout:
    """The generated loop's structure (module docstring)."""

    name: str
    blocks: tuple[BlockSlot, ...]
    order: tuple[int, ...]
    n_states: int
    n_external: int
    breaks: tuple[str, ...]
    signal_names: tuple[str, ...]
    output_signals: tuple[int, ...]
    n_uw: int
    n_params: int
    n_modes: int
    n_surfaces: int

    @property
    def n_inputs(self) -> int:
        """External inputs plus one per loop break."""
        return self.n_external + len(self.breaks)


def _specs(sys: control.InterconnectedSystem) -> list[BlockSpec]:
    specs = []
    for sub in sys.syslist:
        spec = spec_of(sub)
        if spec is None:
            raise FastPathUnavailable(
                f"block {sub.name!r} has no compiled kernel (it is not made from a BlockSpec): "
                "the fast path is unavailable for this closed loop; use the python-control "
                "engine (engine='control')"
            )
        if not spec.time_invariant:
            raise FastPathUnavailable(
                f"block {sub.name!r} is time varying; the compiled loop is not"
            )
        if spec.name != sub.name:
            raise ValueError(f"block {sub.name!r} carries the spec of {spec.name!r}")
        specs.append(spec)
    return specs


def loop_layout(sys: control.InterconnectedSystem, breaks: tuple[str, ...] = ()) -> LoopLayout:
    """The layout of an interconnect (module docstring).

    Parameters
    ----------
    sys : control.InterconnectedSystem
        Every block made by :func:`~fahv_analysis.system.block.make_system`.
    breaks : tuple of str
        Inputs of the block of kind ``"plant"`` at which the loop is opened: that input
        is then read from an extra interconnect input appended after the external ones
        (in the plant's input order), while the signal that fed it stays in ``sig``.
    """
    specs = _specs(sys)
    n_ext = sys.ninputs
    signal_names = list(sys.input_labels)
    y_start = []
    for spec in specs:
        y_start.append(len(signal_names))
        signal_names += spec.outputs
    n_sub_out = len(signal_names) - n_ext
    plants = [i for i, s in enumerate(specs) if s.kind == "plant"]
    if breaks and len(plants) != 1:
        raise ValueError(f"loop breaks need exactly one plant block, found {len(plants)}")
    break_inputs: dict[tuple[int, int], int] = {}
    ordered_breaks: tuple[str, ...] = ()
    if breaks:
        plant = specs[plants[0]]
        bad = [b for b in breaks if b not in plant.inputs]
        if bad:
            raise ValueError(
                f"unknown loop break {bad[0]!r}; expected a subset of the plant inputs "
                f"{plant.inputs}"
            )
        ordered_breaks = tuple(b for b in plant.inputs if b in breaks)
        for k, b in enumerate(ordered_breaks):
            break_inputs[(plants[0], plant.inputs.index(b))] = n_ext + k

    slots = []
    xo = uo = po = mo = wo = 0
    row = 0
    for i, spec in enumerate(specs):
        sources = []
        for j in range(len(spec.inputs)):
            if (i, j) in break_inputs:
                terms = ((1.0, "u", break_inputs[(i, j)]),)
            else:
                terms = tuple(
                    (float(sys.connect_map[row, c]), "sig", n_ext + c)
                    for c in np.flatnonzero(sys.connect_map[row])
                ) + tuple(
                    (float(sys.input_map[row, k]), "sig", k)
                    for k in np.flatnonzero(sys.input_map[row])
                )
            sources.append(terms)
            row += 1
        nx, nu, ny = len(spec.states), len(spec.inputs), len(spec.outputs)
        n_p = len(spec.pack())
        slots.append(
            BlockSlot(
                spec.name,
                spec,
                (xo, xo + nx),
                (uo, uo + nu),
                (y_start[i], y_start[i] + ny),
                (po, po + n_p),
                (mo, mo + spec.n_modes),
                (wo, wo + len(spec.surfaces)),
                tuple(sources),
            )
        )
        xo, uo, po, mo, wo = xo + nx, uo + nu, po + n_p, mo + spec.n_modes, wo + len(spec.surfaces)
    if xo != sys.nstates:
        raise RuntimeError("block states do not add up to the interconnect's")
    outputs = []
    for r in range(sys.output_map.shape[0]):
        cols = np.flatnonzero(sys.output_map[r])
        if len(cols) != 1 or sys.output_map[r, cols[0]] != 1.0 or cols[0] >= n_sub_out:
            raise FastPathUnavailable(
                f"interconnect output {sys.output_labels[r]!r} is not one block output"
            )
        outputs.append(n_ext + int(cols[0]))
    return LoopLayout(
        str(sys.name),
        tuple(slots),
        _evaluation_order(slots),
        xo,
        n_ext,
        ordered_breaks,
        tuple(signal_names),
        tuple(outputs),
        uo,
        po,
        mo,
        wo,
    )


def _evaluation_order(slots: list[BlockSlot]) -> tuple[int, ...]:
    """Blocks in an order where every feedthrough block follows the blocks feeding it
    (Kahn's algorithm, ties in interconnect order)."""
    owner = {}
    for i, s in enumerate(slots):
        for k in range(*s.y):
            owner[k] = i
    deps = []
    for s in slots:
        d = set()
        for j in s.spec.direct:
            d |= {owner[k] for _, kind, k in s.sources[j] if kind == "sig" and k in owner}
        deps.append(d)
    order: list[int] = []
    done: set[int] = set()
    while len(order) < len(slots):
        ready = [i for i in range(len(slots)) if i not in done and deps[i] <= done]
        if not ready:
            stuck = [slots[i].name for i in range(len(slots)) if i not in done]
            raise AlgebraicLoopError(
                f"algebraic loop: the outputs of blocks {stuck} depend on each other "
                "instantaneously (break it with a block without direct feedthrough)"
            )
        order.append(ready[0])
        done.add(ready[0])
    return tuple(order)


# ---------------------------------------------------------------------------------------
# source generation
# ---------------------------------------------------------------------------------------


def _kernel_ref(kernel, block: str, role: str) -> tuple[str, str]:
    """``(module, name)`` under which a kernel can be imported."""
    py = getattr(kernel, "py_func", None)
    if py is None:
        raise FastPathUnavailable(
            f"block {block!r}: its {role} kernel is not a numba function; the fast path is "
            "unavailable for it"
        )
    module, name = py.__module__, py.__name__
    if getattr(_sys.modules.get(module), name, None) is not kernel:
        raise FastPathUnavailable(
            f"block {block!r}: its {role} kernel {module}.{name} is not importable by name "
            "(define kernels at module level)"
        )
    return module, name


def _r(a: tuple[int, int]) -> str:
    return f"{a[0]}:{a[1]}"


def _gather_lines(s: BlockSlot, which=None, indent: str = "    ") -> list[str]:
    lines = []
    for j, terms in enumerate(s.sources):
        if which is not None and j not in which:
            continue
        parts = []
        for g, kind, k in terms:
            ref = f"{kind}[{k}]"
            parts.append(ref if g == 1.0 else f"{g!r} * {ref}")
        lines.append(f"{indent}uw[{s.uw[0] + j}] = {' + '.join(parts) if parts else '0.0'}")
    return lines


@lru_cache(maxsize=1)
def _kernel_fingerprint() -> str:
    """Hash of the sources the block kernels are built from (numba's cache does not see
    changes of called functions, so the generated module's name must)."""
    root = Path(__file__).resolve().parents[1]
    h = hashlib.sha256()
    for sub in ("kernel.py", "model", "system/blocks", "system/block.py"):
        p = root / sub
        for f in sorted(p.rglob("*.py")) if p.is_dir() else [p]:
            h.update(f.read_bytes())
    return h.hexdigest()[:16]


def _modules_fingerprint(modules: tuple[str, ...]) -> str:
    """Hash of the package directories of kernel modules outside the blocks library (a
    plug-in design's kernels and the helpers they call beside them)."""
    root = Path(__file__).resolve().parents[1]
    dirs = set()
    for m in modules:
        f = getattr(_sys.modules.get(m), "__file__", None)
        if f is None:
            continue
        d = Path(f).resolve().parent
        if d == root / "system" / "blocks" or d == root / "model":
            continue  # in _kernel_fingerprint
        dirs.add(d)
    h = hashlib.sha256()
    for d in sorted(dirs):
        for f in sorted(d.glob("*.py")):
            h.update(f.read_bytes())
    return h.hexdigest()[:16]


def generate_source(layout: LoopLayout) -> str:
    """The source of the fused loop module (module docstring).

    Parameters
    ----------
    layout : LoopLayout
        From :func:`loop_layout`.
    """
    aliases: dict[int, str] = {}
    imports: list[str] = []

    def ref(kernel, block: str, role: str) -> str:
        if id(kernel) not in aliases:
            module, name = _kernel_ref(kernel, block, role)
            aliases[id(kernel)] = alias = f"_k{len(aliases)}"
            imports.append(f"from {module} import {name} as {alias}")
        return aliases[id(kernel)]

    blocks = layout.blocks
    body = [
        "@kernel",
        "def rhs(x, u, p, modes, xdot, sig):",
        "    uw = np.empty(N_UW, dtype=x.dtype)",
    ]
    body += [f"    sig[{k}] = u[{k}]" for k in range(layout.n_external)]
    gathered, updated = {}, set()
    for i in layout.order:
        s = blocks[i]
        body.append(f"    # {s.name} ({s.spec.kind}): outputs")
        direct = set(s.spec.direct)
        if direct:
            body += _gather_lines(s, direct)
        gathered[i] = direct
        complete = len(direct) == len(s.sources)
        if complete and s.spec.feedthrough and s.spec.output_update is not None:
            k = ref(s.spec.output_update, s.name, "output_update")
            body.append(
                f"    {k}(0.0, x[{_r(s.x)}], uw[{_r(s.uw)}], p[{_r(s.p)}], "
                f"modes[{_r(s.m)}], sig[{_r(s.y)}], xdot[{_r(s.x)}])"
            )
            updated.add(i)
        elif s.spec.output is not None:
            k = ref(s.spec.output, s.name, "output")
            body.append(
                f"    {k}(0.0, x[{_r(s.x)}], uw[{_r(s.uw)}], p[{_r(s.p)}], "
                f"modes[{_r(s.m)}], sig[{_r(s.y)}])"
            )
    for i, s in enumerate(blocks):
        if s.spec.update is None or i in updated:
            continue
        body.append(f"    # {s.name}: update")
        rest = set(range(len(s.sources))) - gathered.get(i, set())
        if rest:
            body += _gather_lines(s, rest)
        k = ref(s.spec.update, s.name, "update")
        body.append(
            f"    {k}(0.0, x[{_r(s.x)}], uw[{_r(s.uw)}], p[{_r(s.p)}], "
            f"modes[{_r(s.m)}], xdot[{_r(s.x)}])"
        )
    switching = [s for s in blocks if s.spec.switches]
    surfacing = [s for s in blocks if s.spec.surfaces]

    gather = ["@kernel", "def _gather(u, sig, uw):"]
    for s in blocks:
        gather += _gather_lines(s)
    gather.append("    return")
    head = "    uw = np.empty(N_UW, dtype=sig.dtype)\n    _gather(u, sig, uw)"

    modes = ["@kernel", "def modes_from_state(x, u, p, sig, modes):", head]
    trans = ["@kernel", "def transition(x0, x, u, p, sig, old, new):", head]
    guard = ["@kernel", "def switch_function(q, old, new, x0, x, u, p, sig):", head]
    enter = ["@kernel", "def enter_mode(q, old, new, x0, x, p):"]
    for s in switching:
        km = ref(s.spec.mode, s.name, "mode")
        args = f"uw[{_r(s.uw)}], p[{_r(s.p)}]"
        modes.append(f"    {km}(0.0, x[{_r(s.x)}], {args}, modes[{_r(s.m)}])")
        if s.spec.transition is not None:
            kt = ref(s.spec.transition, s.name, "transition")
            trans.append(
                f"    {kt}(0.0, x0[{_r(s.x)}], x[{_r(s.x)}], {args}, old[{_r(s.m)}], "
                f"new[{_r(s.m)}])"
            )
        else:
            trans.append(f"    {km}(0.0, x[{_r(s.x)}], {args}, new[{_r(s.m)}])")
        kg = ref(s.spec.guard, s.name, "guard")
        guard.append(f"    if q < {s.m[1]}:")
        guard.append(
            f"        return {kg}(q - {s.m[0]}, old, new, x0[{_r(s.x)}], x[{_r(s.x)}], {args})"
        )
        if s.spec.enter is not None:
            ke = ref(s.spec.enter, s.name, "enter")
            enter.append(f"    if {s.m[0]} <= q < {s.m[1]}:")
            enter.append(
                f"        {ke}(q - {s.m[0]}, old, new, x0[{_r(s.x)}], x[{_r(s.x)}], p[{_r(s.p)}])"
            )
    modes.append("    return")
    trans.append("    return")
    guard.append("    return 0.0")
    enter.append("    return")

    surf = ["@kernel", "def surface_values(x, u, p, sig, w):", head]
    for s in surfacing:
        ks = ref(s.spec.surface_values, s.name, "surface_values")
        surf.append(f"    {ks}(0.0, x[{_r(s.x)}], uw[{_r(s.uw)}], p[{_r(s.p)}], w[{_r(s.w)}])")
    surf.append("    return")

    div = [
        "@kernel",
        "def divergence(x, p):",
        "    for i in range(N_STATES):",
        "        if not np.isfinite(x[i]):",
        "            return 1",
    ]
    code = 2
    for s in blocks:
        for j, st in enumerate(s.spec.states):
            if st.bounds is not None:
                lo, hi = st.bounds
                div.append(f"    if x[{s.x[0] + j}] < {lo!r} or x[{s.x[0] + j}] > {hi!r}:")
                div.append(f"        return {code}")
                code += 1
    div.append("    return 0")

    library = ("fahv_analysis.kernel", "fahv_analysis.model.", "fahv_analysis.system.block")
    modules = sorted({ln.split()[1] for ln in imports})
    modules = [m for m in modules if not m.startswith(library)]
    header = [
        f'"""Closed loop {layout.name!r}, generated by fahv_analysis.system.codegen from the',
        'interconnect; implements fahv_analysis.system.loop_interface. Do not edit."""',
        f"# kernel sources: {_kernel_fingerprint()}"
        + (f" {_modules_fingerprint(tuple(modules))}" if modules else ""),
        "import numpy as np",
        "",
        "from fahv_analysis.kernel import kernel",
    ]
    consts = [
        f"AUTO = {AUTO}",
        f"N_STATES = {layout.n_states}",
        f"N_INPUTS = {layout.n_inputs}",
        f"N_SIGNALS = {len(layout.signal_names)}",
        f"N_MODES = {layout.n_modes}",
        f"N_SURFACES = {layout.n_surfaces}",
        f"N_PARAMS = {layout.n_params}",
        f"N_UW = {layout.n_uw}",
        f"SIGNAL_NAMES = {layout.signal_names!r}",
    ]
    parts = [header + imports, consts, body, gather, modes, trans, guard, enter, surf, div]
    return "\n\n\n".join("\n".join(p) for p in parts) + "\n"


def divergence_reasons(layout: LoopLayout) -> tuple[str, ...]:
    """Messages of the codes of the generated ``divergence`` (index = code).

    Parameters
    ----------
    layout : LoopLayout
        From :func:`loop_layout`.
    """
    out = ["", "non-finite state"]
    for s in layout.blocks:
        for st in s.spec.states:
            if st.bounds is not None:
                lo, hi = st.bounds
                out.append(f"{st.label or st.name} outside [{lo:g}, {hi:g}]")
    return tuple(out)
